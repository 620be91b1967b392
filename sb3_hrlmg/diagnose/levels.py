"""Diagnose a trained hierarchy level by level: can the bottom level reach nearby subgoals?

Loads a saved HRLMG or HAC model and, from random starts, asks its bottom level to reach a subgoal at
a given distance (BFS path length on the maze, Euclidean in x, y elsewhere; the other subgoal
dimensions are those of the start), deterministically within ``horizon`` steps. Prints the hit
rate, on the maze how much closer to random goals the upper level's proposals are, and a few
upper-level proposals towards the first goal, which tells a bottom level that has
not learned apart from an upper level that has not. With ``--episodes N`` on the maze it also
sorts the failures of N deterministic episodes by what the agent did at the end (sitting on one
cell, cycling, or still travelling). ``--bins`` adds the hit rate per distance band (each band as
its own ``--min-dist A --max-dist B`` call would give it) and ``--json`` writes the hit rates::

    python -m sb3_hrlmg.diagnose levels --model models/hrlmg_maze5.zip \\
        --env Maze2DMultiGoal-v0 --env-kwargs '{"m": 5}' --min-dist 2 --max-dist 5 --episodes 20
    python -m sb3_hrlmg.diagnose levels --model models/hrlmg_point2.zip --env PointMultiGoal-v0 \\
        --trials 20 --min-dist 0.5 --max-dist 2 --bins 0.5 1 2
"""

from __future__ import annotations

import argparse
import itertools
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_hrlmg.analysis.evaluation import run_episodes
from sb3_hrlmg.diagnose.common import (
    UsageError,
    add_env_arguments,
    add_json_argument,
    add_model_arguments,
    check_model_env,
    load_hierarchy,
    make_env,
    positive_int,
    recorded_args,
    write_json,
)
from sb3_hrlmg.hierarchy.algorithm import HierarchicalAlgorithm


def nearby_subgoal(
    env: gym.Env, start_state: np.ndarray, low: float, high: float, rng: np.random.Generator
) -> np.ndarray | None:
    """A subgoal ``low`` to ``high`` from ``start_state`` (path steps on the maze, else (x, y) distance); the
    other subgoal entries those of the start. ``None``: no maze cell lies that far."""
    unwrapped: Any = env.unwrapped  # a maze (cells, path lengths) or a continuous task
    goal_spec = unwrapped.goal_spec
    subgoal = goal_spec.subgoal_projection(start_state).astype(np.float64)
    if hasattr(unwrapped, "shortest_path_length"):
        start = tuple(int(v) for v in start_state[:2])
        cells = [c for c in unwrapped.free_cells() if low <= unwrapped.shortest_path_length(start, tuple(c)) <= high]
        if not cells:
            return None
        subgoal[:2] = cells[int(rng.integers(len(cells)))]
        return subgoal
    direction = rng.normal(size=2)
    subgoal[:2] += direction / np.linalg.norm(direction) * rng.uniform(low, high)
    return np.clip(subgoal, goal_spec.subgoal_space.low, goal_spec.subgoal_space.high)


def bottom_level_hits(
    model: HierarchicalAlgorithm,
    env: gym.Env,
    low: float,
    high: float,
    trials: int,
    seed: int,
    rng: np.random.Generator | None = None,
) -> tuple[int, int]:
    """(subgoals reached, subgoals drawn): ``trials`` walks of the bottom level from the resets of seeds
    ``seed``, ``seed + 1``, ... towards a subgoal ``low`` to ``high`` away, each within ``horizon`` steps.

    A walk whose episode ends first (its last goal reached, a fall, the step limit) is a miss; a start
    with no maze cell that far is not drawn. ``rng`` draws the subgoals (default: a new one from
    ``seed``, so a band gives what a call for that band alone gives).
    """
    bottom = model.actuator.levels[0]
    goal_spec = env.unwrapped.goal_spec  # type: ignore[attr-defined]
    rng = np.random.default_rng(seed) if rng is None else rng
    hits = drawn = 0
    for trial in range(trials):
        obs, _ = env.reset(seed=seed + trial)
        subgoal = nearby_subgoal(env, obs["observation"], low, high, rng)
        if subgoal is None:
            continue
        drawn += 1
        for _ in range(model.horizon or 1):
            action, _ = bottom.act(obs["observation"], subgoal, explore=False, rng=rng)
            obs, _, terminated, truncated, _ = env.step(action)
            if goal_spec.subgoal_test(goal_spec.subgoal_projection(obs["observation"]), subgoal):
                hits += 1
                break
            if terminated or truncated:
                break
    return hits, drawn


