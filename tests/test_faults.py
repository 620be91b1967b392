"""Faults that must lose nothing: a save that fails half-way leaves the previous model whole."""

from __future__ import annotations

import errno
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3.common.base_class as sb3_base_class

from sb3_hrlmg import HAC, QLearning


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
