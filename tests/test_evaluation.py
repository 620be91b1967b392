"""Evaluation episodes, summaries, curve files, figures and the evaluation script (untrained tiny models)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import DDPG

from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.analysis.curves import curve_format, read_curves, read_learning_curves, read_zoo_curves
from sb3_hrlmg.analysis.evaluation import (
    EPISODE_KEYS,
    REPORT_KEYS,
    EpisodeRecord,
    EpisodeRecorder,
    evaluation_report,
    format_summary,
    run_episodes,
    summarize,
    summarize_over_seeds,
)
from sb3_hrlmg.analysis.plotting import aggregate_curves, plot_episode, plot_learning_curves

ROOT = Path(__file__).resolve().parents[1]
NO_LEARNING = dict(learning_starts=10**9, buffer_size=1_000, net_arch=(16, 16))
PNG_MAGIC = b"\x89PNG"


@pytest.fixture(scope="module")
def point_hrlmg() -> HRLMG:
    return HRLMG(gym.make("PointMultiGoal-v0"), seed=0, **NO_LEARNING)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def maze_hac() -> HAC:
    return HAC(gym.make("Maze2DMultiGoal-v0"), n_levels=3, seed=0, **NO_LEARNING)  # type: ignore[arg-type]


def check_consistent(record: EpisodeRecord, limit: int) -> None:
    assert 1 <= record.length <= limit
    assert record.path.shape == (record.length + 1, 2)
    np.testing.assert_allclose(record.path[0], record.start)
    assert record.goals_reached == len(record.reach_order) == int(record.reached.sum())
    assert record.success == (record.goals_reached == len(record.goals))
    steps = [step for _, step in record.reach_order]
    assert steps == sorted(steps) and all(0 <= step <= record.length for step in steps)
    assert len({index for index, _ in record.reach_order}) == len(record.reach_order)


def test_run_episodes_hrlmg_point(point_hrlmg: HRLMG) -> None:
    env = gym.make("PointMultiGoal-v0", max_episode_steps=40)
    records = run_episodes(point_hrlmg, env, 2, seed=3)
    assert len(records) == 2
    for record in records:
        check_consistent(record, 40)
        assert record.goals.shape == (2, 2)
        assert record.frames == []
        # the hierarchy's subgoals, read from the prediction state: one at the first step, then on changes
        assert record.subgoals and record.subgoals[0][0] == 0
        assert all(0 <= step < record.length and level == 0 and sg.shape == (2,) for step, level, sg in record.subgoals)
        assert record.chosen_goals and record.chosen_goals[0] == (0, record.chosen_goals[0][1])
        for (_, _, a), (_, _, b) in zip(record.subgoals, record.subgoals[1:], strict=False):
            assert not np.array_equal(a, b)
    # the same seed gives the same episodes (deterministic policy)
    again = run_episodes(point_hrlmg, env, 1, seed=3)[0]
    np.testing.assert_allclose(again.path, records[0].path)
    json.dumps(records[0].to_dict())


def test_run_episodes_hac_maze_render(maze_hac: HAC) -> None:
    env = gym.make("Maze2DMultiGoal-v0", render_mode="rgb_array")
    (record,) = run_episodes(maze_hac, env, 1, seed=0, render=True, deterministic=False, max_steps=30)
    check_consistent(record, 30)
    assert len(record.frames) == record.length + 1 and record.frames[0].ndim == 3
    # cells move by at most one per step
    assert np.all(np.abs(np.diff(record.path, axis=0)).sum(axis=1) <= 1)
    levels = {level for _, level, _ in record.subgoals}
    assert levels == {0, 1}  # three levels: subgoals for the bottom and the middle level


def test_run_episodes_stock_sb3_model_on_a_flat_view() -> None:
    env = gym.wrappers.FilterObservation(gym.make("PointMultiGoal-v0", max_episode_steps=25), ["observation"])
    model = DDPG("MultiInputPolicy", env, buffer_size=100, learning_starts=10**9, seed=0)
    (record,) = run_episodes(model, env, 1, seed=0)
    check_consistent(record, 25)
    assert record.subgoals == [] and record.chosen_goals == []
    assert record.goals.shape == (2, 2)
    np.testing.assert_allclose(record.path[-1], env.unwrapped._state()[:2])  # type: ignore[attr-defined]


def test_recorder_reach_order() -> None:
    env = gym.make("Maze2DMultiGoal-v0")
    obs, _ = env.reset(seed=0)
    recorder = EpisodeRecorder(env)
    recorder.start(obs, {"newly_reached": np.array([False, True]), "goals_reached": 1})
    recorder.step(obs, -1.0, {"newly_reached": np.array([False, False]), "goals_reached": 1})
    recorder.step(obs, -1.0, {"newly_reached": np.array([True, False]), "goals_reached": 2, "is_success": True})
    record = recorder.finish()
    assert record.reach_order == [(1, 0), (0, 2)]
    assert record.success and record.length == 2 and record.reward == -2.0
    assert record.reached.tolist() == [True, True]


def fake_record(success: bool, goals: int, length: int) -> EpisodeRecord:
    return EpisodeRecord(
        success=success,
        goals_reached=goals,
        length=length,
        path=np.zeros((length + 1, 2)),
        reach_order=[(i, i + 1) for i in range(goals)],
        goals=np.zeros((2, 2)),
        start=np.zeros(2),
    )


def test_summarize() -> None:
    records = [fake_record(True, 2, 10), fake_record(False, 1, 30), fake_record(True, 2, 20), fake_record(False, 0, 40)]
    summary = summarize(records)
    assert summary["n_episodes"] == 4
    assert summary["success_rate"] == pytest.approx({"mean": 0.5, "std": 0.5})
    assert summary["goals_reached"]["mean"] == pytest.approx(1.25)
    assert summary["goals_reached"]["std"] == pytest.approx(np.std([2, 1, 2, 0]))
    assert summary["ep_len"] == pytest.approx({"mean": 25.0, "std": np.std([10, 30, 20, 40])})
    assert "success 0.50 ± 0.50" in format_summary(summary)

    seeds = summarize_over_seeds([summary, summarize(records[:1])])
    assert seeds["n_seeds"] == 2 and seeds["n_episodes"] == 5
    assert seeds["success_rate"]["per_seed"] == [0.5, 1.0]
    assert seeds["success_rate"]["mean"] == pytest.approx(0.75)
    assert seeds["success_rate"]["std"] == pytest.approx(0.25)
    assert (seeds["ep_len"]["min"], seeds["ep_len"]["max"]) == (10.0, 25.0)
    assert "2 seeds" in format_summary(seeds)


def test_plot_episode(point_hrlmg: HRLMG, maze_hac: HAC, tmp_path: Path) -> None:
    point = gym.make("PointMultiGoal-v0", max_episode_steps=20)
    maze = gym.make("Maze2DMultiGoal-v0")
    outputs = [
        plot_episode(run_episodes(point_hrlmg, point, 1, seed=0)[0], point, tmp_path / "point.png"),
        plot_episode(run_episodes(maze_hac, maze, 1, seed=0, max_steps=20)[0], maze, tmp_path / "a" / "maze.png"),
        plot_episode(fake_record(True, 2, 3), maze, tmp_path / "fake.png", title="hand-made"),
    ]
    for out in outputs:
        assert out.stat().st_size > 1000 and out.read_bytes()[:4] == PNG_MAGIC


def write_curves(folder: Path, seeds: dict[int, list[float]], batch_episodes: int = 10) -> Path:
    folder.mkdir(parents=True)
    for seed, successes in seeds.items():
        rows = [
            {
                "batch": b,
                "train_episodes": b * batch_episodes,
                "timesteps": 100 * b,
                "wall_time_s": 1.5 * b,
                "peak_rss_mb": 100.0,
                "success_rate": s,
                "goals_reached": 2 * s,
                "ep_len": 50.0,
            }
            for b, s in enumerate(successes, start=1)
        ]
        (folder / f"curve_seed{seed}.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    return folder


def test_learning_curves(tmp_path: Path) -> None:
    a = write_curves(tmp_path / "a", {0: [0.0, 0.5, 0.95, 1.0], 1: [0.1, 0.3, 0.7, 0.92]})
    b = write_curves(tmp_path / "b", {0: [0.0, 0.2, 0.4]})
    curves = read_learning_curves(a)
    assert sorted(curves) == ["seed0", "seed1"] and len(curves["seed0"]) == 4
    agg = aggregate_curves(curves)
    np.testing.assert_allclose(agg["x"], [10, 20, 30, 40])
    np.testing.assert_allclose(agg["mean"], [0.05, 0.4, 0.825, 0.96])
    np.testing.assert_allclose(agg["min"], [0.0, 0.3, 0.7, 0.92])
    # seeds on different x grids: interpolated on the union, up to the last x every seed reached
    uneven = {"s0": curves["seed0"], "s1": [{"train_episodes": 15, "success_rate": 0.5}]}
    assert aggregate_curves(uneven)["x"].tolist() == [10.0, 15.0]
    for out, kwargs in [
        (tmp_path / "ab.png", {"folders_or_runs": [a, b], "labels": ["A", "B"]}),
        (tmp_path / "std.png", {"folders_or_runs": {"A": curves}, "band": "std", "x": "timesteps"}),
    ]:
        written = plot_learning_curves(path=out, **kwargs)  # type: ignore[arg-type]
        assert written.stat().st_size > 1000 and written.read_bytes()[:4] == PNG_MAGIC


def test_evaluate_model_script(point_hrlmg: HRLMG, tmp_path: Path) -> None:
    model_path = tmp_path / "tiny_hrlmg.zip"
    point_hrlmg.save(model_path)
    out = tmp_path / "eval"
    command = [sys.executable, str(ROOT / "examples" / "evaluate_model.py"), "--model", str(model_path)]
    command += ["--env", "PointMultiGoal-v0", "--episodes", "1", "--max-episode-steps", "8", "--seed", "1"]
    command += ["--out", str(out), "--video", "--video-size", "64"]
    result = subprocess.run(
        command, capture_output=True, text=True, timeout=120, env={**os.environ, "MUJOCO_GL": "egl"}
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "evaluation: success" in result.stdout
    report = json.loads((out / "report.json").read_text())
    assert tuple(report) == REPORT_KEYS
    assert report["algo"] == "hrlmg" and report["n_goals"] == 2  # read from the zip
    assert report["n_episodes"] == 1 and report["episodes"][0]["length"] == 8
    assert report["env_kwargs"] == {"n_goals": 2, "max_episode_steps": 8}
    assert report["files"]["plots"] == [str(out / "episode_0.png")]
    assert (out / "episode_0.png").stat().st_size > 1000
    video = Path(report["files"]["video"])
    assert video.suffix in (".mp4", ".gif") and video.exists() and video.stat().st_size > 0


def test_evaluation_report_one_layout_for_records_and_plain_episodes(point_hrlmg: HRLMG) -> None:
    records = run_episodes(point_hrlmg, gym.make("PointMultiGoal-v0", max_episode_steps=6), n_episodes=2, seed=0)
    common = {"algo": "hrlmg", "env_id": "PointMultiGoal-v0", "model_path": Path("m.zip"), "seed": 0}
    from_records = evaluation_report(records, env_kwargs={"n_goals": 2, "wrapper": object()}, **common)
    plain = [
        {"success": r.success, "goals_reached": r.goals_reached, "length": r.length, "return": r.reward}
        for r in records
    ]
    from_plain = evaluation_report(plain, n_goals=2, **common)
    assert tuple(from_records) == tuple(from_plain) == REPORT_KEYS
    assert from_records["env_kwargs"] == {"n_goals": 2}  # values that are not JSON are left out
    for key in REPORT_KEYS:
        if key not in ("episodes", "env_kwargs"):
            assert from_records[key] == from_plain[key], key
    assert from_records["n_goals"] == 2 and from_records["episode_length_mean"] == 6.0
    assert all(tuple(e)[: len(EPISODE_KEYS)] == EPISODE_KEYS for e in from_records["episodes"] + from_plain["episodes"])
    assert "path" in from_records["episodes"][0] and "reward" not in from_records["episodes"][0]
    json.dumps(from_records)
    with pytest.raises(ValueError, match="lacks \\['return'\\]"):
        evaluation_report([{"success": True, "goals_reached": 1, "length": 3}], **common)
    with pytest.raises(ValueError, match="at least one episode"):
        evaluation_report([], **common)


# ------------------------------------------------------------------- zoo and TensorBoard logs
def write_zoo_run(folder: Path, successes: list[list[float]], eval_every: int = 100, episode_length: int = 25) -> Path:
    """A synthetic zoo run folder: ``evaluations.npz`` (as EvalCallback writes it) and a monitor file."""
    folder.mkdir(parents=True)
    n = len(successes)
    np.savez(
        folder / "evaluations.npz",
        timesteps=np.arange(1, n + 1) * eval_every,
        results=np.zeros((n, len(successes[0]))),
        ep_lengths=np.full((n, len(successes[0])), episode_length),
        successes=np.array(successes, dtype=bool),
    )
    episodes = n * eval_every // episode_length
    lines = ['#{"t_start": 0.0, "env_id": "PointMultiGoal-v0"}', "r,l,t,is_success"]
    lines += [f"-25.0,{episode_length},{0.1 * (k + 1):.1f},{k % 2 == 1}" for k in range(episodes)]
    (folder / "0.monitor.csv").write_text("\n".join(lines) + "\n")
    return folder


def write_tensorboard_run(folder: Path, values: list[float], tag: str = "eval/success_rate") -> Path:
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(folder))
    for index, value in enumerate(values, start=1):
        writer.add_scalar(tag, value, 100 * index)
        writer.add_scalar("time/episodes", 4 * index, 100 * index)
    writer.close()
    return folder


def test_read_zoo_curves_from_evaluations_and_monitor(tmp_path: Path) -> None:
    logs = tmp_path / "logs" / "hrlmg"
    write_zoo_run(logs / "PointMultiGoal-v0_1", [[0, 0], [1, 0], [1, 1]])
    write_zoo_run(logs / "PointMultiGoal-v0_2", [[0, 1], [1, 1], [1, 1]])
    assert curve_format(logs) == curve_format(logs / "PointMultiGoal-v0_1") == "zoo"
    curves = read_curves(logs)
    assert sorted(curves) == ["PointMultiGoal-v0_1", "PointMultiGoal-v0_2"]
    rows = curves["PointMultiGoal-v0_1"]
    assert [row["success_rate"] for row in rows] == [0.0, 0.5, 1.0]
    assert [row["timesteps"] for row in rows] == [100, 200, 300]
    assert [row["train_episodes"] for row in rows] == [4, 8, 12]  # 25-step episodes ended by then
    assert read_zoo_curves(logs / "PointMultiGoal-v0_2")["PointMultiGoal-v0_2"][0]["success_rate"] == 0.5

    # no evaluations: the training episodes' is_success, 10 episodes per row
    (logs / "PointMultiGoal-v0_1" / "evaluations.npz").unlink()
    (row,) = read_zoo_curves(logs / "PointMultiGoal-v0_1")["PointMultiGoal-v0_1"]
    assert row["train_episodes"] == 10 and row["timesteps"] == 250 and row["success_rate"] == 0.5


def test_read_tensorboard_curves(tmp_path: Path) -> None:
    runs = tmp_path / "tb"
    write_tensorboard_run(runs / "HRLMG_1", [0.0, 0.5, 1.0])
    write_tensorboard_run(runs / "HRLMG_2", [0.25, 0.75], tag="rollout/success_rate")
    assert curve_format(runs) == "tensorboard"
    curves = read_curves(runs)
    assert sorted(curves) == ["HRLMG_1", "HRLMG_2"]
    assert [row["success_rate"] for row in curves["HRLMG_1"]] == [0.0, 0.5, 1.0]
    assert [row["timesteps"] for row in curves["HRLMG_1"]] == [100, 200, 300]
    assert [row["train_episodes"] for row in curves["HRLMG_1"]] == [4, 8, 12]
    assert [row["success_rate"] for row in curves["HRLMG_2"]] == [0.25, 0.75]  # the fallback tag
    (event_file,) = (runs / "HRLMG_1").glob("events.out.tfevents.*")
    assert curve_format(event_file) == "tensorboard" and len(read_curves(event_file)["HRLMG_1"]) == 3
    with pytest.raises(ValueError, match=r"no scalar eval/nope .*--tb-tag"):
        read_curves(runs, "tensorboard", tag="eval/nope")
    with pytest.raises(ValueError, match=r"not a learning-curve output"):
        read_curves(tmp_path / "absent")