def hit_report(low: float, high: float, hits: int, drawn: int) -> dict[str, float | int]:
    """One distance band's line of the results file."""
    return {"min_dist": low, "max_dist": high, "reached": hits, "trials": drawn, "rate": hits / max(drawn, 1)}


def upper_progress_on_maze(model: HierarchicalAlgorithm, env: gym.Env, trials: int, rng: np.random.Generator) -> None:
    """The top level's deterministic proposals from random cells towards random goals, on the maze.

    Prints how far (BFS path steps) the proposals are from the agent, how many the bottom level could
    reach in ``horizon`` steps at best, and how much closer to the goal they are (path steps).
    """
    maze = env.unwrapped
    cells = maze.free_cells()  # type: ignore[attr-defined]
    top = model.actuator.levels[-1]
    away, progress = [], []
    for _ in range(trials):
        start, goal = cells[rng.integers(len(cells))], cells[rng.integers(len(cells))]
        state = maze.observation_table[start[1], start[0]]  # type: ignore[attr-defined]
        allowed = model.actuator.reachable_cells(model.actuator.n_levels - 1, state)
        proposal, _ = top.act(
            state, goal.astype(np.float64), explore=False, rng=rng, achieved_subgoal=start, allowed=allowed
        )
        x, y = np.rint(np.asarray(proposal)).astype(int)
        from_start = maze.distances_from(start)  # type: ignore[attr-defined]
        to_goal = maze.distances_from(goal)  # type: ignore[attr-defined]
        away.append(from_start[y, x])
        progress.append(to_goal[start[1], start[0]] - to_goal[y, x])
    away_steps, gained = np.asarray(away, dtype=float), np.asarray(progress, dtype=float)
    print(
        f"upper level, {trials} random (cell, goal) pairs: proposals {away_steps.mean():.1f} path steps away "
        f"({np.mean(away_steps <= (model.horizon or 1)):.0%} within H), {gained.mean():.1f} steps closer to the "
        f"goal on average, closer in {np.mean(gained > 0):.0%}"
    )


#: steps at the end of a failed episode that :func:`failure_modes_on_maze` looks at
TAIL = 150


def failure_modes_on_maze(model: HierarchicalAlgorithm, env: gym.Env, episodes: int, seed: int) -> None:
    """Deterministic episodes on the maze; sort the failed ones by what the agent did at the end.

    * *sitting*: one cell during the last ``TAIL`` steps (the bottom level walks into a wall);
    * *cycling*: a few cells, revisited (the hierarchy goes round a loop);
    * *travelling*: still exploring new ground when time ran out.

    For sitting episodes it also prints how far (path steps) the subgoal the agent sat under was:
    beyond H, the bottom level's Q-values are equal for every action and its greedy action may
    be a wall.
    """
    maze = env.unwrapped
    modes = {"sitting": 0, "cycling": 0, "travelling": 0}
    sitting_distances: list[int] = []
    successes = 0
    for episode in range(episodes):
        # one episode per call: each reset gets its own seed
        (record,) = run_episodes(model, env, 1, deterministic=True, seed=seed + episode)
        if record.success:
            successes += 1
            continue
        visits = [tuple(int(v) for v in xy) for xy in record.path[1:]]  # the cell after every action
        tail = visits[-TAIL:]
        if len(set(tail)) == 1:
            modes["sitting"] += 1
            # the bottom level's subgoal when the episode ended: the last one recorded for level 0
            x, y = (int(v) for v in np.rint(next(sg for _, level, sg in reversed(record.subgoals) if level == 0)))
            sitting_distances.append(int(maze.distances_from(tail[0])[y, x]))  # type: ignore[attr-defined]
        elif len(set(tail)) < len(tail) // 2:
            modes["cycling"] += 1
        else:
            modes["travelling"] += 1
    failed = episodes - successes
    print(
        f"{episodes} deterministic episodes: {successes / episodes:.0%} success; failed {failed}: "
        + ", ".join(f"{mode} {count}" for mode, count in modes.items())
        + f" (last {TAIL} steps)"
    )
    if sitting_distances:
        print(f"  sitting under subgoals {sorted(sitting_distances)} path steps away (H = {model.horizon})")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_model_arguments(parser)
    add_env_arguments(parser, env=None, n_goals=None)
    parser.add_argument("--trials", type=positive_int, default=50, help="subgoals drawn per distance band")
    parser.add_argument("--min-dist", type=float, default=1.0)
    parser.add_argument("--max-dist", type=float, default=2.5)
    parser.add_argument(
        "--bins",
        type=float,
        nargs="+",
        default=None,
        help="band edges, increasing: also the hit rate in each band between neighbours (e.g. 0.5 1 2 3)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--episodes", type=int, default=0, help="maze only: also sort the failures of N deterministic episodes"
    )
    add_json_argument(parser, help="write the bottom level's hit rates here as JSON")


