"""What the bottom level was asked to reach before the ant fell over.

Plays deterministic episodes of a saved Ant model and keeps, at every primitive step, the subgoal the
bottom level pursues (from the prediction state). For the episodes in which the ant falls over
(``info["fell_over"]``), it compares the subgoals of the ``--window`` steps before the fall with those
of all steps: the torso height's distance from the standing height (``--stand-z``) and the planar
speed the subgoal asks for. A fall preceded by unusual height or speed targets points at the upper
level's proposals (their bounds); a fall under ordinary targets points at the bottom level's gait.

Example (the published Ant model, with the null-subgoal redraws its users get by default now)::

    python benchmarks/fall_precursors.py --model models/hrlmg_ant2.zip --episodes 40 \\
        --load-kwargs '{"null_subgoal_redraws": 10}' --json results/null_subgoal/fall_precursors.json
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HRLMG


def subgoal_features(subgoals: np.ndarray, stand_z: float) -> dict[str, float]:
    """Mean |z - stand_z| and mean planar speed of ``subgoals`` ``(steps, 5)`` (x, y, z, vx, vy)."""
    return {
        "height_offset": round(float(np.abs(subgoals[:, 2] - stand_z).mean()), 3),
        "planar_speed": round(float(np.linalg.norm(subgoals[:, 3:5], axis=1).mean()), 3),
        "steps": len(subgoals),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", required=True)
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--seed", type=int, default=30_000, help="seed of episode k's reset: seed + k")
    parser.add_argument("--window", type=int, default=40, help="steps before a fall that are compared")
    parser.add_argument("--stand-z", type=float, default=0.55, help="the torso height of the standing ant")
    parser.add_argument("--load-kwargs", default="{}", help="JSON dict of overrides for HRLMG.load")
    parser.add_argument("--json", default=None)
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")

    model = HRLMG.load(args.model, **json.loads(args.load_kwargs))
    env = gym.make(args.env, n_goals=args.n_goals)
    bottom_goal = model.actuator.subgoal_slice(0)  # the bottom level's subgoal in the prediction state
    before_falls: list[np.ndarray] = []
    every_step: list[np.ndarray] = []
    falls = 0
    for episode in range(args.episodes):
        obs, _ = env.reset(seed=args.seed + episode)
        state: Any = None
        start = np.ones(1, dtype=bool)
        subgoals: list[np.ndarray] = []
        done = False
        while not done:
            batch = {key: value[None] for key, value in obs.items()}
            action, state = model.predict(batch, state=state, episode_start=start, deterministic=True)
            start = np.zeros(1, dtype=bool)
            subgoals.append(np.array(state[0][bottom_goal]))
            obs, _, terminated, truncated, info = env.step(action[0])
            done = terminated or truncated
            if info.get("fell_over"):
                falls += 1
                before_falls.extend(subgoals[-args.window :])
                break
        every_step.extend(subgoals)
    result = {
        "episodes": args.episodes,
        "falls": falls,
        "before_falls": subgoal_features(np.array(before_falls), args.stand_z) if before_falls else None,
        "all_steps": subgoal_features(np.array(every_step), args.stand_z),
    }
    print(json.dumps(result), flush=True)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps({"args": vars(args), **result}, indent=2) + "\n")


if __name__ == "__main__":
    main()
