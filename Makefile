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
	$(BIN)/python -m pip install --quiet --quiet -e .
	touch $@

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --quiet -e ".[test]"
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP) $@

demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/coordchart solve --out $(OUT)

# mypy cannot follow the editable install's package-dir mapping, so it checks a tree of links laid
# out as the installed package (coordchart/chart -> chart, coordchart/schedule -> schedule).
TYPECHECK := build/typecheck

test: lint
	MPLBACKEND=Agg $(BIN)/python -m pytest -q

lint: $(TEST_STAMP)
	$(BIN)/ruff check coordchart chart schedule tests examples docs
	$(BIN)/ruff format --check coordchart chart schedule tests examples docs
	rm -rf $(TYPECHECK) && mkdir -p $(TYPECHECK)/coordchart
	ln -s $(CURDIR)/coordchart/__init__.py $(CURDIR)/coordchart/__main__.py $(CURDIR)/coordchart/py.typed $(TYPECHECK)/coordchart/
	ln -s $(CURDIR)/chart $(CURDIR)/schedule $(TYPECHECK)/coordchart/
	cd $(TYPECHECK) && $(CURDIR)/$(BIN)/mypy --config-file $(CURDIR)/pyproject.toml -p coordchart

pictures: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python docs/make_pictures.py

bench: $(STAMP)
	$(BIN)/python -m coordchart.schedule.bench

clean:
	rm -rf $(VENV) out

.PHONY: bench-study
bench-study: $(STAMP)
	$(BIN)/python -m coordchart.schedule.study_bench
