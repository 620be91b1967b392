"""benchmarks/upper_level_choices.py: the upper level's proposals measured against the maze's shortest paths."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from benchmark_scripts import load_benchmark

from sb3_hrlmg import HRLMG

choices = load_benchmark("upper_level_choices")


def test_the_report_counts_every_pair_once() -> None:
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=1, layout="room"), seed=0)
    report = choices.choices_report(model, {"m": 1, "layout": "room"}, pairs=300, near=6, seed=0)
    assert sum(band["pairs"] for band in report["bands"]) == 300
    assert 0 <= report["pairs_near"] <= 300
    assert all(0.0 <= band["no_progress"] <= 1.0 for band in report["bands"])
    # a chain of hops is worth at most 0 (its goal reached on the first), less the longer it is
    values = [band["value_shortest_chain"] for band in report["bands"]]
    assert all(value <= 0.0 for value in values) and values == sorted(values, reverse=True)
    assert "free cells" in choices.format_report(report)
    reach = report["bottom_reach"]
    assert 0.0 <= reach["precision"] <= 1.0 and 0.0 <= reach["recall"] <= 1.0
    assert len(reach["called_reachable_by_distance"]) == int(model.actuator.limits[0]) + 5


def test_a_reach_test_that_calls_exactly_the_cells_within_h_steps_scores_one() -> None:
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=1, layout="room"), seed=0)
    env = gym.make("Maze2DMultiGoal-v0", m=1, layout="room").unwrapped
    cells = model.actuator.levels[-1].subgoal_cells
    assert cells is not None
    horizon = int(model.actuator.limits[0])
    xy = cells.astype(np.int64)

    def exact(index: int, states: np.ndarray) -> np.ndarray:
        # the state's first two entries are its cell (x, y) on the maze
        return np.stack(
            [((d := env.distances_from(state[:2])[xy[:, 1], xy[:, 0]]) > 0) & (d <= horizon) for state in states]
        )

    model.actuator.reachable_cells = exact  # type: ignore[method-assign]
    states = env.observation_table[xy[:, 1], xy[:, 0]]
    reach = choices.bottom_reach_report(model.actuator, env, states, cells, np.random.default_rng(0), sources=40)
    assert reach["precision"] == 1.0 and reach["recall"] == 1.0
    shares = reach["called_reachable_by_distance"]
    assert all(share == 1.0 for share in shares[:horizon] if share == share)
    assert all(share == 0.0 for share in shares[horizon:] if share == share)


def test_an_upper_level_that_only_values_the_goal_always_proposes_it() -> None:
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", m=1, layout="room"), seed=0)
    upper = model.actuator.levels[-1]
    cells = upper.subgoal_cells
    assert cells is not None
    # every cell reachable; the network's input is the goal cell and its only high output that cell
    model.actuator.reachable_cells = lambda index, states: np.ones((len(states), len(cells)), dtype=bool)  # type: ignore[method-assign]
    upper._policy_input = lambda states, goals: np.asarray(goals, dtype=np.float64)  # type: ignore[method-assign]
    upper._network = lambda goals: np.where((goals[:, None, :] == cells[None]).all(axis=2), 0.0, -1.0)  # type: ignore[method-assign]
    report = choices.choices_report(model, {"m": 1, "layout": "room"}, pairs=200, near=6, seed=1)
    assert report["pairs_near"] > 0
    assert report["goal_share"] == 1.0 and report["goal_rank_mean"] == 0.0
    # one hop straight to the goal: every proposal makes all the progress there is
    assert all(band["no_progress"] == 0.0 for band in report["bands"])
