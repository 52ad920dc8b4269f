# Two commands for a new user on a fresh machine; each sets up .venv first.
#   make demo   the reference controllers on seeded episodes (about a minute)
#   make test   the default test suite (under 10 minutes on 2 cores)
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin

.PHONY: install demo test test-slow speed

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $@

demo: install
	$(BIN)/marl-arm demo

test: install
	$(BIN)/python -m pytest

test-slow: install
	$(BIN)/python -m pytest -m slow

speed: install
	$(BIN)/python benchmarks/env_throughput.py
