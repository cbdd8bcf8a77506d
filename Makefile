# Each target sets up .venv itself, so a fresh machine with only Python needs nothing else.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test bench lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(STAMP): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/batrig demo

test: $(STAMP)
	$(BIN)/ruff check solver plc machine tests bench tools examples
	$(BIN)/python tools/warm_kernels.py
	$(BIN)/python -m pytest -q -m "not slow" -n 2 --dist loadgroup

bench: $(STAMP)
	$(BIN)/python -m pytest -q -m slow
	for b in bench/bench_*.py; do [ -e "$$b" ] || continue; $(BIN)/python "$$b" || exit 1; done
	@echo "soak: 1000 shots in one session (about 10 minutes)"
	$(BIN)/python bench/bench_session.py 1000 --alone

lint: $(STAMP)
	$(BIN)/ruff check solver plc machine tests bench tools examples

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache
