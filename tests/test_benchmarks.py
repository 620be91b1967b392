"""The learning-curve script: batches, checkpoints and resuming (the README's long runs rely on it)."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

ROOT = Path(__file__).resolve().parents[1]


def load_script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_learning_curve_checkpoints_every_batch_and_resumes(tmp_path: Path) -> None:
    script = load_script("learning_curve")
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
    assert (tmp_path / "checkpoint_seed0.zip").exists() and (tmp_path / "buffers_seed0.pkl").exists()
    assert not list(tmp_path.glob("*.tmp.*")), "temporary checkpoint files left behind"

    resumed = script.parse_args([*common, "--max-batches", "3", "--resume"])
    script.run_seed(resumed, 0, {})
    rows = [json.loads(line) for line in curve.read_text().splitlines()]
    assert [row["batch"] for row in rows] == [1, 2, 3]
    assert rows[2]["timesteps"] > rows[1]["timesteps"] > rows[0]["timesteps"] > 0  # the step counter continues
