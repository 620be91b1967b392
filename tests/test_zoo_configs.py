"""Every zoo config entry builds its HRLMG model and trains a few steps, so configs never drift."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import pytest
import yaml

import sb3_hrlmg
from sb3_hrlmg import HRLMG

CONFIG = Path(__file__).resolve().parents[1] / "zoo_configs" / "hrlmg.yml"
ENTRIES = yaml.safe_load(CONFIG.read_text())


def test_every_environment_has_an_entry() -> None:
    assert set(sb3_hrlmg.ENV_ENTRY_POINTS) <= set(ENTRIES)


@pytest.mark.parametrize("env_id", sorted(ENTRIES))
def test_entry_instantiates_and_runs(env_id: str) -> None:
    hyperparams = dict(ENTRIES[env_id])
    assert hyperparams.pop("n_timesteps") > 0
    env_kwargs = hyperparams.pop("env_kwargs", {})
    # a tiny run: keep the entry's arguments, shrink only what makes it slow
    hyperparams.update(learning_starts=20, batch_size=16, gradient_steps=1, buffer_size=2_000)
    model = HRLMG(env=gym.make(env_id, max_episode_steps=60, **env_kwargs), seed=0, **hyperparams)
    model.learn(60)
    assert model.num_timesteps == 60