def check_distances(args: argparse.Namespace) -> None:
    """``--min-dist`` / ``--max-dist`` and ``--bins`` as bands of increasing, non-negative distances."""
    if not 0 <= args.min_dist <= args.max_dist:
        raise UsageError(
            f"--min-dist {args.min_dist:g} --max-dist {args.max_dist:g}: need 0 <= --min-dist <= --max-dist"
        )
    if args.bins is not None:
        edges = args.bins
        if len(edges) < 2 or edges[0] < 0 or any(b <= a for a, b in itertools.pairwise(edges)):
            given = " ".join(f"{edge:g}" for edge in edges)
            raise UsageError(f"--bins {given}: need at least 2 edges, increasing, the first >= 0")


def run(args: argparse.Namespace) -> None:
    check_distances(args)
    model = load_hierarchy(args.model, args.algo, **args.load_kwargs)
    bottom = model.actuator.levels[0]
    observation_space: Any = model.observation_space  # the multi-goal Dict space the model was trained on
    env = make_env(args.env, args.env_kwargs, n_goals=int(observation_space["reached"].n))
    check_model_env(model, env, args.env)
    goal_spec = env.unwrapped.goal_spec  # type: ignore[attr-defined]
    rng = np.random.default_rng(args.seed)  # the walks', then the upper level's draws
    hits, drawn = bottom_level_hits(model, env, args.min_dist, args.max_dist, args.trials, args.seed, rng)
    print(
        f"bottom level: reached {hits} of {drawn} subgoals {args.min_dist:g} to {args.max_dist:g} away "
        f"within H = {model.horizon} steps ({hits / max(drawn, 1):.0%})"
    )
    bands = []
    for low, high in itertools.pairwise(args.bins or []):
        band = hit_report(low, high, *bottom_level_hits(model, env, low, high, args.trials, args.seed))
        bands.append(band)
        print(f"  {low:g} to {high:g} away: {band['reached']} of {band['trials']} ({band['rate']:.0%})")
    if args.json:
        report = {"horizon": model.horizon, "bottom_level": hit_report(args.min_dist, args.max_dist, hits, drawn)}
        write_json(args.json, {"args": recorded_args(args), **report, "bands": bands})
    top = model.actuator.levels[-1]
    if hasattr(env.unwrapped, "distances_from"):
        upper_progress_on_maze(model, env, args.trials, rng)
    if args.episodes and hasattr(env.unwrapped, "distances_from"):
        failure_modes_on_maze(model, env, args.episodes, seed=1000 + args.seed)
    obs, _ = env.reset(seed=args.seed)
    goal = obs["desired_goals"][0]
    print(f"upper level towards goal 0 at {np.round(goal, 2)} (deterministic):")
    ended = False
    for _ in range(5):
        if ended:
            print("  (the episode ended: its goals reached, a fall, or its step limit)")
            break
        achieved = goal_spec.subgoal_projection(obs["observation"])
        allowed = model.actuator.reachable_cells(model.actuator.n_levels - 1, obs["observation"])
        proposal, _ = top.act(
            obs["observation"], goal, explore=False, rng=rng, achieved_subgoal=achieved, allowed=allowed
        )
        print(f"  at {np.round(obs['achieved_goal'], 2)} proposes {np.round(proposal, 2)}")
        for _ in range(model.horizon or 1):
            action, _ = bottom.act(obs["observation"], np.asarray(proposal), explore=False, rng=rng)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                ended = True
                break
