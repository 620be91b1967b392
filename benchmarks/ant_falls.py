"""How often each ant falls over under uniformly random torques: the Gymnasium ant of the AntMaze against
the package's HAC ant.

A random policy is what the hierarchies' levels act like before they learn (and 30% of their actions
later), so a body that flips under random torques loses whole training episodes: a fallen ant cannot
get up. Per environment and torque scale s (random torques uniform in [-s, s]): the share of episodes in
which the torso's up axis points downwards at some
step (``info["fell_over"]``) and the median step of the first fall, over ``--episodes`` episodes of
``--steps`` random actions (no goal ends an episode early here: the goals are pinned far away)::

    python benchmarks/ant_falls.py --json benchmarks/results/ant_falls.json

``--env-kwargs`` changes the AntMaze's ant, e.g. torques held for 15 frames over the same 35 s::

    python benchmarks/ant_falls.py --steps 234 --env-kwargs '{"frame_skip": 15, "max_steps_per_goal": 234}' \
        --only-antmaze --json benchmarks/results/ant_falls_frame_skip15.json
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_hrlmg  # noqa: F401  (registers the environments)

ENVIRONMENTS = ("sb3_hrlmg/AntMaze_UMaze-v5", "AntMultiGoal-v0")


def git_commit() -> str | None:
    try:
        command = ["git", "rev-parse", "--short", "HEAD"]
        return subprocess.run(command, capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return None


def falls(
    env_id: str, episodes: int, steps: int, seed: int, scale: float, env_kwargs: dict[str, Any] | None = None
) -> dict[str, Any]:
    """Random-torque episodes on ``env_id`` (torques uniform in ``[-scale, scale]``): the share that fall and when."""
    env = gym.make(env_id, n_goals=1, **(env_kwargs or {}))
    far_goal = env.unwrapped.goal_spec.goal_space.high.copy()  # a corner: not reached by a random walk
    rng = np.random.default_rng(seed)
    first_falls: list[int] = []
    for episode in range(episodes):
        env.reset(seed=seed + episode, options={"goals": far_goal[None]})
        env.action_space.seed(seed + episode)
        for step in range(1, steps + 1):
            _, _, terminated, truncated, info = env.step(rng.uniform(-scale, scale, env.action_space.shape))
            if info["fell_over"]:
                first_falls.append(step)
                break
            if terminated or truncated:
                break
    return {
        "env": env_id,
        "env_kwargs": env_kwargs or {},
        "torque_scale": scale,
        "episodes": episodes,
        "steps": steps,
        "fall_rate": len(first_falls) / episodes,
        "median_first_fall_step": float(np.median(first_falls)) if first_falls else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--steps", type=int, default=500, help="random actions per episode (the ant reacher's limit)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scales", type=float, nargs="+", default=[1.0, 0.5, 0.3], help="torque scales to try")
    parser.add_argument(
        "--env-kwargs", type=json.loads, default=None, help="JSON dict for the AntMaze, e.g. '{\"frame_skip\": 15}'"
    )
    parser.add_argument("--only-antmaze", action="store_true", help="leave out the package's HAC ant")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()
    if args.env_kwargs is not None and not isinstance(args.env_kwargs, dict):
        parser.error(f"--env-kwargs must be a JSON dict, got {args.env_kwargs!r}")
    environments = ENVIRONMENTS[:1] if args.only_antmaze else ENVIRONMENTS
    rows = [
        falls(env_id, args.episodes, args.steps, args.seed, scale, args.env_kwargs if "AntMaze" in env_id else None)
        for env_id in environments
        for scale in args.scales
    ]
    for row in rows:
        when = row["median_first_fall_step"]
        print(
            f"{row['env']} {json.dumps(row['env_kwargs'])}, torques x {row['torque_scale']}: "
            f"{row['fall_rate']:.2f} of {row['episodes']} episodes fall, median first fall at step {when}"
        )
    if args.json is not None:
        report = {"commit": git_commit(), "machine": platform.machine(), "args": vars(args) | {"json": str(args.json)}}
        args.json.write_text(json.dumps({**report, "rows": rows}, indent=2) + "\n")


if __name__ == "__main__":
    main()
