# drake-codesign: the two set-up commands are `make demo` and `make test`.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
# The test extras (pytest, rtamt, casadi, playwright, ruff: about 450 MB) get their own
# stamp, so `make demo` installs the runtime only.
TEST_STAMP := $(VENV)/.installed-test

.PHONY: demo test test-all lint format notebooks clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install -qq --upgrade pip
	$(BIN)/pip install -qq -e .
	touch $(STAMP)

$(TEST_STAMP): $(STAMP)
	$(BIN)/pip install -qq -e '.[test]'
	touch $(TEST_STAMP)

## Run the whole co-design procedure on the built-in reach-avoid mission.
demo: $(STAMP)
	$(BIN)/drake-codesign run fbl-reach-avoid --out out/fbl-reach-avoid

## The default test suite (slow tests deselected), one pytest worker per core (pytest-xdist;
## a file's tests stay on one worker, so its module fixtures are built once).
test: $(TEST_STAMP)
	$(BIN)/ruff check drake_codesign tests analysis notebooks_export
	$(BIN)/python -m pytest -q -n auto --dist loadfile

## Everything, including slow tests.
test-all: $(TEST_STAMP)
	$(BIN)/python -m pytest -q -n auto --dist loadfile -m ''

lint: $(TEST_STAMP)
	$(BIN)/ruff check drake_codesign tests analysis notebooks_export
	$(BIN)/ruff format --check drake_codesign tests analysis notebooks_export

format: $(TEST_STAMP)
	$(BIN)/ruff format drake_codesign tests analysis notebooks_export

## Render the walkthrough notebooks (notebooks_export/*.py) to docs/notebooks/*.html, executed.
notebooks: $(TEST_STAMP)
	$(BIN)/pip install -qq -e '.[test,docs]'
	mkdir -p out/notebooks
	for f in notebooks_export/*.py; do \
	  stem=$$(basename $$f .py); \
	  $(BIN)/jupytext --quiet --to ipynb --output out/notebooks/$$stem.ipynb $$f && \
	  NOTEBOOK_OUT=out/notebooks/$$stem MPLBACKEND=Agg $(BIN)/jupyter nbconvert --log-level WARN \
	    --to html --execute --ExecutePreprocessor.timeout=600 \
	    --output-dir docs/notebooks --output $$stem out/notebooks/$$stem.ipynb || exit 1; \
	done

clean:
	rm -rf $(VENV) out .pytest_cache
