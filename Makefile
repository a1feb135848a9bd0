# nonholo-envs: every target sets up its own virtual environment first.
#   make compare - set up and run the main job: the analytic controllers and the shipped agents
#                  on the same seeded DiskTrack episodes (out/compare/report.md)
#   make test    - set up and run the linter and the test suite
#   make demo    - simulate both plants (exact and printed models), write out/demo.png
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: setup compare demo test test-fast bench lint derive clean-cache

COMPARE_POLICIES ?= thesis,lean,zoo:disktrack-nu-bc,zoo:disktrack-nu-ppo,zoo:disktrack-torque-residual-rand

setup: $(STAMP)

# torch first, pinned to the CPU build on this machine's disk (a bare torch pulls CUDA)
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install torch==2.13.0
	$(BIN)/pip install -e ".[test]"
	$(BIN)/nonholo compile
	touch $(STAMP)

compare: setup
	$(BIN)/nonholo compare nonholo/DiskTrack-v0 --policies $(COMPARE_POLICIES) --episodes 20 \
		--seed 7000 --out out/compare

demo: setup
	$(BIN)/nonholo demo --out out

lint: setup
	$(BIN)/ruff check .

test: lint
	$(BIN)/nonholo compile
	$(BIN)/python -m pytest -n 2

test-fast: setup
	$(BIN)/nonholo compile
	$(BIN)/python -m pytest -n 2 -m "not slow"

bench: setup
	$(BIN)/pip install -e ".[bench]"
	$(BIN)/nonholo bench all

# regenerate nonholo_envs/plants/_*_generated.py from the sympy derivations
derive: setup
	$(BIN)/python -m nonholo_envs.derivation

# numba's cache does not follow edits of callees in other modules; clear it after editing kernels
clean-cache:
	find nonholo_envs baselines benchmarks agents -name '*.nbi' -o -name '*.nbc' -o -name '*.nbi.lock' | xargs rm -f
