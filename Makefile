# The two entry points of the README: `make demo` and `make test` (ruff, the strict type check,
# the docs site's strict build, and pytest over tests/ and examples/grid-grounder/tests, one
# pytest-xdist worker per core). Each builds .venv on a fresh machine (python3 >= 3.11 and pip
# are all it needs) and reinstalls when a pyproject changes.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
VIEWER_JS := tamp_core/viz/vendor/three.js
PYPROJECTS := pyproject.toml requirements.txt $(wildcard plugins/*/*/pyproject.toml examples/*/pyproject.toml)

# `make install` prints no warnings. Two kinds come from outside the project:
# - pip's "WARNING: Location 'file:///.../simple/NAME/' is ignored: it is neither a file nor a
#   directory.", once per package that a local file:// index of the machine's pip configuration
#   (`pip config list -v`: global.extra-index-url in ~/.config/pip/pip.conf) does not hold. The
#   index is partial by design and pip still finds every package in the other indexes, so
#   exactly that message is dropped; everything else pip says, errors included, is shown, and
#   pipefail keeps pip's exit status.
# - setuptools' "Editable installation. Please be careful with folders in your working
#   directory with the same name as your package", which it says of every editable install of
#   a flat layout (ours: tamp_core/ at the root); PYTHONWARNINGS ignores that message only.
SHELL := /bin/bash
.SHELLFLAGS := -o pipefail -c
PIP := PYTHONWARNINGS="ignore:Editable installation" $(BIN)/python -m pip
QUIET_INDEXES := 2>&1 | sed "/^WARNING: Location 'file:.*' is ignored: it is neither a file nor a directory\.$$/d"

.PHONY: install demo test typecheck lint format clean render-setup mutation-quick test-render browser-setup test-browser

install: $(STAMP) $(VIEWER_JS)

# The HTML viewer's three.js (`tamp show --html`, docs/design-notes.md): the npm packages pinned
# in web/package-lock.json (with their integrity hashes; `npm ci` refuses a mismatch), bundled by
# esbuild into one script, package data that git does not keep. Needs Node.js and npm.
$(VIEWER_JS): web/package.json web/package-lock.json web/three-entry.js
	cd web && npm ci --ignore-scripts --no-audit --no-fund --loglevel=error >/dev/null
	cd web && npm run --silent build -- --log-level=warning

# pip brings uv, which installs the requirements: the same packages, resolved and fetched in
# parallel, in about 15 s where pip takes about 2.5 min on the 2-core machine (most of CI's
# set-up). pip itself stays in the venv, current, for `pip install -e` of a user's plugin.
# uv writes no bytecode unless asked, and where PYTHONDONTWRITEBYTECODE is set (this machine)
# Python never writes it either: every run then compiled SciPy, Pyomo, NumPy and z3 from source,
# and `tamp solve` on OP-3 took 2.5 s of wall clock where it takes 0.86 s with the bytecode.
$(STAMP): $(PYPROJECTS)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(PIP) install --quiet --upgrade pip uv $(QUIET_INDEXES)
	PYTHONWARNINGS="ignore:Editable installation" $(BIN)/uv pip install --quiet --compile-bytecode --python $(BIN)/python -r requirements.txt
	touch $@

demo: install
	$(BIN)/tamp generate op --size 3 --seed 0 -o demo/problem.yaml
	$(BIN)/tamp solve demo/problem.yaml --pipeline opt-iis --out demo --render
	$(BIN)/tamp validate demo/problem.yaml demo/plan.json

test: install
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python tools/typecheck.py
	$(BIN)/mkdocs build --strict --quiet
	HYPOTHESIS_PROFILE=ci $(BIN)/python -m pytest -q -n auto

# mypy --strict over tamp-core, the shipped plugins' entry modules, the grid example and the
# docs' code blocks ([tool.mypy] in pyproject.toml; tools/typecheck.py; docs/reliability.md).
typecheck: install
	$(BIN)/python tools/typecheck.py

# A short mutation pass (mutmut, tools/mutation.py, docs/reliability.md "Mutation testing"):
# the rules and the validator's pose checks against the hand-made plans that test them. Fails
# when a module's score (killed, of the mutants that change a behaviour) is below the minimum.
# About 2 min of CPU: a little over a minute on the 2-core machine with both cores.
MUTATION_JOBS ?= 2
MUTATION_MIN_SCORE ?= 90
mutation-quick: $(STAMP)
	$(BIN)/python tools/mutation.py quick --fresh --jobs $(MUTATION_JOBS) --min-score $(MUTATION_MIN_SCORE)

format: $(STAMP)
	$(BIN)/ruff format .
	$(BIN)/ruff check --fix .

# Optional: CPU rendering for `tamp show --3d` and `tamp solve --render` with a *-sapien pipeline.
# Debian 12's Mesa 22 lavapipe lacks what SAPIEN needs; Mesa 25 from bookworm-backports works
# (docs/motion.md). Needs root and apt; nothing else in the project depends on it.
BACKPORTS := /etc/apt/sources.list.d/bookworm-backports.sources
render-setup:
	test -f $(BACKPORTS) || printf 'Types: deb\nURIs: http://deb.debian.org/debian\nSuites: bookworm-backports\nComponents: main\nSigned-By: /usr/share/keyrings/debian-archive-keyring.gpg\n' > $(BACKPORTS)
	apt-get update -qq
	DEBIAN_FRONTEND=noninteractive apt-get install -y -qq -t bookworm-backports mesa-vulkan-drivers libvulkan1
	$(BIN)/python -m tamp_sim_sapien.render --check

# The render tests (`tamp show --3d`, `tamp solve --render`'s animation), which `make test` skips
# where there is no Vulkan device; here that is a failure (TAMP_REQUIRE_RENDER=1). Run it after
# `make render-setup`, on a machine meant to render: about 2 minutes on the 2-core CPU machine.
test-render: $(STAMP)
	TAMP_REQUIRE_RENDER=1 $(BIN)/python -m pytest -q tests/plugins/sims/sapien/test_render.py

# The browser tests of the HTML viewer (tests/viz/test_viewer_browser.py, and the benchmark's
# index.html in tests/bench/test_index.py) drive Debian's
# chromium with Playwright (no browser is downloaded); `make test` skips them where chromium is
# missing, `make test-browser` (TAMP_REQUIRE_BROWSER=1) fails instead. browser-setup needs root.
browser-setup:
	command -v chromium >/dev/null || (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium)

test-browser: install
	TAMP_REQUIRE_BROWSER=1 $(BIN)/python -m pytest -q -n 0 tests/viz/test_viewer_browser.py tests/bench/test_index.py

clean:
	rm -rf $(VENV) demo out site build .pytest_cache .ruff_cache .mypy_cache .mutation web/node_modules $(VIEWER_JS)
