"""Where a goal level's update spends its time: the matrix products against everything else.

The learner of asynchronous training does only the levels' updates, so its speed caps how many
actors can keep it busy. This fills an Ant model's buffers (``--warm-steps`` of ``learn`` without
updates), then runs ``--phases`` training phases of each continuous level (``gradient_steps``
updates of ``batch_size``) under ``torch.profiler`` and prints, per level, the wall-clock per update
and its split: the matrix products (``aten::addmm``, ``mm``, ``bmm``: the arithmetic of the MLPs and
their gradients), the other torch operators (elementwise, reductions, optimizer kernels, copies),
and what is left (Python, autograd bookkeeping and operator dispatch)::

    python benchmarks/profile_level_update.py --json benchmarks/results/profile_level_update_ant.json
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch as th
from torch.profiler import ProfilerActivity, profile

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HRLMG

MATRIX_PRODUCTS = {"aten::addmm", "aten::mm", "aten::bmm", "aten::matmul", "aten::linear"}


def split(level: Any, phases: int, gradient_steps: int, batch_size: int) -> dict[str, float]:
    """Wall-clock per update and its shares (matrix products, other operators, the rest)."""
    level.train(gradient_steps, batch_size, 1.0)  # warm the allocator and the optimizer state
    with profile(activities=[ProfilerActivity.CPU]) as profiler:
        started = time.perf_counter()
        for _ in range(phases):
            level.train(gradient_steps, batch_size, 1.0)
        elapsed = time.perf_counter() - started
    matrix_us = other_us = 0.0
    for event in profiler.key_averages():
        # self time: an operator's own, without the operators it calls (no double counting)
        if event.key in MATRIX_PRODUCTS:
            matrix_us += event.self_cpu_time_total
        elif event.key.startswith("aten::"):
            other_us += event.self_cpu_time_total
    total_us = elapsed * 1e6
    updates = phases * gradient_steps
    return {
        "ms_per_update": round(total_us / updates / 1000, 2),
        "matrix_products": round(matrix_us / total_us, 3),
        "other_operators": round(other_us / total_us, 3),
        "python_and_dispatch": round(max(total_us - matrix_us - other_us, 0.0) / total_us, 3),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--warm-steps", type=int, default=5_000)
    parser.add_argument("--phases", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    th.set_num_threads(1)  # as the learner trains (torch_num_threads=1)
    model = HRLMG(gym.make(args.env), seed=args.seed, learning_starts=10**9)
    model.learn(args.warm_steps)
    settings = model.actuator_settings
    assert settings.gradient_steps is not None and settings.batch_size is not None
    result: dict[str, Any] = {
        "env": args.env,
        "gradient_steps": settings.gradient_steps,
        "batch_size": settings.batch_size,
        "torch": th.__version__,
        "levels": {
            name: split(level, args.phases, settings.gradient_steps, settings.batch_size)
            for name, level in model._goal_levels().items()
        },
    }
    print(json.dumps(result, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
