"""Why the Ant falls over: what it was asked to reach before a fall, and which test-time limits prevent falls.

Two modes, on one saved Ant model's deterministic episodes:

``precursors``
    Keeps, at every primitive step, the subgoal the bottom level pursues (from the prediction state).
    For the episodes in which the ant falls over (``info["fell_over"]``), it compares the subgoals of
    the ``--window`` steps before the fall with those of all steps: the torso height's distance from
    the standing height (``--stand-z``) and the planar speed the subgoal asks for. A fall preceded by
    unusual height or speed targets points at the upper level's proposals (their bounds); a fall under
    ordinary targets points at the bottom level's gait. Prints one JSON line.

``proxy``
    The upper actuator level proposes 5-D subgoals (x, y, z, vx, vy) anywhere in the environment's
    subgoal box (torso height z in [0, 1], planar velocities in [-3, 3]). This mode plays the same
    deterministic episodes (same seed) with the proposals of the actuator's top level clipped, after
    they are made, to each ``--z-range`` (torso height) and each ``--speed-cap`` (largest |vx|, |vy|),
    and with the bottom level's primitive actions multiplied by each ``--action-scale`` (gentler
    torques). It prints, per setting, one JSON line: the success rate, goals reached, the fall rate and
    the share of stalled episodes (as the ``stalls`` diagnosis counts them). It changes test-time
    behaviour only; the model is not retrained, so a setting that lowers the fall rate here without
    costing success is a candidate for training with it, not a result about training with it.

Examples (the published Ant model)::

    python -m sb3_hrlmg.diagnose falls precursors --model models/hrlmg_ant2.zip --episodes 40 \\
        --load-kwargs '{"null_subgoal_redraws": 10}' --json fall_precursors.json
    python -m sb3_hrlmg.diagnose falls proxy --model models/hrlmg_ant2.zip --episodes 100 \\
        --z-range none 0.3:0.8 0.4:0.7 --speed-cap none 1.5 --json subgoal_box.json
    python -m sb3_hrlmg.diagnose falls proxy --model models/hrlmg_ant2.zip --episodes 100 \\
        --action-scale 1.0 0.8 0.6 --json action_scale.json
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_hrlmg.analysis.evaluation import run_episodes
from sb3_hrlmg.diagnose.common import (
    add_env_arguments,
    add_episode_arguments,
    add_json_argument,
    add_model_arguments,
    check_model_env,
    load_hierarchy,
    make_env,
    recorded_args,
    write_json,
)
from sb3_hrlmg.diagnose.stalls import add_stall_arguments, proxy_metrics
from sb3_hrlmg.envs import ROBOTICS_ENV_IDS

#: positions of the torso height and the planar velocities in the Ant's 5-D subgoal (x, y, z, vx, vy)
HEIGHT, VELOCITY = 2, slice(3, 5)
#: the tasks this diagnosis reads: an ant that can fall, its 5-D subgoals (x, y, z, vx, vy)
ANT_TASKS = (
    "AntMultiGoal-v0",
    "AntFourRoomsMultiGoal-v0",
    # the Gymnasium ant in Gymnasium-Robotics' mazes (sb3_hrlmg.envs.robotics), the same 5-D subgoal
    *(env_id for env_id in ROBOTICS_ENV_IDS if "AntMaze" in env_id),
)


# ------------------------------------------------------------------ precursors
def subgoal_features(subgoals: np.ndarray, stand_z: float) -> dict[str, float]:
    """Mean |z - stand_z| and mean planar speed of ``subgoals`` ``(steps, 5)`` (x, y, z, vx, vy)."""
    return {
        "height_offset": round(float(np.abs(subgoals[:, 2] - stand_z).mean()), 3),
        "planar_speed": round(float(np.linalg.norm(subgoals[:, 3:5], axis=1).mean()), 3),
        "steps": len(subgoals),
    }


def precursors_report(
    model: Any, env: gym.Env, episodes: int, seed: int, window: int, stand_z: float
) -> dict[str, Any]:
    """The bottom level's subgoals in the ``window`` steps before each fall against those of all steps,
    over ``episodes`` deterministic episodes (episode ``k`` reset with ``seed + k``)."""
    bottom_goal = model.actuator.subgoal_slice(0)  # the bottom level's subgoal in the prediction state
    before_falls: list[np.ndarray] = []
    every_step: list[np.ndarray] = []
    falls = 0
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed + episode)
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
                before_falls.extend(subgoals[-window:])
                break
        every_step.extend(subgoals)
    return {
        "episodes": episodes,
        "falls": falls,
        "before_falls": subgoal_features(np.array(before_falls), stand_z) if before_falls else None,
        "all_steps": subgoal_features(np.array(every_step), stand_z),
    }


def run_precursors(args: argparse.Namespace) -> None:
    env = make_env(args.env, args.env_kwargs, ANT_TASKS, n_goals=args.n_goals)
    model = load_hierarchy(args.model, args.algo, **args.load_kwargs)
    check_model_env(model, env, args.env)
    result = precursors_report(model, env, args.episodes, args.seed, args.window, args.stand_z)
    print(json.dumps(result), flush=True)
    if args.json:
        write_json(args.json, {"args": recorded_args(args), **result})


# ------------------------------------------------------------------ proxy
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


def scaled_unscale(unscale: Callable[[np.ndarray], np.ndarray], factor: float) -> Callable[[np.ndarray], np.ndarray]:
    """``unscale`` (the bottom level's map from ``[-1, 1]`` to torques) times ``factor``."""

    def scale(scaled: np.ndarray) -> np.ndarray:
        return np.asarray(unscale(scaled)) * factor

    return scale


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


def evaluate_setting(
    args: argparse.Namespace, z_range: tuple[float, float] | None, speed_cap: float | None, action_scale: float
) -> dict[str, Any]:
    """The metrics of ``args.episodes`` deterministic episodes with the top level's proposals clipped
    and the bottom level's actions scaled (a fresh copy of the model for each setting)."""
    env = make_env(args.env, args.env_kwargs, ANT_TASKS, n_goals=args.n_goals)
    model = load_hierarchy(args.model, args.algo, **args.load_kwargs)
    check_model_env(model, env, args.env)
    top = model.actuator.levels[-1]
    top.unscale = clipped_unscale(top.unscale, z_range, speed_cap)  # type: ignore[method-assign, assignment]
    if action_scale != 1.0:
        bottom = model.actuator.levels[0]
        bottom.unscale = scaled_unscale(bottom.unscale, action_scale)  # type: ignore[method-assign, assignment]
    start = time.time()
    records = run_episodes(model, env, args.episodes, deterministic=True, seed=args.seed)
    setting = {"z_range": z_range, "speed_cap": speed_cap, "action_scale": action_scale}
    return {**setting, **proxy_metrics(records, args, start)}


def run_proxy(args: argparse.Namespace) -> None:
    results = []
    settings = [(z, cap, factor) for z in args.z_range for cap in args.speed_cap for factor in args.action_scale]
    for z_range, speed_cap, action_scale in settings:
        result = evaluate_setting(args, z_range, speed_cap, action_scale)
        results.append(result)
        print(json.dumps(result), flush=True)
        if args.json:  # written after every setting, so a stopped run keeps what it measured
            write_json(args.json, {"args": recorded_args(args), "results": results})


# ------------------------------------------------------------------ command line
def add_arguments(parser: argparse.ArgumentParser) -> None:
    modes = parser.add_subparsers(dest="mode", required=True, metavar="{precursors,proxy}")
    precursors = modes.add_parser(
        "precursors",
        help="the bottom level's subgoals before a fall against those of all steps",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_model_arguments(precursors, "a saved HRL-MG or HAC model (.zip) of an Ant task")
    add_env_arguments(precursors)
    add_episode_arguments(precursors, episodes=40, seed_help="seed of episode k's reset: seed + k")
    precursors.add_argument("--window", type=int, default=40, help="steps before a fall that are compared")
    precursors.add_argument("--stand-z", type=float, default=0.55, help="the torso height of the standing ant")
    add_json_argument(precursors)

    proxy = modes.add_parser(
        "proxy",
        help="test episodes with the subgoals clipped or the torques scaled: falls, success, stalls",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_model_arguments(proxy, "a saved HRL-MG or HAC model (.zip) of an Ant task")
    add_env_arguments(proxy)
    add_episode_arguments(proxy, episodes=100, seed_help="seed of the first reset (every setting: the same)")
    proxy.add_argument("--z-range", type=parse_range, nargs="+", default=[None], help="'none' or LO:HI, each")
    proxy.add_argument("--speed-cap", type=parse_cap, nargs="+", default=[None], help="'none' or a speed, each")
    proxy.add_argument(
        "--action-scale", type=float, nargs="+", default=[1.0], help="factors in (0, 1] of the bottom's torques"
    )
    add_stall_arguments(proxy)
    add_json_argument(proxy)


def run(args: argparse.Namespace) -> None:
    {"precursors": run_precursors, "proxy": run_proxy}[args.mode](args)
