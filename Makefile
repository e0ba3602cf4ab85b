# coordchart: `make demo` and `make test` work on a fresh machine with Python 3.11+ and make.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
TEST_STAMP := $(VENV)/.installed-test
OUT ?= out/demo
# Everything ruff checks and formats; mypy checks the package files as configured in pyproject.toml.
SOURCES := __init__.py __main__.py errors.py version.py lazy.py chart schedule tests examples docs
MYPY_FILES := __init__.py errors.py version.py lazy.py chart schedule
# The package's own modules, compiled to bytecode at install as a wheel's would be: an editable install is not,
# and where Python writes no bytecode (PYTHONDONTWRITEBYTECODE) every command would compile them again.
PACKAGE := __init__.py __main__.py errors.py version.py lazy.py chart schedule
# The figure worker runs without docstrings (python -OO) where its imports have that bytecode: it is written once
# here, by a warm-up in an interpreter that may write it (coordchart.schedule.report.drawing).
WORKER_BYTECODE := env -u PYTHONDONTWRITEBYTECODE MPLBACKEND=Agg $(BIN)/python -OO -c \
	"from coordchart.schedule.report.drawing import write_optimized_bytecode; write_optimized_bytecode()"

.PHONY: demo test test-fast lint docs bench bench-study pictures clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --quiet -e .
	$(BIN)/python -m compileall -q $(PACKAGE) >/dev/null
	$(WORKER_BYTECODE)
	touch $@

$(TEST_STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet --quiet -e ".[test,docs]"
	$(BIN)/python -m compileall -q $(PACKAGE) >/dev/null
	$(WORKER_BYTECODE)
	$(BIN)/python -m ipykernel install --sys-prefix --name python3 >/dev/null
	touch $(STAMP) $@

demo: $(STAMP)
	MPLBACKEND=Agg $(BIN)/coordchart solve --out $(OUT)

# Two workers that take tests from each other as they run out (the slow ones are a few long notebooks and cells).
test: lint docs
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -n 2 --dist worksteal

# The edit loop: everything but the tests marked slow (whole-suite solves, notebooks, examples).
test-fast: $(TEST_STAMP)
	MPLBACKEND=Agg $(BIN)/python -m pytest -q -n 2 --dist worksteal -m "not slow"

lint: $(TEST_STAMP)
	$(BIN)/ruff check $(SOURCES)
	$(BIN)/ruff format --check $(SOURCES)
	@# mypy names the package after the checkout's folder; a folder whose name is no Python identifier
	@# (coordchart-main) is checked through a link named coordchart.
	@if $(BIN)/python -c "import os, sys; sys.exit(not os.path.basename(os.getcwd()).isidentifier())"; then \
		echo "$(BIN)/mypy"; $(BIN)/mypy; \
	else \
		mkdir -p build/typecheck && ln -sfn $(CURDIR) build/typecheck/coordchart && \
		cd build/typecheck && echo "mypy (through build/typecheck/coordchart)" && \
		$(CURDIR)/$(BIN)/mypy --explicit-package-bases --config-file $(CURDIR)/pyproject.toml \
			$(addprefix coordchart/,$(MYPY_FILES)); \
	fi
	$(BIN)/lint-imports

docs: $(TEST_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/python -m mkdocs build --strict --quiet

pictures: $(STAMP)
	MPLBACKEND=Agg $(BIN)/python docs/make_pictures.py

bench: $(STAMP)
	$(BIN)/python -m coordchart.schedule.bench

bench-study: $(STAMP)
	$(BIN)/python -m coordchart.schedule.study.bench

clean:
	rm -rf $(VENV) out site notebooks/out
