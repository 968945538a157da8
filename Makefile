# The two entry points of the README: `make demo` and `make test`. Each builds .venv on a fresh
# machine (python3 >= 3.11 and pip are all it needs) and reinstalls when a pyproject changes.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
PYPROJECTS := pyproject.toml requirements.txt $(wildcard plugins/*/*/pyproject.toml)

.PHONY: install demo test lint format clean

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

clean:
	rm -rf $(VENV) demo out .pytest_cache .ruff_cache
