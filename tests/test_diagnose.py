"""``python -m sb3_hrlmg.diagnose``: the command line, the shared model loader and each diagnosis's report."""

from __future__ import annotations

import importlib
import json
import shlex
import shutil
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from sb3_hrlmg import HRLMG, QLearning
from sb3_hrlmg.analysis.evaluation import EpisodeRecord
from sb3_hrlmg.diagnose import DIAGNOSES, goal_chain, layout, stalls, upper_choices, windows
from sb3_hrlmg.diagnose import falls as fall_diagnosis
from sb3_hrlmg.diagnose.__main__ import build_parser, main
from sb3_hrlmg.diagnose.common import load_hierarchy

MODELS = Path(__file__).resolve().parent.parent / "models"
POINT, MAZE, ANT = MODELS / "hrlmg_point2.zip", MODELS / "hrlmg_maze5.zip", MODELS / "hrlmg_ant2.zip"


# ------------------------------------------------------------------ the command line and the loader
def test_help_lists_every_diagnosis_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(["--help"])
    assert exit_.value.code == 0
    listing = capsys.readouterr().out
    for name in ("goal-chain", "upper-choices", "falls", "stalls", "levels", "layout", "walls", "windows"):
        assert name in DIAGNOSES and f"    {name}" in listing
    with pytest.raises(SystemExit):
        main(["no-such-diagnosis"])


def documented_commands() -> list[tuple[str, list[str]]]:
    """The ``python -m sb3_hrlmg.diagnose ...`` examples of every diagnosis's docstring, as argument lists."""
    commands = []
    for name, module_name in DIAGNOSES.items():
        text = importlib.import_module(f"sb3_hrlmg.diagnose.{module_name}").__doc__ or ""
        joined = text.replace("\\\n", " ")  # continuation lines
        for line in joined.splitlines():
            if "python -m sb3_hrlmg.diagnose" in line:
                words = shlex.split(line.strip())
                commands.append((name, words[3:]))
    return commands


def test_every_diagnosis_documents_an_example_that_parses() -> None:
    commands = documented_commands()
    assert {name for name, _ in commands} == set(DIAGNOSES)
    parser = build_parser()
    for name, argv in commands:
        args = parser.parse_args(argv)
        assert args.diagnosis == name, argv


def test_bad_flags_are_usage_errors() -> None:
    parser = build_parser()
    for argv in (
        ["goal-chain", "--model", "m.zip", "--env-kwargs", "[1]"],  # not a JSON object
        ["upper-choices", "--model", "m.zip", "--pairs", "0"],
        ["layout", "--episodes", "0"],
        ["layout", "--n-goals", "7"],
        ["falls", "proxy", "--model", "m.zip", "--z-range", "0.7:0.4"],
        ["falls", "--model", "m.zip"],  # falls needs its mode
        ["stalls", "--model", "m.zip", "--algo", "qlearning"],  # not a goal hierarchy
    ):
        with pytest.raises(SystemExit):
            parser.parse_args(argv)


def test_the_loader_reads_the_class_takes_folders_and_overrides_and_refuses_other_models(tmp_path: Path) -> None:
    model = load_hierarchy(POINT)
    assert type(model) is HRLMG
    folder = tmp_path / "checkpoint_seed0"
    folder.mkdir()
    shutil.copy(POINT, folder / "model.zip")
    assert load_hierarchy(str(folder), "hrlmg", null_subgoal_redraws=7).null_subgoal_redraws == 7
    QLearning(gym.make("Maze2DMultiGoal-v0", m=0)).save(tmp_path / "q.zip")
    with pytest.raises(ValueError, match="goal hierarchy"):
        load_hierarchy(tmp_path / "q.zip")


