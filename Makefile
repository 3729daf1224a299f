# The two commands a newcomer needs (see README): `make demo` and `make test`.
# Both create .venv and install everything on first use.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test test-all setup clean

$(BIN)/workbench: pyproject.toml
	$(PY) -m venv $(VENV)
	# the CPU build of torch first, so the `torch>=2.2` dependency below installs nothing more
	$(BIN)/pip install -q torch==2.13.0
	$(BIN)/pip install -q -e '.[test]'
	touch $@

setup: $(BIN)/workbench

demo: setup
	$(BIN)/workbench demo $(ARGS)

# the default suite over 2 worker processes (pytest-xdist; one file per worker at a time, one torch thread each)
test: setup
	$(BIN)/python -m pytest -q -n 2 --dist loadfile $(ARGS)

# everything CI runs: the default selection, slow tests, browser tests (need `apt-get install chromium`)
test-all: setup
	$(BIN)/python -m pytest -q -n 2 --dist loadfile
	$(BIN)/python -m pytest -q -m slow
	$(BIN)/pip install -q -e '.[evo]'
	$(BIN)/python -m pytest -q tests/test_export.py
	$(BIN)/python -m pytest -q -m browser

clean:
	rm -rf $(VENV) *.egg-info
