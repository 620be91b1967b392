"""Proxy for the Ant's falls: a saved model's test episodes with its subgoals or its actions held in.

The upper actuator level proposes 5-D subgoals (x, y, z, vx, vy) anywhere in the environment's subgoal
box (torso height z in [0, 1], planar velocities in [-3, 3]). Before a fall, the subgoals asked for
torso heights further from standing than usual (results/README.md, "The stalls are a null-subgoal
deadlock"). This script loads one saved model and plays the same deterministic episodes (same seed)
with the proposals of the actuator's top level clipped, after they are made, to each ``--z-range``
(torso height) and each ``--speed-cap`` (largest |vx|, |vy|), and with the bottom level's primitive
actions multiplied by each ``--action-scale`` (gentler torques). It prints, per setting, the success
rate, goals reached, the fall rate and the share of stalled episodes (as ``null_subgoal_proxy.py``
counts them).

It changes test-time behaviour only; the model is not retrained, so a setting that lowers the fall
rate here without costing success is a candidate for training with it, not a result about training
with it.

Example (the defaults' seed 0 after 20 batches)::

    python benchmarks/fall_proxy.py --model results/ant2_redraws/checkpoint_seed0/model.zip \\
        --episodes 100 --z-range none 0.3:0.8 0.4:0.7 --speed-cap none 1.5 \\
        --json results/ant2_redraws/subgoal_box_seed0_batch20.json
    python benchmarks/fall_proxy.py --model results/ant2_redraws/checkpoint_seed0/model.zip \\
        --episodes 100 --action-scale 1.0 0.8 0.6 --json results/ant2_redraws/action_scale_seed0_batch20.json
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from null_subgoal_proxy import proxy_metrics

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.evaluation import run_episodes

#: positions of the torso height and the planar velocities in the Ant's 5-D subgoal (x, y, z, vx, vy)
HEIGHT, VELOCITY = 2, slice(3, 5)


def clipped_unscale(
    unscale: Callable[[np.ndarray], np.ndarray], z_range: tuple[float, float] | None, speed_cap: float | None
) -> Callable[[np.ndarray], np.ndarray]:
    """``unscale`` (a level's map from ``[-1, 1]`` to subgoals ``(..., 5)``) followed by the clipping."""

    def clip(scaled: np.ndarray) -> np.ndarray:
        subgoals = np.array(unscale(scaled), dtype=np.float64)  # (..., 5)
        if z_range is not None:
            subgoals[..., HEIGHT] = np.clip(subgoals[..., HEIGHT], *z_range)
        if speed_cap is not None:
            subgoals[..., VELOCITY] = np.clip(subgoals[..., VELOCITY], -speed_cap, speed_cap)
        return subgoals

    return clip


def parse_range(text: str) -> tuple[float, float] | None:
    """``"none"`` or ``"LO:HI"``."""
    if text == "none":
        return None
    low, high = (float(part) for part in text.split(":"))
    if not low < high:
        raise argparse.ArgumentTypeError(f"--z-range must be LO:HI with LO < HI, got {text!r}")
    return low, high


def parse_cap(text: str) -> float | None:
    """``"none"`` or a positive speed."""
    if text == "none":
        return None
    cap = float(text)
    if cap <= 0:
        raise argparse.ArgumentTypeError(f"--speed-cap must be 'none' or > 0, got {text!r}")
    return cap


def scaled_unscale(unscale: Callable[[np.ndarray], np.ndarray], factor: float) -> Callable[[np.ndarray], np.ndarray]:
    """``unscale`` (the bottom level's map from ``[-1, 1]`` to torques) times ``factor``."""

    def scale(scaled: np.ndarray) -> np.ndarray:
        return np.asarray(unscale(scaled)) * factor

    return scale


def evaluate_setting(
    args: argparse.Namespace, z_range: tuple[float, float] | None, speed_cap: float | None, action_scale: float
) -> dict[str, Any]:
    """The metrics of ``args.episodes`` deterministic episodes with the top level's proposals clipped
    and the bottom level's actions scaled."""
    algorithm = HAC if args.algo == "hac" else HRLMG
    model = algorithm.load(args.model, **json.loads(args.load_kwargs))
    top = model.actuator.levels[-1]
    top.unscale = clipped_unscale(top.unscale, z_range, speed_cap)  # type: ignore[method-assign]
    if action_scale != 1.0:
        bottom = model.actuator.levels[0]
        bottom.unscale = scaled_unscale(bottom.unscale, action_scale)  # type: ignore[method-assign]
    env = gym.make(args.env, n_goals=args.n_goals, **json.loads(args.env_kwargs))
    start = time.time()
    records = run_episodes(model, env, args.episodes, deterministic=True, seed=args.seed)
    setting = {"z_range": z_range, "speed_cap": speed_cap, "action_scale": action_scale}
    return {**setting, **proxy_metrics(records, args, start)}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", required=True, help="a saved HRLMG or HAC model (.zip) of an Ant task")
    parser.add_argument("--algo", choices=["hrlmg", "hac"], default="hrlmg")
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of extra environment kwargs")
    parser.add_argument("--load-kwargs", default="{}", help="JSON dict of attributes to override at load")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=30_000, help="seed of the first reset (every setting: the same)")
    parser.add_argument("--z-range", type=parse_range, nargs="+", default=[None], help="'none' or LO:HI, each")
    parser.add_argument("--speed-cap", type=parse_cap, nargs="+", default=[None], help="'none' or a speed, each")
    parser.add_argument(
        "--action-scale", type=float, nargs="+", default=[1.0], help="factors in (0, 1] of the bottom's torques"
    )
    parser.add_argument("--stall-steps", type=int, default=200)
    parser.add_argument("--stall-distance", type=float, default=0.1, help="(x, y) distance, the env's units")
    parser.add_argument("--json", default=None, help="write the results here")
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    results = []
    settings = [(z, cap, factor) for z in args.z_range for cap in args.speed_cap for factor in args.action_scale]
    for z_range, speed_cap, action_scale in settings:
        result = evaluate_setting(args, z_range, speed_cap, action_scale)
        results.append(result)
        print(json.dumps(result), flush=True)
        if args.json:  # written after every setting, so a stopped run keeps what it measured
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps({"args": vars(args), "results": results}, indent=2) + "\n")


if __name__ == "__main__":
    main()
