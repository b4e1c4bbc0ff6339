# Two commands for a newcomer: `make demo` and `make test`. Both build .venv themselves.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP_RUN := $(VENV)/.installed-run
STAMP_DEV := $(VENV)/.installed-dev

.PHONY: demo test lint typecheck bench clean codegen

$(BIN)/python:
	@$(PYTHON) -c 'import sys; sys.exit(sys.version_info < (3, 11))' || \
	  { echo "tvcfdi needs Python 3.11 or newer; set PYTHON=python3.11 (or newer)"; exit 1; }
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP_RUN): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(STAMP_DEV): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[dev]"
	touch $@ $(STAMP_RUN)

demo: $(STAMP_RUN)
	$(BIN)/tvcfdi model
	$(BIN)/tvcfdi analyze
	mkdir -p out
	$(BIN)/tvcfdi synthesize --case case1 --out out/filters_case1.json --force
	$(BIN)/tvcfdi simulate-linear --duration 1 --stroke-amplitude 0.003 --stroke-frequency 1.5 \
	  --saturate --fault y_a:bias:0.005@0.5 --out out/run_y_a_bias.csv --force
	$(BIN)/tvcfdi evaluate --filters out/filters_case1.json --data out/run_y_a_bias.csv \
	  --out out/run_y_a_bias_residuals.csv --plot out/run_y_a_bias.png --force
	$(BIN)/tvcfdi synthesize --case case1 --back-emf --out out/filters_case1_bemf.json --force
	$(BIN)/tvcfdi simulate --filters out/filters_case1_bemf.json --fault y_a:bias:5e-3@5 \
	  --out out/paper_reference_y_a_bias.nc --plot out/paper_reference_y_a_bias.png --force
	$(BIN)/tvcfdi campaign run fault-free --runs 10 --out out/fault-free-10.zarr
	$(BIN)/tvcfdi campaign report out/fault-free-10.zarr --out out/campaign-report --force
	@echo ""
	@echo "tvcfdi is installed in .venv. In a new shell, '. .venv/bin/activate' puts the"
	@echo "'tvcfdi' command on the PATH (or call .venv/bin/tvcfdi); then: tvcfdi --version"

codegen: $(STAMP_RUN)
	mkdir -p out build/c
	$(BIN)/tvcfdi synthesize --case case1 --out out/filters_case1.json --force
	$(BIN)/tvcfdi codegen out/filters_case1.json --out build/c --force
	$(MAKE) -C build/c -f fdi.mk

lint: $(STAMP_DEV)
	$(BIN)/ruff check .

typecheck: $(STAMP_DEV)
	$(BIN)/mypy

test: lint typecheck
	$(BIN)/python -m pytest

bench: $(STAMP_DEV)
	$(BIN)/python -m pytest benchmarks --benchmark-only -p no:cacheprovider -o addopts=""

clean:
	rm -rf $(VENV) build *.egg-info src/*.egg-info .pytest_cache .benchmarks