# ------------------------------------------------------------------ goal-chain
def test_chain_report_links_add_up() -> None:
    model = HRLMG("PointMultiGoal-v0", seed=0, selector="nearest")
    report = goal_chain.chain_report(model, "PointMultiGoal-v0", n_goals=2, episodes=4, seed=0)
    first, second = report["links"]
    assert first["episodes_at_start"] == 4
    assert second["episodes_at_start"] == first["reached"]
    assert report["goals_reached"] * 4 == first["reached"] + second["reached"]
    assert report["success_rate"] * 4 == second["reached"]
    assert report["failed_fallen"] + report["failed_standing"] == 4 - second["reached"]
    assert "goal 2" in goal_chain.format_report(report)


def test_chain_report_plays_the_maze_with_its_keywords() -> None:
    maze = {"m": 0, "layout": "room"}
    model = HRLMG(gym.make("Maze2DMultiGoal-v0", n_goals=2, **maze), seed=0, selector="nearest")
    report = goal_chain.chain_report(model, "Maze2DMultiGoal-v0", n_goals=2, episodes=2, seed=0, env_kwargs=maze)
    assert report["links"][0]["episodes_at_start"] == 2 and report["fell_over_rate"] == 0.0
    assert "rooms" not in report


def test_subgoal_cycles_are_found_by_their_period() -> None:
    a, b, c = (np.array([float(i), 2.0]) for i in range(3))
    assert goal_chain.subgoal_cycle_period([c, a, b, a, b, a, b, a, b]) == 2
    assert goal_chain.subgoal_cycle_period([a] * 4) == 1
    assert goal_chain.subgoal_cycle_period([a, b, c, a, b, c, a, b, c, a, b, c]) == 3
    assert goal_chain.subgoal_cycle_period([a, b, a, c, a, b, a]) is None
    assert goal_chain.subgoal_cycle_period([]) is None


def test_rooms_report_accounts_for_every_option_and_time_out() -> None:
    model = HRLMG("PointFourRoomsMultiGoal-v0", seed=0, selector="nearest")
    report = goal_chain.chain_report(model, "PointFourRoomsMultiGoal-v0", n_goals=2, episodes=3, seed=0)
    rooms = report["rooms"]
    options = rooms["options_by_doorways"]
    assert sum(entry["options"] for entry in options.values()) >= 3  # at least one option per episode
    # a goal reached while another was pursued counts for no option: options reached <= goals reached
    assert sum(entry["reached"] for entry in options.values()) <= round(report["goals_reached"] * 3)
    assert rooms["timeouts"] == report["failed_standing"] == len(rooms["timeout_episodes"])
    assert sum(rooms["timeouts_by_doorways"].values()) == rooms["timeouts"]
    assert "doorway" in goal_chain.format_report(report)
    # the reacher has no rooms: no rooms report
    reacher = HRLMG("PointMultiGoal-v0", seed=0, selector="nearest")
    plain = goal_chain.chain_report(reacher, "PointMultiGoal-v0", n_goals=2, episodes=1, seed=0)
    assert "rooms" not in plain


