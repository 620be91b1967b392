"""The learning-curve script: batches, checkpoints and resuming (the README's long runs rely on it),
including runs killed at every point of a checkpoint's writes."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path
from types import ModuleType

import pytest
from benchmark_scripts import load_benchmark

ROOT = Path(__file__).resolve().parents[1]


load_script = load_benchmark


@pytest.fixture(scope="module")
def script() -> ModuleType:
    return load_script("learning_curve")


def test_learning_curve_checkpoints_every_batch_and_resumes(script: ModuleType, tmp_path: Path) -> None:
    common = [
        "--env", "Maze2DMultiGoal-v0", "--env-kwargs", '{"m": 0, "max_episode_steps": 40}',
        "--batch-episodes", "2", "--test-episodes", "1", "--out", str(tmp_path),
        "--hyperparams", json.dumps({"horizon": 3, "batch_size": 16, "gradient_steps": 1, "learning_starts": 20}),
    ]  # fmt: skip
    first = script.parse_args([*common, "--max-batches", "2"])
    script.run_seed(first, 0, json.loads(first.hyperparams))
    curve = tmp_path / "curve_seed0.jsonl"
    rows = [json.loads(line) for line in curve.read_text().splitlines()]
    assert [row["batch"] for row in rows] == [1, 2]
    folder = tmp_path / "checkpoint_seed0"
    assert {p.name for p in folder.iterdir()} == {"model.zip", "buffers.pkl", "state.json"}
    # a finished run also keeps its final model without buffers (small enough to commit)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "checkpoint_seed0",
        "curve_seed0.jsonl",
        "final_model_seed0.zip",
    ], "leftovers"

    resumed = script.parse_args([*common, "--max-batches", "3", "--resume"])
    script.run_seed(resumed, 0, {})
    rows = [json.loads(line) for line in curve.read_text().splitlines()]
    assert [row["batch"] for row in rows] == [1, 2, 3]
    assert rows[2]["timesteps"] > rows[1]["timesteps"] > rows[0]["timesteps"] > 0  # the step counter continues
    assert script.find_checkpoint_model(tmp_path, 0) == folder / "model.zip"


# ------------------------------------------------------------------- killed at the checkpoint boundary
POINT = [
    "--env", "PointMultiGoal-v0", "--env-kwargs", '{"max_episode_steps": 30}',
    "--batch-episodes", "2", "--test-episodes", "2",
    "--hyperparams", json.dumps({"learning_starts": 0, "gradient_steps": 1, "batch_size": 32}),
]  # fmt: skip


class Killed(BaseException):
    """The simulated kill: a BaseException, so that no ``except Exception`` of the code swallows it."""


def check_consistent(script: ModuleType, out: Path, batches: int) -> None:
    """The curve numbers its batches 1..n once each and agrees with the checkpoint, whose model and
    buffers agree with its state."""
    rows = [json.loads(line) for line in (out / "curve_seed0.jsonl").read_text().splitlines()]
    assert [row["batch"] for row in rows] == list(range(1, batches + 1))
    timesteps = [row["timesteps"] for row in rows]
    assert timesteps == sorted(set(timesteps)) and timesteps[0] > 0
    folder = script.recover_checkpoint(out, 0)
    assert folder == out / "checkpoint_seed0"
    state = json.loads((folder / "state.json").read_text())
    model, _ = script.load_checkpoint(
        folder, script.ALGORITHMS["hrlmg"], script.make_env("hrlmg", "PointMultiGoal-v0", {})
    )
    assert state["batch"] == batches and state["rows"] == rows
    assert model.num_timesteps == state["num_timesteps"] == rows[-1]["timesteps"]
    assert model._episode_num == state["episodes"] == 2 * batches
    assert script.buffer_sizes(model) == state["buffer_sizes"]
    # every primitive step is one transition of the bottom level: no buffer from another batch
    assert state["buffer_sizes"]["bottom"] == state["num_timesteps"]


@pytest.mark.parametrize("point", ["model", "buffers", "state", "aside", "renamed", "checkpoint_saved"])
def test_killed_at_the_checkpoint_boundary_resumes_consistently(
    script: ModuleType, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, point: str
) -> None:
    saves = []

    def kill_in_second_checkpoint(where: str) -> None:
        if where == "model":
            saves.append(where)
        if len(saves) == 2 and where == point:
            raise Killed(where)

    monkeypatch.setattr(script, "fault_hook", kill_in_second_checkpoint)
    args = script.parse_args([*POINT, "--out", str(tmp_path), "--max-batches", "3"])
    with pytest.raises(Killed):
        script.run_seed(args, 0, json.loads(args.hyperparams))
    # the second checkpoint is in place once its folder is renamed in
    completed = 2 if point in ("renamed", "checkpoint_saved") else 1
    lines = (tmp_path / "curve_seed0.jsonl").read_text().splitlines()
    assert len(lines) == 1  # the second row is appended only after its checkpoint
    assert json.loads((script.recover_checkpoint(tmp_path, 0) / "state.json").read_text())["batch"] == completed

    monkeypatch.setattr(script, "fault_hook", None)
    resumed = script.parse_args([*POINT, "--out", str(tmp_path), "--max-batches", "3", "--resume"])
    script.run_seed(resumed, 0, {})
    check_consistent(script, tmp_path, 3)
    # a finished run also keeps its final model without buffers (small enough to commit)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "checkpoint_seed0",
        "curve_seed0.jsonl",
        "final_model_seed0.zip",
    ], "leftovers"


def test_resume_refuses_mismatched_or_old_checkpoints(script: ModuleType, tmp_path: Path) -> None:
    args = script.parse_args([*POINT, "--out", str(tmp_path / "run"), "--max-batches", "1"])
    script.run_seed(args, 0, json.loads(args.hyperparams))
    state_file = tmp_path / "run" / "checkpoint_seed0" / "state.json"
    state = json.loads(state_file.read_text())
    state["buffer_sizes"]["bottom"] += 7  # buffers of another batch
    state_file.write_text(json.dumps(state))
    resume = script.parse_args([*POINT, "--out", str(tmp_path / "run"), "--max-batches", "2", "--resume"])
    with pytest.raises(RuntimeError, match=r"inconsistent \(buffer bottom: \d+ loaded, \d+ recorded\)"):
        script.run_seed(resume, 0, {})

    # the old layout (a bare zip and a pickle) is refused by --resume, still found by --evaluate-only
    old = tmp_path / "old"
    old.mkdir()
    shutil.copy(tmp_path / "run" / "checkpoint_seed0" / "model.zip", old / "checkpoint_seed0.zip")
    shutil.copy(tmp_path / "run" / "checkpoint_seed0" / "buffers.pkl", old / "buffers_seed0.pkl")
    resume = script.parse_args([*POINT, "--out", str(old), "--max-batches", "2", "--resume"])
    with pytest.raises(SystemExit, match="old layout"):
        script.run_seed(resume, 0, {})
    assert script.find_checkpoint_model(old, 0) == old / "checkpoint_seed0.zip"
    with pytest.raises(FileNotFoundError, match="no checkpoint of seed 1"):
        script.find_checkpoint_model(old, 1)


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
    # "after_torch" and "after_autograd": "after" with the levels' updates in torch, by hand and through autograd
    for other in ("after_torch", "after_autograd"):
        assert report["runs"][other]["batch_size"] == after["batch_size"]
    assert before["steps"] >= 300 and after["steps"] >= 300
    assert report["speedup"]["after/before"]["wall"] > 0 and report["speedup"]["after/after_autograd"]["cpu"] > 0
    assert report["speedup"]["after/after_torch"]["cpu"] > 0


def test_the_maze_learner_benchmark_times_one_update_both_ways(monkeypatch: pytest.MonkeyPatch, capsys) -> None:
    bench = load_script("bench_maze_learner")
    argv = ["bench_maze_learner.py", "--m", "0", "--learning-starts", "300", "--n-envs", "2", "--update-ms", "1"]
    monkeypatch.setattr(sys, "argv", argv)
    bench.main()
    report = json.loads(capsys.readouterr().out)
    assert set(report["cpu_ms_per_update_median"]) == {"bottom", "upper"}
    for timings in report["cpu_ms_per_update_median"].values():
        assert set(timings) == {"numpy", "torch", "autograd"} and all(value > 0 for value in timings.values())


def test_the_maze_learner_benchmark_times_learn_from_a_checkpoint_per_cap(
    monkeypatch: pytest.MonkeyPatch, capsys, tmp_path: Path
) -> None:
    from sb3_hrlmg.protocol import BatchProtocol, checkpoint_dir, train_cell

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
