# irb120_adapt: `make reproduce` runs the main job, `make test` the whole test suite.
# Both create ./.venv and install the package with its test extras on first use.
PY ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed-stamp
OUT ?= out

.PHONY: install reproduce test test-fast test-slow lint bench urdf clean

$(STAMP): pyproject.toml
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $(STAMP)

install: $(STAMP)

reproduce: $(STAMP)
	$(BIN)/irb120-adapt reproduce --out $(OUT)

lint: $(STAMP)
	$(BIN)/ruff check irb120_adapt tests benchmarks
	$(BIN)/mypy --ignore-missing-imports irb120_adapt

test: lint
	$(BIN)/python -m pytest -n 2 -q -m "not slow"

test-fast: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q -m "not slow and not browser"

test-slow: $(STAMP)
	$(BIN)/python -m pytest -n 2 -q -m slow

bench: $(STAMP)
	for b in benchmarks/bench_*.py; do $(BIN)/python $$b || exit 1; done

urdf: $(STAMP)
	$(BIN)/python -m irb120_adapt.description

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache .mypy_cache .ruff_cache .hypothesis
