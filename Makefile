# coordchart: `make demo` and `make test` work on a fresh machine with Python 3.11 and make.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
OUT ?= out/demo

.PHONY: demo test lint bench pictures clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP) $@

demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/coordchart solve --out $(OUT)

test: $(TEST_STAMP)
	$(BIN)/ruff check chart schedule tests examples
	$(BIN)/mypy
	MPLBACKEND=Agg $(BIN)/python -m pytest -q

lint: $(TEST_STAMP)
	$(BIN)/ruff check chart schedule tests examples
	$(BIN)/mypy

pictures: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python docs/make_pictures.py

bench: $(STAMP)
	$(BIN)/python -m schedule.bench

clean:
	rm -rf $(VENV) out

.PHONY: bench-study
bench-study: $(STAMP)
	$(BIN)/python -m schedule.study_bench
