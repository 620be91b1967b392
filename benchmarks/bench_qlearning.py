"""Training speed of tabular Q-learning on the maze: ``QLearning.learn`` steps per second by ``n_agents``.

For each ``n_agents`` (1: the environment stepped in Python; more: agents side by side in numpy, see
``QLearning``), a fresh seeded model learns ``--steps`` steps on ``Maze2DMultiGoal-v0`` with 2 goals
(``--m``, ``--env-kwargs``), and the wall-clock of ``learn`` (no test episodes, no logging) gives
``num_timesteps / seconds``. The numbers depend on the machine and on what else runs on it: say so
beside them. ``--json`` writes them with the settings::

    python benchmarks/bench_qlearning.py --m 5 --n-agents 1 64 256 1024 --json results/bench_qlearning.json
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.experiments.protocol import git_commit
from sb3_hrlmg.qlearning import QLearning

ENV_ID = "Maze2DMultiGoal-v0"


def measure(n_agents: int, steps: int, env_kwargs: dict[str, Any], seed: int) -> dict[str, Any]:
    """One timed ``learn(steps)`` of a fresh ``QLearning(n_agents=...)``."""
    model = QLearning(gym.make(ENV_ID, **env_kwargs), n_agents=n_agents, seed=seed)
    start = time.perf_counter()
    model.learn(steps, log_interval=0)
    seconds = time.perf_counter() - start
    return {
        "n_agents": n_agents,
        "timesteps": int(model.num_timesteps),
        "seconds": round(seconds, 3),
        "steps_per_s": round(model.num_timesteps / seconds, 1),
        "episodes": int(model._episode_num),
    }


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--m", type=int, default=5, help="maze difficulty (n = 11 + 2 m)")
    parser.add_argument("--n-agents", type=int, nargs="+", default=[1, 64, 256, 1024])
    parser.add_argument("--steps", type=int, default=1_000_000, help="steps per measurement with n_agents > 1")
    parser.add_argument("--steps-single", type=int, default=200_000, help="steps of the n_agents = 1 measurement")
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of further maze keywords")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--note", default="", help="a note stored with the numbers (e.g. what else ran)")
    parser.add_argument("--json", type=Path, default=None, help="write the results here")
    return parser.parse_args(argv)


def main(argv: Sequence[str] | None = None) -> int:
    args = parse_args(argv)
    env_kwargs = {"m": args.m, "n_goals": 2, **json.loads(args.env_kwargs)}
    rows = []
    for n_agents in args.n_agents:
        row = measure(n_agents, args.steps_single if n_agents == 1 else args.steps, env_kwargs, args.seed)
        rows.append(row)
        print(json.dumps(row), flush=True)
    base = next((row["steps_per_s"] for row in rows if row["n_agents"] == 1), None)
    if base:
        for row in rows:
            row["speedup"] = round(row["steps_per_s"] / base, 1)
    result = {
        "benchmark": "benchmarks/bench_qlearning.py",
        "argv": sys.argv[1:] if argv is None else list(argv),
        "commit": git_commit(),
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform()},
        "load_average": [round(x, 2) for x in os.getloadavg()],
        "env_id": ENV_ID,
        "env_kwargs": env_kwargs,
        "note": args.note,
        "rows": rows,
    }
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(result, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
