"""SB3's plain loop (``action, _ = model.predict(obs)``, the state not passed back) acts with the hierarchy's
state all the same: the policy carries it between calls."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from sb3_hrlmg import HRLMG

MODEL = Path(__file__).resolve().parents[1] / "models" / "hrlmg_point2.zip"
EPISODES = 50


def _success(model: HRLMG, pass_state: bool, seed: int = 100) -> float:
    """Deterministic success over ``EPISODES`` seeded episodes, the state passed back or not."""
    env = gym.make("PointMultiGoal-v0", n_goals=2)
    successes = 0
    for episode in range(EPISODES):
        obs, _ = env.reset(seed=seed + episode)
        state, start, done, info = None, np.ones(1, dtype=bool), False, {}
        while not done:
            if pass_state:
                action, state = model.predict(obs, state=state, episode_start=start, deterministic=True)
                start = np.zeros(1, dtype=bool)
            else:
                action, _ = model.predict(obs, deterministic=True)  # SB3's README loop
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        successes += bool(info["is_success"])
    return successes / EPISODES


def test_the_plain_loop_keeps_the_hierarchys_state() -> None:
    model = HRLMG.load(MODEL)
    with_state = _success(model, pass_state=True)
    plain = _success(model, pass_state=False)
    assert with_state >= 0.8  # the published model (0.98 on its own 50 episodes)
    assert abs(plain - with_state) <= 0.04, (plain, with_state)


def test_a_new_episode_starts_the_carried_state_afresh() -> None:
    model = HRLMG.load(MODEL)
    env = gym.make("PointMultiGoal-v0", n_goals=2)
    obs, _ = env.reset(seed=1)
    model.predict(obs, deterministic=True)
    carried = model.policy._carried_state({key: np.asarray(value)[None] for key, value in obs.items()})
    assert carried is not None and carried[0, 0] >= 0  # the same episode: its end goal goes on
    obs, _ = env.reset(seed=2)  # other goals: a new episode
    fresh = model.policy._carried_state({key: np.asarray(value)[None] for key, value in obs.items()})
    assert fresh is not None and fresh[0, 0] == -1
