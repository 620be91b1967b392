"""The speed benchmarks of benchmarks/ on tiny budgets."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest
from benchmark_scripts import load_benchmark

ROOT = Path(__file__).resolve().parents[1]


load_script = load_benchmark


def test_the_maze_learner_benchmark_times_both_learners(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    bench = load_script("bench_maze_learner")
    argv = ["bench_maze_learner.py", "--m", "0", "--steps", "300", "--learning-starts", "250", "--repeats", "1"]
    monkeypatch.setattr(sys, "argv", [*argv, "--n-envs", "2", "--hyperparams", '{"batch_size": 128}'])
    bench.main()
    report = json.loads(capsys.readouterr().out)
    before, after = report["runs"]["before"], report["runs"]["after"]
    assert (before["n_envs"], before["gradient_steps"], before["batch_size"]) == (1, 40, 1024)
    # "after" is the maze's defaults today (sb3_hrlmg.defaults) with --hyperparams over them, on the
    # given number of environments
    assert (after["n_envs"], after["gradient_steps"], after["batch_size"]) == (2, 40, 128)
    assert set(report["runs"]) == {"before", "after"}
    assert before["steps"] >= 300 and after["steps"] >= 300
    assert report["speedup"]["after/before"]["wall"] > 0 and report["speedup"]["after/before"]["cpu"] > 0


@pytest.mark.skipif(shutil.which("git") is None, reason="needs git (a worktree of the commit)")
def test_the_maze_learner_benchmark_times_this_tree_against_a_commit_past_warm_steps(
    monkeypatch: pytest.MonkeyPatch, capsys
) -> None:
    bench = load_script("bench_maze_learner")
    argv = ["bench_maze_learner.py", "--m", "0", "--warm-steps", "300", "--steps", "200", "--learning-starts", "250"]
    monkeypatch.setattr(sys, "argv", [*argv, "--n-envs", "2", "--repeats", "1", "--against-commit", "HEAD"])
    bench.main()
    report = json.loads(capsys.readouterr().out)
    runs = report["runs"]
    assert set(runs) == {"working_tree", "against"}
    # each side imported its own tree's package: the commit's checkout is another folder
    assert runs["against"]["package"] != runs["working_tree"]["package"]
    assert runs["against"]["commit"].split("-")[0] == runs["working_tree"]["commit"].split("-")[0]
    assert all(run["steps_per_second"] > 0 and run["steps_per_cpu_second"] > 0 for run in runs.values())
    assert report["speedup"]["wall"] > 0


def test_the_maze_learner_benchmark_times_one_update_both_ways(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    bench = load_script("bench_maze_learner")
    argv = ["bench_maze_learner.py", "--m", "0", "--learning-starts", "300", "--n-envs", "2", "--update-ms", "1"]
    monkeypatch.setattr(sys, "argv", argv)
    bench.main()
    report = json.loads(capsys.readouterr().out)
    assert set(report["cpu_ms_per_update_median"]) == {"bottom", "upper"}
    for timings in report["cpu_ms_per_update_median"].values():
        assert set(timings) == {"numpy", "autograd"} and all(value > 0 for value in timings.values())


def test_the_maze_learner_benchmark_times_learn_from_a_checkpoint_per_cap(
    monkeypatch: pytest.MonkeyPatch, capsys, tmp_path: Path
) -> None:
    from sb3_hrlmg.experiments.checkpoints import checkpoint_dir
    from sb3_hrlmg.experiments.protocol import train_cell
    from sb3_hrlmg.experiments.spec import BatchProtocol

    maze = {"m": 0, "n_goals": 2}
    hyper = {"learning_starts": 0, "batch_size": 16, "buffer_size": 5_000, "net_arch": [16]}
    train_cell("hrlmg", "Maze2DMultiGoal-v0", maze, hyper, 0, BatchProtocol(4, 1, 2), tmp_path, n_envs=2)
    capsys.readouterr()  # the run's own lines
    # a run stopped with most of its planned budget left (this one's 2 batches used it up)
    state_path = checkpoint_dir(tmp_path, 0) / "state.json"
    state_path.write_text(json.dumps({**json.loads(state_path.read_text()), "planned_timesteps": 10**6}))
    bench = load_script("bench_maze_learner")
    argv = ["bench_maze_learner.py", "--from-checkpoint", str(checkpoint_dir(tmp_path, 0)), "--env-kwargs", "{}"]
    monkeypatch.setattr(sys, "argv", [*argv, "--m", "0", "--n-envs", "2", "--steps", "400", "--repeats", "1"])
    bench.main()
    report = json.loads(capsys.readouterr().out)
    assert set(report["runs"]) == {"inf", "0.1"}
    for cap, run in report["runs"].items():
        assert run["steps_per_second"] > 0 and run["repeats"][0]["steps"] >= 400
        assert run["repeats"][0]["max_updates_per_step"] == cap
    # two levels at most 0.1 updates each per step with the cap
    assert report["runs"]["0.1"]["level_updates_per_step"] <= 0.2 + 1e-9


def test_the_level_update_benchmark_times_both_ways(tmp_path: Path) -> None:
    bench = load_script("bench_level_updates")
    out = tmp_path / "updates.json"
    argv = ["--env", "PointMultiGoal-v0", "--warm-steps", "300", "--gradient-steps", "2", "--batch-size", "16"]
    report = bench.main([*argv, "--repeats", "2", "--json", str(out)])
    assert json.loads(out.read_text()) == report
    assert set(report["cpu_ms_per_update_median"]) == {"bottom", "upper"}
    for timings in report["cpu_ms_per_update_median"].values():
        assert timings["sb3"] > 0 and timings["batched"] > 0 and timings["speedup"] > 0
    for runs in report["cpu_ms_per_update"].values():
        assert len(runs["sb3"]) == len(runs["batched"]) == 2


def test_the_async_benchmark_times_both_loops_with_the_same_updates(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    bench = load_script("bench_async")
    out = tmp_path / "bench.json"
    argv = ["bench_async.py", "--env", "PointMultiGoal-v0", "--steps", "400", "--warmup", "200", "--actors", "0", "1"]
    monkeypatch.setattr(sys, "argv", [*argv, "--collect-only", "--json", str(out)])
    bench.main()
    runs = json.loads(out.read_text())["runs"]
    assert [(run["n_actors"], run["gradient_steps"]) for run in runs] == [(0, 40), (1, 40), (0, 0)]
    synchronous, asynchronous, collect_only = runs
    # the same schedule of updates in both loops: only where the steps are collected differs
    assert synchronous["bottom_updates_per_step"] == pytest.approx(asynchronous["bottom_updates_per_step"], rel=0.35)
    assert synchronous["bottom_updates_per_step"] > 0 and collect_only["bottom_updates_per_step"] == 0
    assert {"learner_wait_share", "actor_wait_share", "speedup"} <= set(asynchronous)
