"""Proxy for the null-subgoal deadlock: a saved model's test episodes with and without redraws.

A deterministic goal hierarchy can stall for the rest of an episode: standing still, its upper level
proposes a subgoal the bottom level already achieves there (the 5-D subgoal test passes before it
acts), the attempt ends after one primitive action that does not move the robot, and the same state
gives the same proposal again. ``null_subgoal_redraws`` (``sb3_hrlmg.hierarchy.settings``) draws such a
proposal again with the level's exploration.

This diagnosis loads one saved model several times, with ``null_subgoal_redraws`` overridden to each
of ``--redraws`` (and ``null_subgoal_redraw_noise`` to each of ``--redraw-noise``), and plays the same
deterministic episodes (same seed) with each. It prints, per setting, the success rate, goals
reached, the fall rate and the share of *stalled* episodes: failed ones whose robot moved less than
``--stall-distance`` in (x, y) over their last ``--stall-steps``
steps without having fallen. It changes the test-time behaviour only; the model is not retrained,
so it tells how much of the test failure the deadlock is, not what training with the rule gives.

Example (the published Ant model)::

    python -m sb3_hrlmg.diagnose stalls --model models/hrlmg_ant2.zip --env AntMultiGoal-v0 \\
        --n-goals 2 --episodes 100 --redraws 0 10 --json ant2_stalls.json
    python -m sb3_hrlmg.diagnose stalls --model models/hrlmg_ant2.zip --env AntMultiGoal-v0 \\
        --n-goals 2 --episodes 100 --redraws 10 --redraw-noise exploration gaussian --json ant2_stalls_noise.json
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from sb3_hrlmg.analysis.evaluation import EpisodeRecord, run_episodes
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


def stalled(record: EpisodeRecord, steps: int, distance: float) -> bool:
    """A failed episode that ended standing (not fallen) and moved less than ``distance`` over its last ``steps``."""
    if record.success or record.fell_over or record.length < steps:
        return False
    tail = record.path[-(steps + 1) :]  # (steps + 1, 2)
    return float(np.linalg.norm(tail - tail[0], axis=1).max()) < distance


def proxy_metrics(records: list[EpisodeRecord], args: argparse.Namespace, start: float) -> dict[str, Any]:
    """Success, goals reached, fall and stall rates, episode length and wall time of ``records``."""
    n = len(records)
    return {
        "episodes": n,
        "success_rate": sum(record.success for record in records) / n,
        "goals_reached": sum(record.goals_reached for record in records) / n,
        "fell_over_rate": sum(bool(record.fell_over) for record in records) / n,
        "stalled_rate": sum(stalled(record, args.stall_steps, args.stall_distance) for record in records) / n,
        "ep_len": sum(record.length for record in records) / n,
        "wall_time_s": round(time.time() - start, 1),
    }


def evaluate_setting(args: argparse.Namespace, redraws: int, noise: str) -> dict[str, Any]:
    """The metrics of ``args.episodes`` deterministic episodes with ``null_subgoal_redraws=redraws``
    drawn with ``null_subgoal_redraw_noise=noise``."""
    overrides = {**args.load_kwargs, "null_subgoal_redraws": redraws, "null_subgoal_redraw_noise": noise}
    env = make_env(args.env, args.env_kwargs, n_goals=args.n_goals)
    model = load_hierarchy(args.model, args.algo, **overrides)
    check_model_env(model, env, args.env)
    start = time.time()
    records = run_episodes(model, env, args.episodes, deterministic=True, seed=args.seed)
    return {"null_subgoal_redraws": redraws, "null_subgoal_redraw_noise": noise, **proxy_metrics(records, args, start)}


def add_stall_arguments(parser: argparse.ArgumentParser) -> None:
    """``--stall-steps`` and ``--stall-distance``: what :func:`stalled` counts (the falls' proxy counts the same)."""
    parser.add_argument("--stall-steps", type=int, default=200)
    parser.add_argument("--stall-distance", type=float, default=0.1, help="(x, y) distance, the env's units")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_model_arguments(parser)
    add_env_arguments(parser)
    add_episode_arguments(parser, episodes=100, seed_help="seed of the first reset (every setting: the same)")
    parser.add_argument("--redraws", type=int, nargs="+", default=[0, 10], help="null_subgoal_redraws values")
    parser.add_argument(
        "--redraw-noise",
        nargs="+",
        default=["exploration"],
        choices=["exploration", "gaussian"],
        help="null_subgoal_redraw_noise values, each with every --redraws value above 0",
    )
    add_stall_arguments(parser)
    add_json_argument(parser)


def run(args: argparse.Namespace) -> None:
    results = []
    settings = [
        (redraws, noise) for redraws in args.redraws for noise in (args.redraw_noise if redraws else ["exploration"])
    ]
    for redraws, noise in settings:
        result = evaluate_setting(args, redraws, noise)
        results.append(result)
        print(json.dumps(result), flush=True)
    if args.json:
        write_json(args.json, {"args": recorded_args(args), "results": results})
