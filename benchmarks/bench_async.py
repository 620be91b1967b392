"""Synchronous against asynchronous training of HRL-MG, in one run: primitive steps per second of
``learn`` once learning has started, with the same updates per step.

Each configuration builds the same model (today's defaults for the environment, ``learning_starts``
lowered to ``--warmup`` so that the timed part trains), trains ``--warmup`` steps untimed (in the
asynchronous runs this also starts the actors), then times ``learn(--steps)``. ``n_actors=0`` is the
synchronous loop; ``--collect-only`` adds the synchronous loop without updates (``gradient_steps=0``),
the rate a single core's physics and acting allow (the ceiling of one actor). Every run reports its
level updates per primitive step, which must be the same in all of them, and an asynchronous run the
shares of its timed part the learner waited for packets and the actors for room in the queue (the
side that waits less is the bottleneck)::

    python benchmarks/bench_async.py --actors 0 1 --collect-only --json benchmarks/results/bench_async_ant_2cores.json
    # a many-core machine (16 cores): one learner and up to 14 actors, the learner on 1 or 2 threads
    python benchmarks/bench_async.py --actors 0 1 2 4 8 14 --collect-only --json bench_async_ant_16cores.json
    python benchmarks/bench_async.py --actors 4 8 --learner-threads 2 --json bench_async_ant_16cores_2threads.json
    # the synchronous loop with its learners one after another and side by side (training_threads)
    python benchmarks/bench_async.py --actors 0 --training-threads 1 0 \\
        --json benchmarks/results/bench_training_threads_ant.json

Run it with nothing else on the machine: on 2 cores the actor and the learner take one core each.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
from pathlib import Path
from typing import Any

import gymnasium as gym

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HRLMG


def git_commit() -> str | None:
    try:
        command = ["git", "rev-parse", "--short", "HEAD"]
        here = Path(__file__).parent
        return subprocess.run(command, capture_output=True, text=True, check=True, cwd=here).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def measure(
    args: argparse.Namespace,
    n_actors: int,
    gradient_steps: int | None,
    training_threads: int | None = None,
    max_actor_lag: int = 1,
) -> dict[str, Any]:
    """Train ``--warmup`` steps untimed, then time ``--steps`` more; the rate and the updates per step."""
    kwargs: dict[str, Any] = {} if gradient_steps is None else {"gradient_steps": gradient_steps}
    kwargs["training_threads"] = training_threads
    if n_actors:
        kwargs["max_actor_lag"] = max_actor_lag
    if args.learner_threads is not None:
        kwargs["torch_num_threads"] = args.learner_threads
    model = HRLMG(
        gym.make(args.env, n_goals=args.n_goals),
        seed=args.seed,
        learning_starts=args.warmup,
        n_actors=n_actors,
        **kwargs,
    )
    started = time.perf_counter()
    model.learn(args.warmup)
    warmup_s = time.perf_counter() - started
    updates_before = model.bottom.model._n_updates
    steps_before = model.num_timesteps
    if model._actor_pool is not None:
        model._actor_pool.take_timers()  # count the waits of the timed part only
    started = time.perf_counter()
    model.learn(args.steps, reset_num_timesteps=False, log_interval=None)  # no dump resets the waits
    elapsed = time.perf_counter() - started
    steps = model.num_timesteps - steps_before
    updates = model.bottom.model._n_updates - updates_before
    waits: dict[str, float] = {}
    if model._actor_pool is not None:
        learner_wait, actor_wait = model._actor_pool.take_timers()
        # which side is the bottleneck: the one that waits less
        waits = {"learner_wait_share": round(learner_wait, 3), "actor_wait_share": round(actor_wait, 3)}
    model.close_actors()
    return {
        **waits,
        "n_actors": n_actors,
        **({"max_actor_lag": max_actor_lag} if n_actors else {}),
        "training_threads": model._training_thread_count(),
        "gradient_steps": model.actuator_settings.gradient_steps,
        "timed_steps": steps,
        "seconds": round(elapsed, 2),
        "steps_per_s": round(steps / elapsed, 1),
        "bottom_updates_per_step": round(updates / steps, 4),
        "warmup_seconds": round(warmup_s, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--actors", type=int, nargs="+", default=[0, 1], help="n_actors per run (0: synchronous)")
    parser.add_argument("--steps", type=int, default=12_000, help="timed steps of learn (whole episodes run)")
    parser.add_argument("--warmup", type=int, default=3_000, help="untimed steps first; learning starts there")
    parser.add_argument("--collect-only", action="store_true", help="also time the synchronous loop without updates")
    parser.add_argument(
        "--learner-threads", type=int, default=None, help="torch threads of the training process (default: 1)"
    )
    parser.add_argument(
        "--training-threads",
        type=int,
        nargs="+",
        default=[0],
        help="training_threads per run, each with every --actors value (0: the default, one per learner up to the "
        "free cores; 1: the learners one after another)",
    )
    parser.add_argument(
        "--max-actor-lag",
        type=int,
        nargs="+",
        default=[1],
        help="max_actor_lag per asynchronous run, each with every --actors value above 0",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None, help="write the results to this JSON file")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")

    runs = [
        measure(args, n_actors, None, threads or None, lag)
        for threads in args.training_threads
        for n_actors in args.actors
        for lag in (args.max_actor_lag if n_actors else [1])
    ]
    if args.collect_only:
        runs.append({**measure(args, 0, 0), "collect_only": True})
    # the reference: the synchronous loop with its learners one after another where it ran, else the first
    synchronous_runs = [run for run in runs if run["n_actors"] == 0 and not run.get("collect_only")]
    synchronous = min(synchronous_runs, key=lambda run: run["training_threads"], default=None)
    for run in runs:
        if synchronous is not None:
            run["speedup"] = round(run["steps_per_s"] / synchronous["steps_per_s"], 2)
        print(json.dumps(run))
    result = {
        "env": args.env,
        "n_goals": args.n_goals,
        "timed_steps": args.steps,
        "warmup_steps": args.warmup,
        "seed": args.seed,
        "learner_threads": args.learner_threads,
        "commit": git_commit(),
        "cpu_count": os.cpu_count(),
        "machine": platform.machine(),
        "runs": runs,
    }
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
