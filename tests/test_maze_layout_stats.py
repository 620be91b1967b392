"""benchmarks/maze_layout_stats.py: the shortest-path statistics of a layout's drawn episodes."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from tests.benchmark_scripts import load_benchmark

stats = load_benchmark("maze_layout_stats")


def test_an_open_room_has_no_detour_and_a_perfect_maze_does() -> None:
    room = stats.layout_stats("room", m=3, episodes=50, n_goals=2, seed=0, maze_seed=0)
    maze = stats.layout_stats("maze", m=3, episodes=50, n_goals=2, seed=0, maze_seed=0)
    # in a room without obstacles every shortest path is a Manhattan path
    assert room["detour_mean"] == pytest.approx(1.0)
    assert maze["detour_mean"] > 1.0
    assert maze["tour_mean"] > room["tour_mean"]
    for row in (room, maze):
        assert 0.0 <= row["in_one_hop"] <= 1.0
        assert row["tour_share_of_limit"] == pytest.approx(row["tour_mean"] / row["step_limit"])


def test_the_tour_is_the_best_order_of_the_goals() -> None:
    # one goal: the tour is the start's path to it; checked against the environment's own BFS
    row = stats.layout_stats("maze", m=0, episodes=30, n_goals=1, seed=3, maze_seed=0)
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1, layout="maze", maze_seed=0).unwrapped
    env.reset(seed=3)
    starts, goals = env.draw_episodes(30, rng=np.random.default_rng(3))
    cells = env.free_cells()
    expected = np.mean([env.shortest_path_length(cells[s], cells[g[0]]) for s, g in zip(starts, goals, strict=True)])
    assert row["tour_mean"] == pytest.approx(expected)
    assert row["detour_mean"] >= 1.0


def test_the_script_writes_its_rows_and_refuses_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "stats.json"
    stats.main(["--layouts", "room", "--m", "0", "--episodes", "5", "--json", str(out)])
    assert "| room | 0 |" in capsys.readouterr().out
    assert [r["m"] for r in json.loads(out.read_text())["rows"]] == [0]
    with pytest.raises(SystemExit):
        stats.main(["--episodes", "0"])


def test_with_two_goals_the_tour_takes_the_shorter_order() -> None:
    row = stats.layout_stats("maze", m=2, episodes=40, n_goals=2, seed=5, maze_seed=0)
    env = gym.make("Maze2DMultiGoal-v0", m=2, n_goals=2, layout="maze", maze_seed=0).unwrapped
    env.reset(seed=5)
    starts, goals = env.draw_episodes(40, rng=np.random.default_rng(5))
    cells = env.free_cells()

    def path(a: int, b: int) -> int:
        return env.shortest_path_length(cells[a], cells[b])

    episodes = list(zip(starts.tolist(), goals.tolist(), strict=True))
    listed = [path(s, g) + path(g, h) for s, (g, h) in episodes]
    best = [min(t, path(s, h) + path(h, g)) for t, (s, (g, h)) in zip(listed, episodes, strict=True)]
    assert any(b < t for b, t in zip(best, listed, strict=True))  # the draws hold episodes where the order matters
    assert row["tour_mean"] == pytest.approx(np.mean(best))
    assert row["tour_mean"] < np.mean(listed)
