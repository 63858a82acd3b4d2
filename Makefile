# target-tracker: `make run` and `make test` are the quick start (see README.md).
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin
RUN_DIR ?= runs/square
SCENARIO ?= square

.PHONY: run test test-quick bench lint install install-test clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $@ $(VENV)/.installed

install: $(VENV)/.installed
install-test: $(VENV)/.installed-test

# The default simulated mission, headless: report and recording under runs/.
# (Until the mission tree lands this runs the simulator alone on the default scenario.)
run: install
	$(BIN)/target-tracker sim $(SCENARIO) --record $(RUN_DIR)/stream --rgb-format jpeg --max-ticks 150 \
		--report $(RUN_DIR)/report.json

test: install-test
	$(BIN)/python -m pytest -q

test-quick: install-test
	$(BIN)/python -m pytest -q -m "not slow"

bench: install-test
	$(BIN)/python -m bench.bench_render --json runs/bench/render.json

lint: install-test
	$(BIN)/ruff check .

clean:
	rm -rf runs .pytest_cache .ruff_cache
