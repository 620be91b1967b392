# The one entry point of the project: CI (.ci/run) calls these same targets.
#
#   make install       torch (CPU wheel, pinned) + the package, editable, with the dev extras
#   make system-deps   Debian packages for headless MuJoCo rendering (Mesa EGL); needs root or sudo
#   make main          the project's main job (see MAIN below)
#   make test          the test suite (without the `slow` tests)
#   make check         lint + type + test
#   make lint / format / type   ruff check, ruff format, mypy
#   make test-slow     the `slow` learning checks (minutes each)
#   make example       a random rollout on an environment (examples/random_rollout.py)
#   make bench-envs    environment step-rate benchmark
#
# Every Python command goes through $(PYTHON), so `make test PYTHON=.venv/bin/python` works.

PYTHON ?= python
PIP ?= $(PYTHON) -m pip

# torch is installed first and explicitly: a bare `torch` (or a range that admits a newer release)
# would make pip fetch a multi-GB CUDA build. This pin satisfies the CPU wheel kept on the CI image.
TORCH_SPEC ?= torch==2.13.0
# The packaging test builds a wheel without build isolation: it needs a setuptools with bdist_wheel.
BUILD_SPEC ?= setuptools>=70.1

# Headless rendering for MuJoCo: EGL through Mesa's software drivers (MUJOCO_GL=egl), no GPU or
# display needed. Debian bookworm package names.
SYSTEM_PACKAGES ?= libegl1 libgl1 libglvnd0 libgles2 libopengl0 libegl-mesa0 libgl1-mesa-dri libglx-mesa0
SUDO := $(shell [ "$$(id -u)" = 0 ] || echo sudo)

# Offscreen rendering backend used by tests, examples and the main job.
MUJOCO_GL ?= egl
export MUJOCO_GL

# The main job: train and evaluate HRL-MG on PointMultiGoal-v0 (progress bar, TensorBoard logs in runs/).
# Override on the command line: `make main MAIN="..."`.
MAIN ?= $(PYTHON) examples/train_hrlmg.py
PYTEST_ARGS ?= -q -x --timeout=900
BENCH_ARGS ?= --json benchmarks/results/bench_envs.json
LINT_PATHS ?= .

.PHONY: help install system-deps main example test test-slow lint format type check bench-envs

help:
	@sed -n '2,13p' Makefile

install:
	$(PIP) install "$(TORCH_SPEC)" "$(BUILD_SPEC)"
	$(PIP) install -e ".[dev]"

system-deps:
	DEBIAN_FRONTEND=noninteractive $(SUDO) apt-get install -y --no-install-recommends $(SYSTEM_PACKAGES)

main: install
	$(MAIN)

example:
	$(PYTHON) examples/random_rollout.py

test: install
	$(PYTHON) -m pytest $(PYTEST_ARGS)

# The long learning checks that `make test` leaves out (pyproject's addopts select `not slow`).
test-slow: install
	$(PYTHON) -m pytest $(PYTEST_ARGS) -m slow

lint:
	$(PYTHON) -m ruff check $(LINT_PATHS)
	$(PYTHON) -m ruff format --check $(LINT_PATHS)

format:
	$(PYTHON) -m ruff check --fix $(LINT_PATHS)
	$(PYTHON) -m ruff format $(LINT_PATHS)

type:
	$(PYTHON) -m mypy

check: lint type test

bench-envs:
	$(PYTHON) benchmarks/bench_envs.py $(BENCH_ARGS)
