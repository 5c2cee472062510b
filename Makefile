# Everything bootstraps its own .venv: `make demo` and `make test` work on a fresh clone.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean venv docs

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c constraints.txt -e ".[dev]"
	touch $(STAMP)

venv: $(STAMP)

demo: $(STAMP)
	$(BIN)/lqr-gym compare --algos ppo,ce --seeds 3 --jobs 2 --out runs/demo

lint: $(STAMP)
	$(BIN)/ruff check src tests scripts examples
	$(BIN)/mypy

test: $(STAMP) lint
	$(BIN)/pytest -n 2 tests

bench: $(STAMP)
	$(BIN)/python scripts/bench_core.py
	$(BIN)/python scripts/bench_ilqr.py
	$(BIN)/python scripts/bench_eval.py
	$(BIN)/python scripts/bench_cold_start.py

clean:
	rm -rf $(VENV)

docs: $(STAMP)
	$(BIN)/python scripts/build_docs.py docs/build/api
