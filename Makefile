# Two commands set everything up on a fresh machine: `make demo` and `make test`.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test test-slow test-all bench robustness figures docs clean

$(BIN)/python:
	$(PY) -m venv $(VENV)

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/pip install -q --upgrade pip
	$(BIN)/pip install -q -e ".[dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/python -m ehl_jax.demo --out out

# two pytest-xdist workers (the CI machine has 2 cores; the solvers run single-threaded BLAS and XLA compiles on one
# thread). --dist loadgroup with the groups of tests/conftest.py: a module's compiled programs are built on one worker,
# the heaviest modules first (--no-loadscope-reorder keeps that order). XDIST= runs serially.
XDIST ?= -n 2 --dist loadgroup --no-loadscope-reorder

test: $(STAMP)
	$(BIN)/python -m pytest -q $(XDIST)

test-slow: $(STAMP)
	$(BIN)/python -m pytest -q -m slow $(XDIST)

test-all: $(STAMP)
	$(BIN)/python -m pytest -q -m "" $(XDIST)

bench: $(STAMP)
	$(BIN)/python benchmarks/tables.py
	$(BIN)/python benchmarks/stribeck.py
	$(BIN)/python benchmarks/solver_parts.py
	$(BIN)/python benchmarks/transient.py
	$(BIN)/python benchmarks/fit.py
	$(BIN)/python benchmarks/latency.py
	$(BIN)/python benchmarks/sweep.py

# random realistic cases: steady Stribeck curves and transients, failures by regime (about an hour on 2 cores)
robustness: $(STAMP)
	$(BIN)/python benchmarks/robustness.py

# the figure of every seed transient preset (Figs. 7-12, 16) into out/ (tens of minutes on 2 cores)
figures: $(STAMP)
	$(BIN)/python benchmarks/paper_figures.py --out out

# the documentation site into site/ (mkdocs-material + mkdocstrings; strict: a broken reference or a warning fails)
$(VENV)/.docs: $(STAMP)
	$(BIN)/pip install -q -e ".[docs]"
	touch $(VENV)/.docs

docs: $(VENV)/.docs
	$(BIN)/python docs/make_home.py
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict

clean:
	rm -rf $(VENV) out .cache site
