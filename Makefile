# Two commands for a new user on a fresh machine; each sets up .venv first.
#   make demo   dqn, ppo and iql against the baselines on the cube (runs/demo/action-space)
#   make test   the default test suite (under 10 minutes on 2 cores)
VENV ?= .venv
PYTHON ?= python3
BIN := $(VENV)/bin
# pybullet's own KukaDiverseObjectEnv (the seed paper's env) runs only beside the retired gym, in a
# venv of its own (see benchmarks/reference_kukadiverse.py).
REFERENCE_VENV ?= .venv-reference
REFERENCE_PACKAGES := pybullet==3.2.7 gym==0.23.1 numpy==1.26.4 setuptools==69.5.1

.PHONY: install demo test test-slow speed lint reference-venv reference

install: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e ".[dev]"
	touch $@

demo: install
	$(BIN)/marl-arm bench action-space --profile demo --workers 3 --out runs/demo

test: install
	$(BIN)/python -m pytest

test-slow: install
	$(BIN)/python -m pytest -m slow

speed: install
	$(BIN)/python benchmarks/env_throughput.py

lint: install
	$(BIN)/ruff check marl_arm baselines benchmarks tests

reference-venv: $(REFERENCE_VENV)/.installed

$(REFERENCE_VENV)/.installed:
	$(PYTHON) -m venv $(REFERENCE_VENV)
	$(REFERENCE_VENV)/bin/pip install --quiet $(REFERENCE_PACKAGES)
	touch $@

reference: reference-venv
	$(REFERENCE_VENV)/bin/python benchmarks/reference_kukadiverse.py \
		--out results/speed/kukadiverse_reference.json
