"""How far apart a maze layout puts the start and the goals, by shortest path: the perfect maze against the room.

For each layout and difficulty ``m`` this draws episodes by the environment's own rules
(:meth:`~envs.maze.Maze2DMultiGoalEnv.draw_episodes`: the start and goals HRL-MG and Q-learning meet) and
measures, by breadth-first search over the free cells:

* ``tour``: the shortest walk from the start through every goal, best order (what a perfect agent needs),
  also as a share of the episode's step limit;
* ``detour``: the first hop's path length over its Manhattan distance (1 in an open room; a maze's
  corridors make it larger);
* ``in_one_hop``: the share of episodes whose nearer goal lies within ``H`` path steps of the start,
  ``H`` being HRL-MG's default horizon for that maze (a bottom level's reach in one subgoal).

The same ``maze_seed`` as the Fig. 4 experiments (0) unless ``--maze-seed`` says otherwise. Writes a
markdown table to stdout and, with ``--json``, the numbers::

    python -m sb3_hrlmg.diagnose layout --layouts maze room --m 0 5 10 15 19 --episodes 1000 \\
        --json maze_layout_stats.json
"""

from __future__ import annotations

import argparse
import itertools
from collections.abc import Sequence
from typing import Any, cast

import gymnasium as gym
import numpy as np

from sb3_hrlmg.diagnose.common import add_json_argument, positive_int, recorded_args, write_json
from sb3_hrlmg.envs.maze import M_RANGE, Maze2DMultiGoalEnv
from sb3_hrlmg.hrlmg import HRLMG


def layout_stats(layout: str, m: int, episodes: int, n_goals: int, seed: int, maze_seed: int) -> dict[str, Any]:
    """The distance statistics of ``episodes`` drawn episodes on one layout (see the module docstring)."""
    env = gym.make("Maze2DMultiGoal-v0", m=m, n_goals=n_goals, layout=layout, maze_seed=maze_seed)
    maze = cast(Maze2DMultiGoalEnv, env.unwrapped)
    maze.reset(seed=seed)
    horizon = int(HRLMG(env).horizon)
    starts, goals = maze.draw_episodes(episodes, rng=np.random.default_rng(seed))
    cells = maze.free_cells()  # (free cells, 2) as (x, y)
    limit = maze.max_episode_steps

    def path(a: int, b: int) -> int:  # a, b: free-cell numbers (rows of ``cells``)
        return maze.shortest_path_length(cells[a], cells[b])

    tours, detours, in_one_hop = [], [], []
    for start, episode_goals in zip(starts.tolist(), goals.tolist(), strict=True):
        tours.append(
            min(
                sum(path(a, b) for a, b in itertools.pairwise((start, *order)))
                for order in itertools.permutations(episode_goals)
            )
        )
        first = min(episode_goals, key=lambda g: path(start, g))
        manhattan = int(np.abs(cells[first] - cells[start]).sum())
        detours.append(path(start, first) / manhattan)
        in_one_hop.append(path(start, first) <= horizon)
    tour = np.asarray(tours, dtype=np.float64)
    env.close()
    return {
        "layout": layout,
        "m": m,
        "free_cells": int(cells.shape[0]),
        "step_limit": int(limit),
        "horizon": horizon,
        "tour_mean": float(tour.mean()),
        "tour_p90": float(np.percentile(tour, 90)),
        "tour_share_of_limit": float(tour.mean() / limit),
        "detour_mean": float(np.mean(detours)),
        "in_one_hop": float(np.mean(in_one_hop)),
    }


def markdown(rows: Sequence[dict[str, Any]], episodes: int) -> str:
    """The rows as one markdown table."""
    lines = [
        f"{episodes} drawn episodes per row; path lengths in steps (breadth-first search over the free cells).",
        "",
        "| layout | m | free cells | step limit | H | tour, mean (90th pct.) | tour / limit "
        "| first hop: path / Manhattan | nearer goal within H |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['layout']} | {r['m']} | {r['free_cells']:,} | {r['step_limit']:,} | {r['horizon']} "
            f"| {r['tour_mean']:.1f} ({r['tour_p90']:.0f}) | {r['tour_share_of_limit']:.2f} | {r['detour_mean']:.2f} "
            f"| {r['in_one_hop']:.2f} |"
        )
    return "\n".join(lines)


def difficulty(text: str) -> int:
    """``--m``: a maze difficulty, an integer in ``M_RANGE``."""
    value = int(text)
    low, high = M_RANGE
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f"must be in [{low}, {high}] (the grid side is 11 + 2 m), got {value}")
    return value


def goal_count(text: str) -> int:
    """``--n-goals``: 1 to 6 (the tour tries all n! orders)."""
    value = int(text)
    if not 1 <= value <= 6:
        raise argparse.ArgumentTypeError(f"must be in [1, 6] (the tour tries all n! orders), got {value}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--layouts", nargs="+", default=["maze", "room"], choices=["maze", "room", "obstacles"])
    parser.add_argument(
        "--m", nargs="+", type=difficulty, default=[0, 5, 10, 15, 19], help="difficulties, each in [0, 19]"
    )
    parser.add_argument("--episodes", type=positive_int, default=1000, help="episodes drawn per row, >= 1")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episode draws")
    parser.add_argument("--n-goals", type=goal_count, default=2, help="goals per episode (the tour tries every order)")
    parser.add_argument("--maze-seed", type=int, default=0, help="seed of the wall layout (Fig. 4: 0)")
    add_json_argument(parser, "write the rows here")


def run(args: argparse.Namespace) -> None:
    rows = [
        layout_stats(layout, m, args.episodes, args.n_goals, args.seed, args.maze_seed)
        for layout in args.layouts
        for m in args.m
    ]
    if args.json is not None:
        write_json(args.json, {"args": recorded_args(args), "rows": rows})
    print(markdown(rows, args.episodes))
