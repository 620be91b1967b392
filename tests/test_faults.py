"""Faults that must lose nothing: a save that fails half-way leaves the previous model whole; two runs
never write into one folder."""

from __future__ import annotations

import errno
import json
import socket
import subprocess
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3.common.base_class as sb3_base_class

from sb3_hrlmg import HAC, QLearning
from sb3_hrlmg.experiments.protocol import train_cell
from sb3_hrlmg.experiments.spec import BatchProtocol


def _full_disk(path: Any, *args: Any, **kwargs: Any) -> None:
    """What a full disk does to SB3's zip writer: a few bytes land, then the write fails."""
    with open(path, "wb") as file:
        file.write(b"PK\x03\x04 truncated")
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.parametrize("suffix", ["model.zip", "model"])
def test_a_failed_save_keeps_the_previous_model(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, suffix: str) -> None:
    env = gym.make("PointMultiGoal-v0", n_goals=2)
    model = HAC(env, buffer_size=1_000, net_arch=(8,), seed=0)
    model.save(tmp_path / suffix)
    saved = (tmp_path / "model.zip").read_bytes()
    monkeypatch.setattr(sb3_base_class, "save_to_zip_file", _full_disk)
    with pytest.raises(OSError, match="No space left"):
        model.save(tmp_path / suffix)
    assert (tmp_path / "model.zip").read_bytes() == saved
    assert sorted(path.name for path in tmp_path.iterdir()) == ["model.zip"]  # no partial file left
    monkeypatch.undo()
    obs, _ = env.reset(seed=0)
    action, _ = HAC.load(tmp_path / "model.zip").predict(obs, deterministic=True)
    np.testing.assert_array_equal(action, model.predict(obs, deterministic=True)[0])


def test_qlearning_saves_atomically_too(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    model = QLearning(gym.make("Maze2DMultiGoal-v0", m=3, n_goals=2), seed=0)
    model.save(tmp_path / "table")
    saved = (tmp_path / "table.zip").read_bytes()
    monkeypatch.setattr(sb3_base_class, "save_to_zip_file", _full_disk)
    with pytest.raises(OSError):
        model.save(tmp_path / "table")
    assert (tmp_path / "table.zip").read_bytes() == saved


def test_a_second_run_on_a_folder_in_use_is_refused_and_a_stale_lock_is_taken_over(tmp_path: Path) -> None:
    protocol = BatchProtocol(batch_episodes=1, test_episodes=1, max_batches=1)
    point, hyper = {"max_episode_steps": 20}, {"learning_starts": 0, "gradient_steps": 1, "batch_size": 16}
    lock = tmp_path / ".lock_seed0"
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        lock.write_text(json.dumps({"pid": other.pid, "host": socket.gethostname()}))
        with pytest.raises(RuntimeError, match=f"in use.*process {other.pid}"):
            train_cell("hac", "PointMultiGoal-v0", point, hyper, 0, protocol, tmp_path, resume=True)
        assert not (tmp_path / "curve_seed0.jsonl").exists()  # refused before writing anything
    finally:
        other.kill()
        other.wait()
    # the holder is gone (killed): its lock no longer blocks, and the run removes its own at the end
    train_cell("hac", "PointMultiGoal-v0", point, hyper, 0, protocol, tmp_path, resume=True)
    assert len((tmp_path / "curve_seed0.jsonl").read_text().splitlines()) == 1
    assert not lock.exists()
