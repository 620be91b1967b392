"""Where a hierarchy loses episodes in a Gymnasium-Robotics maze: subgoals inside walls, standing, circling.

A subgoal level over a continuous box may propose positions inside the maze's walls (a straight line
towards the goal runs through them); the level below then presses against the wall, and a deterministic
upper level proposes the same again from the same place. This diagnosis plays a saved model's
deterministic test episodes on a ``sb3_hrlmg/PointMaze_*`` / ``sb3_hrlmg/AntMaze_*`` id and reports, over all
episodes and over the failed ones: the share of the top level's proposals whose (x, y) lies in a wall cell,
and per failed episode the maze cells it visited in its last ``--tail`` steps (1-2: stuck in place, more:
circling), how far it ended from its next goal, the cell it ended in and whether it fell over (the ant;
``None`` where the environment does not report falls), and the failures counted per end cell::

    python -m sb3_hrlmg.diagnose walls --env sb3_hrlmg/PointMaze_Medium-v3 --n-goals 1 --episodes 100 --seed 5 \\
        --model results/reproduce/robotics/hrlmg_pointmaze_medium_n1_s0/final_model_seed0.zip
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from typing import Any

import numpy as np

import sb3_hrlmg
from sb3_hrlmg.analysis.evaluation import EpisodeRecord, run_episodes
from sb3_hrlmg.diagnose.common import (
    UsageError,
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


def _in_wall(maze: Any, xy: np.ndarray) -> bool:
    row, column = (int(v) for v in maze.cell_xy_to_rowcol(np.asarray(xy[:2])))
    inside = 0 <= row < maze.map_length and 0 <= column < maze.map_width
    return not inside or maze.maze_map[row][column] == 1


def wall_report(records: list[EpisodeRecord], maze: Any, top_level: int, tail: int) -> dict[str, Any]:
    """The shares of the top level's proposals in walls (all episodes, failed ones) and each failure's ending."""

    def wall_share(chosen: list[EpisodeRecord]) -> float | None:
        proposals = [sg for record in chosen for (_, level, sg) in record.subgoals if level == top_level]
        return None if not proposals else sum(_in_wall(maze, np.asarray(sg)) for sg in proposals) / len(proposals)

    failures = [record for record in records if not record.success]
    endings: list[dict[str, Any]] = []
    for record in failures:
        path = np.asarray(record.path)  # (length + 1, 2)
        cells = {tuple(int(v) for v in maze.cell_xy_to_rowcol(xy)) for xy in path[-(tail + 1) :]}
        pending = [goal for goal, done in zip(record.goals, record.reached, strict=True) if not done]
        distance = float(np.linalg.norm(path[-1] - np.asarray(pending[0])[:2])) if pending else 0.0
        end_cell = [int(v) for v in maze.cell_xy_to_rowcol(path[-1])]
        endings.append(
            {
                "cells_in_tail": len(cells),
                "distance_to_next_goal": round(distance, 2),
                "end_cell": end_cell,
                "fell_over": record.fell_over,
            }
        )
    # where the failures end, most frequent cell first: one cell holding most of them is a place the
    # hierarchy cannot pass (a wall's corner), failures spread over the maze are the levels' skill
    end_cells: Counter[tuple[int, ...]] = Counter(tuple(ending["end_cell"]) for ending in endings)
    falls = [ending["fell_over"] for ending in endings if ending["fell_over"] is not None]
    return {
        "episodes": len(records),
        "success_rate": 1.0 - len(failures) / len(records),
        "top_proposals_in_walls": wall_share(records),
        "top_proposals_in_walls_failed": wall_share(failures),
        "failures_stuck_in_1_or_2_cells": sum(ending["cells_in_tail"] <= 2 for ending in endings),
        "failures_fell_over": sum(falls) if falls else None,
        "failures_by_end_cell": [[list(cell), count] for cell, count in end_cells.most_common()],
        "failures": endings,
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_model_arguments(parser)
    add_env_arguments(parser, env="sb3_hrlmg/PointMaze_Medium-v3", n_goals=1)
    add_episode_arguments(parser, episodes=100, seed_help="seed of the first reset")
    parser.add_argument("--tail", type=int, default=200, help="the last steps of a failed episode to look at")
    add_json_argument(parser)


def run(args: argparse.Namespace) -> None:
    supported = sorted(sb3_hrlmg.envs.ROBOTICS_ENV_IDS)
    env = make_env(args.env, args.env_kwargs, supported=supported, n_goals=args.n_goals)
    model = load_hierarchy(args.model, args.algo, **args.load_kwargs)
    check_model_env(model, env, args.env)
    if model.actuator.levels[-1].discrete:
        raise UsageError("--model: the model's top level picks discrete subgoals; walls reads continuous ones")
    records = run_episodes(model, env, args.episodes, deterministic=True, seed=args.seed)
    # the level that proposes the bottom level's subgoals from the end goal: the top of the actuator
    maze = env.unwrapped.maze  # type: ignore[attr-defined]
    report = wall_report(records, maze, top_level=len(model.actuator.levels) - 2, tail=args.tail)
    print(json.dumps({key: value for key, value in report.items() if key != "failures"}), flush=True)
    for ending in report["failures"]:
        print(json.dumps(ending))
    if args.json:
        write_json(args.json, {"args": recorded_args(args), **report})
