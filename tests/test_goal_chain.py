"""benchmarks/goal_chain_diagnosis.py: the split of multi-goal success along the goal chain adds up."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from benchmark_scripts import load_benchmark

from sb3_hrlmg import HRLMG


def test_chain_report_links_add_up() -> None:
    module = load_benchmark("goal_chain_diagnosis")

    model = HRLMG("PointMultiGoal-v0", seed=0, selector="nearest")
    report = module.chain_report(model, "PointMultiGoal-v0", n_goals=2, episodes=4, seed=0)
    first, second = report["links"]
    assert first["episodes_at_start"] == 4
    assert second["episodes_at_start"] == first["reached"]
    assert report["goals_reached"] * 4 == first["reached"] + second["reached"]
    assert report["success_rate"] * 4 == second["reached"]
    assert report["failed_fallen"] + report["failed_standing"] == 4 - second["reached"]
    assert "goal 2" in module.format_report(report)


def test_chain_report_plays_the_maze_with_its_keywords() -> None:
    module = load_benchmark("goal_chain_diagnosis")
    maze = {"m": 0, "layout": "room"}
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", n_goals=2, **maze), seed=0, selector="nearest")
    report = module.chain_report(model, "Maze2DMultiGoal-v0", n_goals=2, episodes=2, seed=0, env_kwargs=maze)
    assert report["links"][0]["episodes_at_start"] == 2 and report["fell_over_rate"] == 0.0
    assert "rooms" not in report


def test_subgoal_cycles_are_found_by_their_period() -> None:
    module = load_benchmark("goal_chain_diagnosis")
    a, b, c = (np.array([float(i), 2.0]) for i in range(3))
    assert module.subgoal_cycle_period([c, a, b, a, b, a, b, a, b]) == 2
    assert module.subgoal_cycle_period([a] * 4) == 1
    assert module.subgoal_cycle_period([a, b, c, a, b, c, a, b, c, a, b, c]) == 3
    assert module.subgoal_cycle_period([a, b, a, c, a, b, a]) is None
    assert module.subgoal_cycle_period([]) is None


def test_rooms_report_accounts_for_every_option_and_time_out() -> None:
    module = load_benchmark("goal_chain_diagnosis")

    model = HRLMG("PointFourRoomsMultiGoal-v0", seed=0, selector="nearest")
    report = module.chain_report(model, "PointFourRoomsMultiGoal-v0", n_goals=2, episodes=3, seed=0)
    rooms = report["rooms"]
    options = rooms["options_by_doorways"]
    assert sum(entry["options"] for entry in options.values()) >= 3  # at least one option per episode
    # a goal reached while another was pursued counts for no option: options reached <= goals reached
    assert sum(entry["reached"] for entry in options.values()) <= round(report["goals_reached"] * 3)
    assert rooms["timeouts"] == report["failed_standing"] == len(rooms["timeout_episodes"])
    assert sum(rooms["timeouts_by_doorways"].values()) == rooms["timeouts"]
    assert "doorway" in module.format_report(report)
    # the reacher has no rooms: no rooms report
    reacher = HRLMG("PointMultiGoal-v0", seed=0, selector="nearest")
    plain = module.chain_report(reacher, "PointMultiGoal-v0", n_goals=2, episodes=1, seed=0)
    assert "rooms" not in plain
