# cgfem — set-up, tests and runs. `make help` lists the targets.
PYTHON ?= python3
VENV   ?= .venv
PY     := $(VENV)/bin/python
CGFEM  := $(VENV)/bin/cgfem
STAMP  := $(VENV)/.installed
CONFIG ?= configs/paper_shear.yaml

.PHONY: help install lint test verify run smoke paper paper-quick bench docs schema-table clean-numba clean

help:  ## list targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

install: $(STAMP)  ## create .venv and install cgfem with pinned dependencies

lint: $(STAMP)  ## ruff lint (rules in pyproject.toml)
	$(PY) -m ruff check .

test: lint  ## ruff lint, then the fast test suite (CI)
	$(PY) -m pytest -q

verify: $(STAMP)  ## everything, including the slow verification runs
	$(PY) -m pytest -q -m ''

run: $(STAMP)  ## run the default paper config (CONFIG=...)
	$(CGFEM) run $(CONFIG) --overwrite

smoke: $(STAMP)  ## coarse 2-day protocol, seconds
	$(CGFEM) run configs/smoke.yaml --overwrite

paper: $(STAMP)  ## reproduce the paper on the 7812-element mesh -> results/paper/REPORT.md
	$(CGFEM) paper --out results/paper

paper-quick: $(STAMP)  ## the same pipeline on the axisymmetric fast path -> results/paper-quick
	$(CGFEM) paper --quick --out results/paper-quick

bench: $(STAMP)  ## kernel and Newton benchmarks
	$(PY) benchmarks/kernels.py
	$(PY) benchmarks/newton.py

docs: $(STAMP)  ## regenerate the generated blocks of docs/reference-config.md and docs/reference-cli.md
	$(PY) -m cgfem.docgen

schema-table: docs  ## the same as `make docs` (the schema table is in docs/reference-config.md)

clean-numba:  ## drop numba's on-disk cache
	find cgfem -name '__pycache__' -type d -prune -exec rm -rf {} +

clean: clean-numba  ## remove the venv too
	rm -rf $(VENV)
