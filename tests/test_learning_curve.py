"""python -m sb3_hrlmg.learning_curve: batches, checkpoints and resuming (the README's long runs rely on it),
including runs killed at every point of a checkpoint's writes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from types import ModuleType

import pytest

from sb3_hrlmg import learning_curve
from sb3_hrlmg.experiments.checkpoints import buffer_sizes, find_checkpoint_model, load_checkpoint, recover_checkpoint
from sb3_hrlmg.experiments.protocol import make_env
from sb3_hrlmg.registry import get_algorithm


@pytest.fixture(scope="module")
def script() -> ModuleType:
    return learning_curve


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
    assert find_checkpoint_model(tmp_path, 0) == folder / "model.zip"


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
    folder = recover_checkpoint(out, 0)
    assert folder == out / "checkpoint_seed0"
    state = json.loads((folder / "state.json").read_text())
    model, _ = load_checkpoint(folder, get_algorithm("hrlmg").cls, make_env("hrlmg", "PointMultiGoal-v0", {}))
    assert state["batch"] == batches and state["rows"] == rows
    assert model.num_timesteps == state["num_timesteps"] == rows[-1]["timesteps"]
    assert model._episode_num == state["episodes"] == 2 * batches
    assert buffer_sizes(model) == state["buffer_sizes"]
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
    assert json.loads((recover_checkpoint(tmp_path, 0) / "state.json").read_text())["batch"] == completed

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
    assert find_checkpoint_model(old, 0) == old / "checkpoint_seed0.zip"
    with pytest.raises(FileNotFoundError, match="no checkpoint of seed 1"):
        find_checkpoint_model(old, 1)


def test_the_command_line_keeps_its_flags(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        learning_curve.parse_args(["--help"])
    help_text = capsys.readouterr().out
    for flag in ("--algo", "--env-kwargs", "--train-env-kwargs", "--converged-success", "--evaluate-only"):
        assert flag in help_text, flag
    assert help_text.startswith("usage: python -m sb3_hrlmg.learning_curve")
