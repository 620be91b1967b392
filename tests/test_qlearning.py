"""Tabular Q-learning on the maze: it learns, saves/loads, predicts like an SB3 model, is seeded."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.logger import configure
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_hrlmg  # noqa: F401  (registers the ids)
from sb3_hrlmg.qlearning import QLearning, maze_cell_index

ENV_ID = "Maze2DMultiGoal-v0"


def greedy_success(model: QLearning, n_episodes: int, seed: int, **env_kwargs: Any) -> float:
    env = Monitor(gym.make(ENV_ID, **env_kwargs))
    env.reset(seed=seed)
    successes: list[bool] = []

    def record(local_vars: dict[str, Any], _globals: dict[str, Any]) -> None:
        if local_vars["done"]:
            successes.append(bool(local_vars["info"]["is_success"]))

    evaluate_policy(model, env, n_eval_episodes=n_episodes, deterministic=True, callback=record)
    return float(np.mean(successes))


@pytest.fixture(scope="module")
def trained() -> QLearning:
    model = QLearning(gym.make(ENV_ID), exploration_fraction=0.5, seed=0)
    model.learn(400_000)
    return model


def test_learns_small_maze(trained: QLearning) -> None:
    assert greedy_success(trained, n_episodes=100, seed=123) >= 0.8


def test_save_load_identical_predictions(trained: QLearning, tmp_path: Path) -> None:
    trained.save(tmp_path / "q")
    loaded = QLearning.load(tmp_path / "q")
    np.testing.assert_array_equal(loaded.q_table, trained.q_table)
    vec_env = DummyVecEnv([lambda: gym.make(ENV_ID)] * 4)
    vec_env.seed(7)
    obs = vec_env.reset()
    for _ in range(50):
        actions, _ = trained.predict(obs, deterministic=True)  # type: ignore[arg-type]
        loaded_actions, _ = loaded.predict(obs, deterministic=True)  # type: ignore[arg-type]
        assert actions.shape == (4,)
        np.testing.assert_array_equal(actions, loaded_actions)
        obs, _, _, _ = vec_env.step(actions)
    # a loaded model keeps training on a matching maze, and refuses another layout
    loaded.set_env(gym.make(ENV_ID))
    loaded.learn(500, reset_num_timesteps=False)
    assert loaded.num_timesteps == trained.num_timesteps + 500
    with pytest.raises(ValueError, match="layout"):
        QLearning.load(tmp_path / "q", env=gym.make(ENV_ID, maze_seed=3)).learn(10)


def test_predict_single_and_stochastic(trained: QLearning) -> None:
    env = gym.make(ENV_ID)
    obs, _ = env.reset(seed=0)
    action, state = trained.predict(obs, deterministic=True)
    assert state is None and np.ndim(action) == 0 and env.action_space.contains(int(action))
    batched = {key: value[None] for key, value in obs.items()}
    np.testing.assert_array_equal(trained.predict(batched, deterministic=True)[0], [action])
    np.testing.assert_array_equal(trained.policy.q_values(batched)[0].argmax(), action)
    trained.exploration_rate = 1.0
    try:
        actions = [int(trained.predict(obs, deterministic=False)[0]) for _ in range(200)]
    finally:
        trained.exploration_rate = trained.exploration_final_eps
    assert set(actions) == {0, 1, 2, 3}


def test_state_key_is_agent_and_next_unreached_goal(trained: QLearning) -> None:
    env = gym.make(ENV_ID)
    maze = env.unwrapped
    free = maze.free_cells()  # type: ignore[attr-defined]
    index = maze_cell_index(maze.size, free)  # type: ignore[attr-defined]
    obs, _ = env.reset(options={"start": free[0], "goals": free[[5, 9]]})
    agent, target = trained.policy.state_keys({key: value[None] for key, value in obs.items()})
    assert (agent[0], target[0]) == (0, 5)
    obs["reached"] = np.array([1, 0], dtype=np.int8)
    _, target = trained.policy.state_keys({key: value[None] for key, value in obs.items()})
    assert target[0] == 9 == index[free[9][1] * maze.size + free[9][0]]  # type: ignore[attr-defined]
    obs["achieved_goal"] = np.array([0.0, 0.0])  # a wall cell
    with pytest.raises(ValueError, match="not a free cell"):
        trained.policy.state_keys({key: value[None] for key, value in obs.items()})


def test_seeded_determinism_and_callbacks() -> None:
    class CountSteps(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.calls = 0

        def _on_step(self) -> bool:
            self.calls += 1
            return self.calls < 3_000  # stops training early

    tables = []
    for _ in range(2):
        model = QLearning(ENV_ID, seed=3)
        model.learn(20_000)
        tables.append(model.q_table.copy())
    np.testing.assert_array_equal(tables[0], tables[1])
    assert not np.array_equal(tables[0], QLearning(ENV_ID, seed=4).learn(20_000).q_table)
    callback = CountSteps()
    model = QLearning(ENV_ID, seed=0).learn(10_000, callback=callback)
    assert callback.calls == model.num_timesteps == 3_000


def test_logs(tmp_path: Path) -> None:
    model = QLearning(gym.make(ENV_ID, max_episode_steps=40), seed=0)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(2_000, log_interval=5)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    for key in ("rollout/success_rate", "rollout/goals_reached", "rollout/ep_len_mean", "train/epsilon", "time/fps"):
        assert key in header


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"learning_rate": 0.0}, "learning_rate"),
        ({"learning_rate": 1.5}, "learning_rate"),
        ({"gamma": 1.1}, "gamma"),
        ({"exploration_final_eps": -0.1}, "exploration_final_eps"),
        ({"policy_kwargs": {"net_arch": [8]}}, "policy_kwargs"),
    ],
)
def test_bad_arguments(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        QLearning(ENV_ID, **kwargs)  # type: ignore[arg-type]


def test_rejects_other_environments() -> None:
    with pytest.raises(ValueError, match="Discrete"):
        QLearning("PointMultiGoal-v0")
    with pytest.raises(ValueError, match="multi-goal observation layout"):
        QLearning("CartPole-v1")
