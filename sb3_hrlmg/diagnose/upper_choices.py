"""What a trained maze hierarchy's upper level proposes, against the maze's shortest paths.

On the maze the upper level picks a subgoal among the free cells with a DQN. This diagnosis samples
(state, goal) pairs of free cells, asks the upper level for its greedy proposal from each (as the
deterministic hierarchy proposes: among the cells its bottom level values as reachable within H
actions, never its own cell) and measures it with the maze's breadth-first distances:

* ``goal_share``: where the goal lies within ``--near`` steps, the share of proposals that are the
  goal itself (the best subgoal there: its pursuit ends on the bottom level's attempt), and the
  goal's rank among the reachable cells by the upper level's Q-values;
* ``no_progress``: per band of distances, the share of proposals from which the goal is no nearer
  than from the state (a deterministic chain of such proposals can cycle);
* the greedy values over all cells and over the reachable ones, against the value of the shortest
  chain of H-step hops (``-(1 - gamma ** (hops - 1)) / (1 - gamma)``), where a model with
  ``propose_reachable_goal`` would not ask its network at all for goals within reach;
* ``bottom_reach``: the cells the bottom level's values call reachable within H actions (the cells
  the upper level may propose) against the cells within H steps, by distance.

Example (the published maze model)::

    python -m sb3_hrlmg.diagnose upper-choices --model models/hrlmg_maze5.zip \\
        --env-kwargs '{"m": 5}' --pairs 2000 --json maze5_choices.json
"""

from __future__ import annotations

import argparse
from typing import Any, cast

import gymnasium as gym
import numpy as np

from sb3_hrlmg.diagnose.common import (
    UsageError,
    add_env_kwargs_argument,
    add_json_argument,
    add_model_arguments,
    load_hierarchy,
    positive_int,
    write_json,
)
from sb3_hrlmg.envs.maze import Maze2DMultiGoalEnv
from sb3_hrlmg.hierarchy.levels import GoalLevel

#: distance bands (primitive steps, [low, high)) of the per-band report
BANDS = ((1, 16), (16, 32), (32, 64), (64, 128), (128, 10_000))


