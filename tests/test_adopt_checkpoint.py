"""benchmarks/adopt_old_checkpoint.py: an old-layout checkpoint becomes a folder that --resume continues."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import pytest
from benchmark_scripts import load_benchmark

from sb3_hrlmg import HRLMG

ROOT = Path(__file__).resolve().parents[1]
SMALL = {"learning_starts": 0, "gradient_steps": 1, "batch_size": 16, "buffer_size": 5_000}


load_script = load_benchmark


def write_old_layout(out: Path, steps: int, curve_steps: int) -> None:
    model = HRLMG(gym.make("PointMultiGoal-v0", n_goals=2), seed=0, **SMALL)
    model.learn(steps)
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "checkpoint_seed0.zip")
    model.save_replay_buffer(out / "buffers_seed0.pkl")
    row = {"batch": 1, "train_episodes": 1, "timesteps": curve_steps, "wall_time_s": 3.0, "success_rate": 0.0}
    (out / "curve_seed0.jsonl").write_text(json.dumps(row) + "\n")


def test_consistent_old_checkpoint_is_adopted_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "run"
    write_old_layout(out, steps=300, curve_steps=300)
    adopt = load_script("adopt_old_checkpoint")
    folder = adopt.adopt("hrlmg", gym.make("PointMultiGoal-v0", n_goals=2), out, 0)
    assert (folder / "state.json").is_file() and (out / "checkpoint_seed0.zip.adopted").is_file()
    curves = load_script("learning_curve")
    args = curves.parse_args(
        ["--env", "PointMultiGoal-v0", "--out", str(out), "--resume", "--max-batches", "2", "--batch-episodes", "1",
         "--test-episodes", "1", "--hyperparams", json.dumps(SMALL)]
    )  # fmt: skip
    curves.run_seed(args, 0, SMALL)
    rows = [json.loads(line) for line in (out / "curve_seed0.jsonl").read_text().splitlines()]
    assert [row["batch"] for row in rows] == [1, 2]
    assert rows[1]["timesteps"] > 300


def test_inconsistent_old_checkpoint_is_refused(tmp_path: Path) -> None:
    out = tmp_path / "run"
    write_old_layout(out, steps=300, curve_steps=250)  # the curve's last row is not the model's batch
    adopt = load_script("adopt_old_checkpoint")
    with pytest.raises(SystemExit, match="inconsistent"):
        adopt.adopt("hrlmg", gym.make("PointMultiGoal-v0", n_goals=2), out, 0)
