# ThermoTeach: `make run` starts the app on the simulated cell, `make test` runs the tests.
# Both set everything up first (system packages, .venv, the package in editable mode).

PYTHON ?= python3.11
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup run test lint bench clean

setup: $(STAMP)

$(STAMP): pyproject.toml packaging/install-system-deps.sh
	PYTHON=$(PYTHON) bash packaging/install-system-deps.sh
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --upgrade pip
	$(BIN)/python -m pip install -e ".[dev]"
	# compile the numba kernels once now (about 35 s of CPU), not when a user first waits on them
	$(BIN)/python -m thermoteach_app.core.warmup
	touch $(STAMP)

run: setup
	$(BIN)/thermoteach-app

test: setup
	$(BIN)/lint-imports
	$(BIN)/ruff check thermoteach_app tests bench
	$(BIN)/python -m pytest -m "not gui3d"
	# 3D widget tests (pyvistaqt needs OpenGL: Xvfb and the xcb platform), in their own process
	QT_QPA_PLATFORM=xcb xvfb-run -a $(BIN)/python -m pytest -m gui3d tests/ui

bench: setup
	for b in bench/bench_*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

clean:
	rm -rf $(VENV) .pytest_cache .ruff_cache *.egg-info
