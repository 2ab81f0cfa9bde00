# farmcover: the two commands a fresh machine needs are `make train` and `make test`.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
# the extras installed into .venv: EXTRAS=dev,ray adds Ray/RLlib (docs/distributed.md; .ci/run does)
EXTRAS ?= dev
# Threads: one torch/BLAS thread is faster and steadier on small machines (see docs/install.md).
export OMP_NUM_THREADS ?= 1
export MKL_NUM_THREADS ?= 1

.PHONY: help venv warm test test-fast lint format type bench peers train clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*##' $(MAKEFILE_LIST) | awk 'BEGIN{FS=":.*## "}{printf "  make %-10s %s\n", $$1, $$2}'

# The last step compiles the numba kernels make train needs into numba's cache (farmcover/**/__pycache__),
# so the first make train loads them instead of compiling them (docs/training.md).
$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[$(EXTRAS)]'
	$(BIN)/python -m farmcover.train.warmup scenarios/two_drones.yaml
	touch $(STAMP)

venv: $(STAMP)  ## create .venv from constraints.txt (tested versions, CPU torch), fill numba's cache

warm: $(STAMP)  ## compile (or load) the numba kernels of make train again, e.g. after editing a kernel
	$(BIN)/python -m farmcover.train.warmup scenarios/two_drones.yaml

test: $(STAMP)  ## run the test suite
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q

test-fast: $(STAMP)  ## tests without the slow regression checks
	$(BIN)/python -m pytest -n 2 --dist loadgroup -q -m "not slow"

lint: $(STAMP)  ## ruff lint + format check, mypy
	$(BIN)/ruff check farmcover tests
	$(BIN)/ruff format --check farmcover tests
	$(BIN)/mypy

format: $(STAMP)  ## apply ruff format and safe fixes
	$(BIN)/ruff format farmcover tests
	$(BIN)/ruff check --fix farmcover tests

# The peers of farmcover benchmark env --peers (DSSE, VMAS, MPE2) and train --peers (SB3 PPO through SuperSuit
# on DSSE) in a venv of their own, so their dependencies (gym, pygame, matplotlib 3.8) never meet farmcover's;
# the benchmarks run them as subprocesses.
peers:  ## create .venv-peers (DSSE, VMAS, MPE2, SB3, SuperSuit; CPU torch) from constraints-peers.txt
	test -x .venv-peers/bin/python || $(PYTHON) -m venv .venv-peers
	.venv-peers/bin/python -m pip install -q --upgrade pip
	.venv-peers/bin/python -m pip install -q -c constraints-peers.txt dsse vmas mpe2 stable_baselines3 supersuit

train: $(STAMP)  ## short PPO run on two_drones (~3 min on 2 cores); the policy lands in runs/two_drones
	$(BIN)/farmcover train scenarios/two_drones.yaml --quick --out runs/two_drones $(if $(wildcard runs/two_drones/run.json),--resume,)

bench: $(STAMP)  ## environment and planner benchmarks (numbers for docs/results.md)
	$(BIN)/farmcover benchmark env
	$(BIN)/farmcover benchmark planners

clean:  ## remove the venv and caches
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis
