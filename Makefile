# The two commands of the README. Both create .venv on first use and install the
# project into it; a change to pyproject.toml reinstalls.
PYTHON ?= python3
# Two pytest-xdist workers, one test file each at a time, in the order tests/conftest.py gives them.
PYTEST_ARGS ?= -n 2 --dist loadfile --no-loadscope-reorder
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench dist clean

# The install byte-compiles every package, and not --no-compile (16 s against 35 s here): where
# PYTHONDONTWRITEBYTECODE is set, as on the project's machines, nothing would be compiled later and
# every process would compile what it imports from source (the suite took 884 s against 605 s).
$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test,dask,robots]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/arplace demo

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/python -m pytest $(PYTEST_ARGS)

bench: $(STAMP)
	$(BIN)/python scripts/bench_capability_map.py

# The sdist and wheel under dist/, checked as PyPI would check them.
dist: $(STAMP)
	rm -rf dist
	$(BIN)/python -m build --outdir dist .
	$(BIN)/twine check --strict dist/*

clean:
	rm -rf $(VENV) out .pytest_cache build dist *.egg-info