def cell_distances(unwrapped: Any, starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Shortest-path steps from each cell of ``starts`` ``(k, 2)`` to the cell beside it in ``ends``: ``(k,)``."""
    return np.array(
        [unwrapped.distances_from(start)[int(end[1]), int(end[0])] for start, end in zip(starts, ends, strict=True)],
        dtype=np.int64,
    )


def level_q_values(level: GoalLevel, states: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """A discrete level's Q-values ``(n, n_actions)`` of ``states`` ``(n, state_dim)`` and ``goals``
    ``(n, goal_dim)``, from the numpy network the level acts with (so the greedy proposal measured here
    is the one the deterministic hierarchy makes, to the last bit)."""
    return level.q_values(states, goals)


def choices_report(model: Any, env_kwargs: dict[str, Any], pairs: int, near: int, seed: int) -> dict[str, Any]:
    """The report of the module docstring for ``pairs`` random (state, goal) pairs of distinct free cells."""
    env = gym.make("Maze2DMultiGoal-v0", **env_kwargs)
    unwrapped = cast(Maze2DMultiGoalEnv, env.unwrapped)
    hierarchy = model.actuator
    upper = hierarchy.levels[-1]
    cells = upper.subgoal_cells  # (n_cells, 2), the free cells in the environment's order
    if cells is None:
        raise UsageError(
            "--model: the model's top level proposes continuous subgoals; upper-choices reads a maze model "
            "(Maze2DMultiGoal-v0), whose top level picks among the maze's free cells"
        )
    if cells.shape != unwrapped.free_cells().shape or not np.array_equal(cells, unwrapped.free_cells()):
        side = int(cells[:, 0].max()) + 2  # the free cells span the interior [1, n - 2]
        raise UsageError(
            f"--env-kwargs {env_kwargs}: this maze's free cells are not those of the model's maze "
            f"({len(cells)} free cells on a {side} x {side} grid, m = {(side - 11) // 2}); pass the model's "
            "m, layout and maze_seed"
        )
    # the state of the agent on each free cell: the observation the environment gives there
    xy = cells.astype(np.int64)
    states = unwrapped.observation_table[xy[:, 1], xy[:, 0]]  # (n_cells, state_dim), the table is [y, x]
    rng = np.random.default_rng(seed)
    n_cells = len(cells)
    state_index = rng.integers(n_cells, size=pairs)
    goal_index = (state_index + rng.integers(1, n_cells, size=pairs)) % n_cells  # never the state's own cell
    rows = np.arange(pairs)
    q_values = level_q_values(upper, states[state_index], cells[goal_index])  # (pairs, n_cells)
    q_values[rows, state_index] = -np.inf  # a level never proposes the cell it stands on
    reachable = hierarchy.reachable_cells(len(hierarchy.levels) - 1, states[state_index])  # (pairs, n_cells)
    if reachable is None:
        reachable = np.ones_like(q_values, dtype=bool)
    reachable[rows, state_index] = False
    restricted = np.where(reachable, q_values, -np.inf)
    proposal = restricted.argmax(axis=1)  # (pairs,): the greedy proposal of the network
    horizon = int(hierarchy.limits[0])
    gamma = float(upper.config.gamma)
    bound = float(upper.config.q_bound)
    distance = cell_distances(unwrapped, cells[state_index], cells[goal_index])  # (pairs,)
    after = cell_distances(unwrapped, cells[proposal], cells[goal_index])  # (pairs,)
    hops = np.ceil(distance / horizon)
    true_value = -(1.0 - gamma ** np.maximum(hops - 1.0, 0.0)) / (1.0 - gamma)
    goal_q = q_values[rows, goal_index]
    close = (distance <= near) & reachable[rows, goal_index]
    report: dict[str, Any] = {
        "env_kwargs": env_kwargs,
        "pairs": pairs,
        "free_cells": n_cells,
        "horizon": horizon,
        "reachable_cells_mean": float(reachable.sum(axis=1).mean()),
        "near": near,
        "goal_share": float(np.mean(proposal[close] == goal_index[close])) if close.any() else float("nan"),
        "goal_rank_mean": (
            float(np.mean((restricted[close] > goal_q[close, None]).sum(axis=1))) if close.any() else float("nan")
        ),
        "pairs_near": int(close.sum()),
        "bands": [],
    }
    for low, high in BANDS:
        band = (distance >= low) & (distance < high)
        if not band.any():
            continue
        report["bands"].append(
            {
                "distance": [low, high],
                "pairs": int(band.sum()),
                "no_progress": float(np.mean(after[band] >= distance[band])),
                "progress_mean": float(np.mean(distance[band] - after[band])),
                "value_reachable": float(np.clip(restricted[band].max(axis=1), -bound, 0.0).mean()),
                "value_all": float(np.clip(q_values[band].max(axis=1), -bound, 0.0).mean()),
                "value_shortest_chain": float(true_value[band].mean()),
            }
        )
    report["bottom_reach"] = bottom_reach_report(hierarchy, unwrapped, states, cells, rng)
    return report


def bottom_reach_report(
    hierarchy: Any, unwrapped: Any, states: np.ndarray, cells: np.ndarray, rng: np.random.Generator, sources: int = 200
) -> dict[str, Any]:
    """The reach test the upper level's proposals go through (``GoalHierarchy.reachable_cells``: the
    level below values a cell as reached within its H actions) against the maze's shortest paths, from
    ``sources`` random free cells ``states`` ``(n_cells, state_dim)`` to every free cell ``cells``.

    ``precision``: the share of cells called reachable that lie within H steps; ``recall``: the share of
    the cells within H steps called reachable; ``called_reachable_by_distance[d - 1]``: the share of the
    cells d steps away called reachable, for d = 1 .. H + 5 (d > H cannot be reached in H actions).
    """
    n_cells = len(cells)
    chosen = rng.choice(n_cells, size=min(sources, n_cells), replace=False)  # (k,)
    called = hierarchy.reachable_cells(len(hierarchy.levels) - 1, states[chosen])  # (k, n_cells)
    if called is None:
        raise ValueError("the model's hierarchy has no reach test (reachable_subgoals is off)")
    xy = cells.astype(np.int64)
    distance = np.stack([unwrapped.distances_from(cells[i])[xy[:, 1], xy[:, 0]] for i in chosen])  # (k, n_cells)
    horizon = int(hierarchy.limits[0])
    other = distance > 0  # a level never proposes the cell it stands on
    within = other & (distance <= horizon)
    called = called & other
    by_distance = [
        float(called[distance == d].mean()) if np.any(distance == d) else float("nan") for d in range(1, horizon + 6)
    ]
    return {
        "sources": len(chosen),
        "called_reachable_mean": float(called.sum(axis=1).mean()),
        "within_horizon_mean": float(within.sum(axis=1).mean()),
        "precision": float((called & within).sum() / max(called.sum(), 1)),
        "recall": float((called & within).sum() / max(within.sum(), 1)),
        "called_reachable_by_distance": by_distance,
    }


def format_report(report: dict[str, Any]) -> str:
    lines = [
        f"{report['pairs']} (state, goal) pairs of {report['free_cells']} free cells, H = {report['horizon']}, "
        f"{report['reachable_cells_mean']:.0f} cells reachable per state on average",
        f"goal within {report['near']} steps and reachable ({report['pairs_near']} pairs): the greedy proposal is the "
        f"goal in {report['goal_share']:.2f}, the goal ranks {report['goal_rank_mean']:.1f} on average (0: first)",
    ]
    for band in report["bands"]:
        low, high = band["distance"]
        lines.append(
            f"  distance [{low}, {high}): {band['pairs']} pairs, no progress {band['no_progress']:.2f}, "
            f"progress {band['progress_mean']:.1f} steps; greedy value {band['value_reachable']:.2f} "
            f"(all cells {band['value_all']:.2f}) vs shortest chain {band['value_shortest_chain']:.2f}"
        )
    reach = report["bottom_reach"]
    shares = ", ".join(f"{share:.2f}" for share in reach["called_reachable_by_distance"])
    lines.append(
        f"the bottom level's reach test from {reach['sources']} cells: {reach['called_reachable_mean']:.1f} cells "
        f"called reachable, {reach['within_horizon_mean']:.1f} within H steps (precision {reach['precision']:.2f}, "
        f"recall {reach['recall']:.2f}); called reachable at distance 1 .. H + 5: {shares}"
    )
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_model_arguments(parser, "a saved HRL-MG or HAC maze model (.zip)")
    add_env_kwargs_argument(parser, "JSON keyword arguments of Maze2DMultiGoal-v0 (m, layout)")
    parser.add_argument("--pairs", type=positive_int, default=2000, help="random (state, goal) pairs")
    parser.add_argument("--near", type=int, default=15, help="goals within this many steps count as near")
    parser.add_argument("--seed", type=int, default=0)
    add_json_argument(parser, "write the report here as JSON")


def run(args: argparse.Namespace) -> None:
    model = load_hierarchy(args.model, args.algo, **args.load_kwargs)
    report = choices_report(model, args.env_kwargs, args.pairs, args.near, args.seed)
    report["model"] = args.model
    # written before it is printed: a closed stdout (``| head``) must not lose it
    if args.json:
        write_json(args.json, report)
    print(format_report(report), flush=True)
