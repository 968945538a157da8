# The two entry points of the README: `make demo` and `make test`. Each builds .venv on a fresh
# machine (python3 >= 3.11 and pip are all it needs) and reinstalls when a pyproject changes.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PYPROJECTS := pyproject.toml requirements.txt $(wildcard plugins/*/*/pyproject.toml examples/*/pyproject.toml)

.PHONY: install demo test lint format clean render-setup

install: $(STAMP)

$(STAMP): $(PYPROJECTS)
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -r requirements.txt
	touch $@

demo: $(STAMP)
	$(BIN)/tamp generate op --size 3 --seed 0 -o demo/problem.yaml
	$(BIN)/tamp solve demo/problem.yaml --pipeline opt-iis --out demo --render
	$(BIN)/tamp validate demo/problem.yaml demo/plan.json

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest -q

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

clean:
	rm -rf $(VENV) demo out .pytest_cache .ruff_cache
