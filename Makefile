# The two commands of the README's quick start: `make run` and `make test`.
# Each creates the virtual environment in .venv when it is missing.
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
# A shipped scenario's name (mmdrake run --list) or a scenario file.
SCENARIO ?= fig7_distance_damping

.PHONY: run test env lint

env: $(STAMP)

$(STAMP): pyproject.toml
	python3 -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

run: $(STAMP)
	bash scripts/setup-system.sh run
	$(VENV)/bin/mmdrake run $(SCENARIO)

lint: $(STAMP)
	$(PY) -m ruff check mmdrake tests examples

test: $(STAMP)
	bash scripts/setup-system.sh test
	$(PY) -m ruff check mmdrake tests examples
	$(PY) -m pytest