def test_goal_chain_command_writes_the_report_it_prints(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "chain" / "point.json"
    main(["goal-chain", "--model", str(POINT), "--env", "PointMultiGoal-v0", "--episodes", "2", "--json", str(out)])
    report = json.loads(out.read_text())
    assert report["episodes"] == 2 and report["model"] == str(POINT) and report["load_kwargs"] == {}
    assert capsys.readouterr().out.strip() == goal_chain.format_report(report)


# ------------------------------------------------------------------ upper-choices
def maze_model() -> HRLMG:
    return HRLMG(gym.make("Maze2DMultiGoal-v0", m=1, layout="room"), seed=0)


def test_the_report_counts_every_pair_once() -> None:
    model = maze_model()
    report = upper_choices.choices_report(model, {"m": 1, "layout": "room"}, pairs=300, near=6, seed=0)
    assert sum(band["pairs"] for band in report["bands"]) == 300
    assert 0 <= report["pairs_near"] <= 300
    assert all(0.0 <= band["no_progress"] <= 1.0 for band in report["bands"])
    # a chain of hops is worth at most 0 (its goal reached on the first), less the longer it is
    values = [band["value_shortest_chain"] for band in report["bands"]]
    assert all(value <= 0.0 for value in values) and values == sorted(values, reverse=True)
    assert "free cells" in upper_choices.format_report(report)
    reach = report["bottom_reach"]
    assert 0.0 <= reach["precision"] <= 1.0 and 0.0 <= reach["recall"] <= 1.0
    assert len(reach["called_reachable_by_distance"]) == int(model.actuator.limits[0]) + 5


def test_the_measured_proposal_is_the_one_the_level_makes() -> None:
    model = maze_model()
    upper = model.actuator.levels[-1]
    env = gym.make("Maze2DMultiGoal-v0", m=1, layout="room").unwrapped
    cells = upper.subgoal_cells
    assert cells is not None
    xy = cells.astype(np.int64)
    states = env.observation_table[xy[:, 1], xy[:, 0]]
    rng = np.random.default_rng(0)
    for state_index, goal_index in rng.integers(len(cells), size=(10, 2)):
        values = upper_choices.level_q_values(upper, states[[state_index]], cells[[goal_index]])[0]
        values[state_index] = -np.inf  # never the cell it stands on
        proposal, _ = upper.act(states[state_index], cells[goal_index], False, rng, achieved_subgoal=cells[state_index])
        np.testing.assert_array_equal(proposal, cells[int(np.argmax(values))])


def test_a_reach_test_that_calls_exactly_the_cells_within_h_steps_scores_one() -> None:
    model = maze_model()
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
    reach = upper_choices.bottom_reach_report(model.actuator, env, states, cells, np.random.default_rng(0), sources=40)
    assert reach["precision"] == 1.0 and reach["recall"] == 1.0
    shares = reach["called_reachable_by_distance"]
    assert all(share == 1.0 for share in shares[:horizon] if share == share)
    assert all(share == 0.0 for share in shares[horizon:] if share == share)


def test_an_upper_level_that_only_values_the_goal_always_proposes_it(monkeypatch: pytest.MonkeyPatch) -> None:
    model = maze_model()
    cells = model.actuator.levels[-1].subgoal_cells
    assert cells is not None
    # every cell reachable; the only high Q-value of a pair is its goal cell's
    model.actuator.reachable_cells = lambda index, states: np.ones((len(states), len(cells)), dtype=bool)  # type: ignore[method-assign]
    monkeypatch.setattr(
        upper_choices,
        "level_q_values",
        lambda level, states, goals: np.where((goals[:, None, :] == cells[None]).all(axis=2), 0.0, -1.0),
    )
    report = upper_choices.choices_report(model, {"m": 1, "layout": "room"}, pairs=200, near=6, seed=1)
    assert report["pairs_near"] > 0
    assert report["goal_share"] == 1.0 and report["goal_rank_mean"] == 0.0
    # one hop straight to the goal: every proposal makes all the progress there is
    assert all(band["no_progress"] == 0.0 for band in report["bands"])


# ------------------------------------------------------------------ falls and stalls
class FallAt(gym.Wrapper):
    """Reports ``info["fell_over"]`` at step ``step`` of every episode (a fall, without turning the ant over)."""

    def __init__(self, env: gym.Env, step: int) -> None:
        super().__init__(env)
        self.fall_step, self.elapsed = step, 0

    def reset(self, **kwargs: Any) -> Any:
        self.elapsed = 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> Any:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.elapsed += 1
        return obs, reward, terminated, truncated, dict(info, fell_over=self.elapsed == self.fall_step)


def test_precursors_compare_the_window_before_each_fall_with_every_step() -> None:
    model = HRLMG("AntMultiGoal-v0", seed=0)
    env = FallAt(gym.make("AntMultiGoal-v0", n_goals=2, max_episode_steps=200), step=30)
    report = fall_diagnosis.precursors_report(model, env, episodes=2, seed=0, window=10, stand_z=0.55)
    assert report["falls"] == 2
    assert report["before_falls"]["steps"] == 2 * 10 and report["all_steps"]["steps"] == 2 * 30
    unfallen = fall_diagnosis.precursors_report(
        model, gym.make("AntMultiGoal-v0", n_goals=2, max_episode_steps=20), episodes=1, seed=0, window=10, stand_z=0.55
    )
    assert unfallen["falls"] == 0 and unfallen["before_falls"] is None and unfallen["all_steps"]["steps"] == 20
    subgoals = np.array([[0.0, 0.0, 0.55, 3.0, 4.0], [1.0, 1.0, 0.35, 0.0, 0.0]])
    assert fall_diagnosis.subgoal_features(subgoals, 0.55) == {"height_offset": 0.1, "planar_speed": 2.5, "steps": 2}


def test_the_proxy_clips_only_the_height_and_the_planar_velocities() -> None:
    identity = lambda scaled: np.asarray(scaled, dtype=np.float64)  # noqa: E731
    clip = fall_diagnosis.clipped_unscale(identity, (0.4, 0.7), 1.5)
    subgoals = clip(np.array([[5.0, -5.0, 0.9, 2.0, -3.0], [1.0, 2.0, 0.1, 0.5, 0.0]]))
    np.testing.assert_array_equal(subgoals, [[5.0, -5.0, 0.7, 1.5, -1.5], [1.0, 2.0, 0.4, 0.5, 0.0]])
    np.testing.assert_array_equal(fall_diagnosis.clipped_unscale(identity, None, None)(subgoals), subgoals)
    np.testing.assert_array_equal(fall_diagnosis.scaled_unscale(identity, 0.5)(np.ones(8)), np.full(8, 0.5))


def test_falls_proxy_command_plays_each_setting(tmp_path: Path) -> None:
    out = tmp_path / "proxy.json"
    argv = ["falls", "proxy", "--model", str(ANT), "--episodes", "1", "--env-kwargs", '{"max_episode_steps": 40}']
    main([*argv, "--z-range", "none", "0.4:0.7", "--action-scale", "1.0", "0.5", "--json", str(out)])
    written = json.loads(out.read_text())
    settings = [(r["z_range"], r["action_scale"]) for r in written["results"]]
    assert settings == [(None, 1.0), (None, 0.5), ([0.4, 0.7], 1.0), ([0.4, 0.7], 0.5)]
    assert all(r["episodes"] == 1 and r["ep_len"] <= 40 for r in written["results"])
    assert written["args"]["mode"] == "proxy" and written["args"]["env_kwargs"] == {"max_episode_steps": 40}


def record(success: bool, path: np.ndarray, fell_over: bool | None = False) -> EpisodeRecord:
    goals = np.zeros((2, 2))
    return EpisodeRecord(
        success=success,
        goals_reached=2 if success else 0,
        length=len(path) - 1,
        path=path,
        reach_order=[],
        goals=goals,
        start=path[0],
        fell_over=fell_over,
    )


def test_a_stall_is_a_failed_standing_episode_that_barely_moved_at_the_end() -> None:
    still = np.vstack([np.linspace([0.0, 0.0], [5.0, 0.0], 50), np.full((300, 2), 5.0)])
    moving = np.linspace([0.0, 0.0], [30.0, 0.0], 350)
    assert stalls.stalled(record(False, still), steps=200, distance=0.1)
    assert not stalls.stalled(record(False, moving), steps=200, distance=0.1)
    assert not stalls.stalled(record(True, still), steps=200, distance=0.1)  # succeeded
    assert not stalls.stalled(record(False, still, fell_over=True), steps=200, distance=0.1)  # fell
    assert not stalls.stalled(record(False, still[:100]), steps=200, distance=0.1)  # shorter than the window


def test_stalls_command_plays_each_redraw_setting(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "stalls.json"
    command = ["stalls", "--model", str(POINT), "--env", "PointMultiGoal-v0", "--episodes", "2"]
    main([*command, "--redraws", "0", "3", "--redraw-noise", "exploration", "gaussian", "--json", str(out)])
    results = json.loads(out.read_text())["results"]
    settings = [(r["null_subgoal_redraws"], r["null_subgoal_redraw_noise"]) for r in results]
    assert settings == [(0, "exploration"), (3, "exploration"), (3, "gaussian")]
    printed = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["success_rate"] for r in printed] == [r["success_rate"] for r in results]


# ------------------------------------------------------------------ levels
def test_levels_command_reports_each_level_on_the_maze(capsys: pytest.CaptureFixture[str]) -> None:
    command = ["levels", "--model", str(MAZE), "--env", "Maze2DMultiGoal-v0", "--env-kwargs", '{"m": 5}']
    main([*command, "--trials", "5", "--episodes", "1"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("bottom level: reached") and "of 5 subgoals" in lines[0]
    assert lines[1].startswith("upper level, 5 random (cell, goal) pairs")
    assert lines[2].startswith("1 deterministic episodes")
    assert sum("proposes" in line for line in lines) == 5


def test_levels_command_stops_walking_where_an_episode_ends(capsys: pytest.CaptureFixture[str]) -> None:
    # an episode of 12 steps ends during the first subgoal trials and the walk after the proposals
    short_episodes = ["--env", "PointMultiGoal-v0", "--env-kwargs", '{"max_episode_steps": 12}']
    main(["levels", "--model", str(POINT), *short_episodes, "--trials", "3", "--min-dist", "0.5", "--max-dist", "2"])
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("bottom level: reached") and "of 3 subgoals" in lines[0]
    assert lines[-1] == "  (the episode ended: its goals reached, a fall, or its step limit)"


def test_levels_bands_give_what_a_call_per_band_gives_and_go_to_the_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    point = ["levels", "--model", str(POINT), "--env", "PointMultiGoal-v0", "--trials", "4", "--seed", "3"]
    out = tmp_path / "levels.json"
    main([*point, "--min-dist", "0.5", "--max-dist", "2", "--bins", "0.5", "1", "2", "--json", str(out)])
    report = json.loads(out.read_text())
    assert report["horizon"] > 0 and report["args"]["bins"] == [0.5, 1.0, 2.0]
    assert [(band["min_dist"], band["max_dist"]) for band in report["bands"]] == [(0.5, 1.0), (1.0, 2.0)]
    capsys.readouterr()
    for band in report["bands"]:
        main([*point, "--min-dist", str(band["min_dist"]), "--max-dist", str(band["max_dist"])])
        alone = capsys.readouterr().out.splitlines()[0]
        assert alone.startswith(f"bottom level: reached {band['reached']} of {band['trials']} subgoals")
        assert band["rate"] == pytest.approx(band["reached"] / band["trials"])
    whole = report["bottom_level"]
    assert (whole["min_dist"], whole["max_dist"], whole["trials"]) == (0.5, 2.0, 4)


# ------------------------------------------------------------------ layout
def test_an_open_room_has_no_detour_and_a_perfect_maze_does() -> None:
    room = layout.layout_stats("room", m=3, episodes=50, n_goals=2, seed=0, maze_seed=0)
    maze = layout.layout_stats("maze", m=3, episodes=50, n_goals=2, seed=0, maze_seed=0)
    # in a room without obstacles every shortest path is a Manhattan path
    assert room["detour_mean"] == pytest.approx(1.0)
    assert maze["detour_mean"] > 1.0
    assert maze["tour_mean"] > room["tour_mean"]
    for row in (room, maze):
        assert 0.0 <= row["in_one_hop"] <= 1.0
        assert row["tour_share_of_limit"] == pytest.approx(row["tour_mean"] / row["step_limit"])


def test_the_tour_is_the_best_order_of_the_goals() -> None:
    # one goal: the tour is the start's path to it; checked against the environment's own BFS
    row = layout.layout_stats("maze", m=0, episodes=30, n_goals=1, seed=3, maze_seed=0)
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=1, layout="maze", maze_seed=0).unwrapped
    env.reset(seed=3)
    starts, goals = env.draw_episodes(30, rng=np.random.default_rng(3))
    cells = env.free_cells()
    expected = np.mean([env.shortest_path_length(cells[s], cells[g[0]]) for s, g in zip(starts, goals, strict=True)])
    assert row["tour_mean"] == pytest.approx(expected)
    assert row["detour_mean"] >= 1.0


def test_the_layout_command_writes_its_rows(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "stats.json"
    main(["layout", "--layouts", "room", "--m", "0", "--episodes", "5", "--json", str(out)])
    assert "| room | 0 |" in capsys.readouterr().out
    assert [r["m"] for r in json.loads(out.read_text())["rows"]] == [0]


def test_with_two_goals_the_tour_takes_the_shorter_order() -> None:
    row = layout.layout_stats("maze", m=2, episodes=40, n_goals=2, seed=5, maze_seed=0)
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


# ------------------------------------------------------------------ windows
def write_curve(folder: Path, seed: int, points: list[tuple[int, float]]) -> Path:
    """A batch-protocol curve of (timesteps, success_rate) rows in ``folder`` (its falls a tenth of the success)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"curve_seed{seed}.jsonl"
    rows = [
        {"batch": b + 1, "timesteps": t, "success_rate": s, "fell_over_rate": s / 10} for b, (t, s) in enumerate(points)
    ]
    path.write_text("".join(json.dumps(row) + "\n" for row in rows))
    return path


def test_window_means_average_each_window_and_mark_the_empty_ones() -> None:
    rows = [
        {"batch": i, "timesteps": t, "success_rate": s} for i, (t, s) in enumerate([(50, 0.2), (99, 0.4), (250, 1.0)])
    ]
    assert windows.window_means(rows, window=100, upto=400) == [(pytest.approx(0.3), 2), None, (1.0, 1), None]
    # a row past upto is left out; a window cut by upto still counts
    assert windows.window_means(rows, window=100, upto=150) == [(pytest.approx(0.3), 2), None]
    with pytest.raises(ValueError, match="upto >= window"):
        windows.window_means(rows, window=100, upto=50)
    with pytest.raises(ValueError, match="no 'goals_reached'"):
        windows.window_means(rows, window=100, upto=400, metric="goals_reached")


def test_windows_command_prints_one_row_per_seed_and_writes_json(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_curve(tmp_path / "lever_s0", 0, [(10_000, 0.0), (60_000, 0.5), (120_000, 1.0)])
    baseline = write_curve(tmp_path / "baseline", 1, [(30_000, 0.25)])
    write_curve(tmp_path / "baseline", 2, [(30_000, 0.75), (150_000, 0.5)])
    out = tmp_path / "windows.json"
    main(["windows", str(tmp_path / "lever_s0"), str(baseline.parent), "--window", "100000", "--upto", "200000",
          "--json", str(out)])  # fmt: skip
    table = capsys.readouterr().out
    assert "| lever_s0 | seed0 | 0.25 (2) | 1.00 (1) | 3 (120,000) | 0.05 |" in table
    assert "| baseline | seed1 | 0.25 (1) | - | 1 (30,000) | 0.03 |" in table
    assert "| baseline | seed2 | 0.75 (1) | 0.50 (1) |" in table
    rows = json.loads(out.read_text())["rows"]
    assert [row["seed"] for row in rows] == ["seed0", "seed1", "seed2"]
    with pytest.raises(SystemExit):
        main(["windows", str(tmp_path / "missing")])
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit):
        main(["windows", str(tmp_path / "empty")])
