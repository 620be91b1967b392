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


# ------------------------------------------------------------- n_agents > 1: agents side by side in numpy
@pytest.mark.parametrize(
    "env_kwargs",
    [
        {"m": 1, "max_episode_steps": 30},
        {"m": 1, "layout": "obstacles", "obstacle_density": 0.3, "max_episode_steps": 30},
        {"m": 0, "n_goals": 2, "goal_test": "euclidean", "goal_threshold": 1.0, "max_episode_steps": 40},
    ],
)
def test_agents_step_like_the_environment(env_kwargs: dict[str, Any]) -> None:
    from sb3_hrlmg.qlearning.qlearning import _Agents, _step_agents

    maze = gym.make(ENV_ID, **env_kwargs).unwrapped
    maze.reset(seed=0)
    free = maze.free_cells()  # type: ignore[attr-defined]
    n = maze.size  # type: ignore[attr-defined]
    free_flat = free[:, 1] * n + free[:, 0]
    moves = maze_cell_index(n, free)[maze.transition_table()[free_flat]]  # type: ignore[attr-defined]
    reach = maze.free_cell_goal_test()  # type: ignore[attr-defined]
    n_agents = 16
    starts, goals = maze.draw_episodes(n_agents)  # type: ignore[attr-defined]
    agents = _Agents(starts, goals, np.zeros(goals.shape, dtype=bool), np.zeros(n_agents, dtype=np.int64))
    envs = [gym.make(ENV_ID, **env_kwargs) for _ in range(n_agents)]

    def start(i: int) -> None:
        envs[i].reset(options={"start": free[agents.cell[i]], "goals": free[agents.goals[i]]})

    for i in range(n_agents):
        start(i)
    rng = np.random.default_rng(1)
    ended_episodes = {"terminated": 0, "truncated": 0}
    for _ in range(300):
        actions = rng.integers(4, size=n_agents)
        newly, n_reached, terminated, truncated, rewards = _step_agents(
            agents, actions, moves, reach, env_kwargs["max_episode_steps"]
        )
        for i, env in enumerate(envs):
            obs, reward, term, trunc, info = env.step(int(actions[i]))
            np.testing.assert_array_equal(obs["achieved_goal"], free[agents.cell[i]])
            np.testing.assert_array_equal(obs["reached"], agents.reached[i])
            np.testing.assert_array_equal(info["newly_reached"], newly[i])
            assert (reward, term, trunc, info["goals_reached"]) == (
                rewards[i],
                terminated[i],
                truncated[i],
                n_reached[i],
            )
            if term or trunc:
                ended_episodes["terminated" if term else "truncated"] += 1
                agents.cell[i : i + 1], agents.goals[i : i + 1] = maze.draw_episodes(1)  # type: ignore[attr-defined]
                agents.reached[i], agents.elapsed[i] = False, 0
                start(i)
    assert min(ended_episodes.values()) > 0


def test_draw_episodes_follows_the_reset_rules() -> None:
    maze = gym.make(ENV_ID, m=0, n_goals=3, goal_test="euclidean", goal_threshold=1.0).unwrapped
    maze.reset(seed=0)
    free = maze.free_cells()  # type: ignore[attr-defined]
    starts, goals = maze.draw_episodes(20_000)  # type: ignore[attr-defined]
    assert starts.shape == (20_000,) and goals.shape == (20_000, 3)
    assert np.all(np.sort(goals, axis=1)[:, 1:] != np.sort(goals, axis=1)[:, :-1])  # distinct goals
    distance = np.linalg.norm(free[starts][:, None, :] - free[goals], axis=-1)
    assert np.all(distance > 1.0)  # the start reaches no goal
    # every free cell is a goal about equally often (reset's uniform choice), within 5 standard errors
    counts = np.bincount(goals[:, 0], minlength=len(free))
    expected = 20_000 / len(free)
    assert np.all(np.abs(counts - expected) < 5 * np.sqrt(expected))
    with pytest.raises(ValueError, match="count"):
        maze.draw_episodes(-1)  # type: ignore[attr-defined]


class _Record(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.calls, self.finished, self.successes = 0, 0, 0

    def _on_step(self) -> bool:
        self.calls += 1
        dones = self.locals["dones"]
        assert dones.shape == self.locals["rewards"].shape == (32,)
        assert self.locals["new_obs"]["achieved_goal"].shape == (32, 2)
        for info, done in zip(self.locals["infos"], dones, strict=True):
            if done:
                self.finished += 1
                self.successes += int(info["is_success"])
                assert {"episode", "terminal_observation", "goals_reached"} <= set(info)
        return True


def test_agents_learn_small_maze(tmp_path: Path) -> None:
    model = QLearning(gym.make(ENV_ID), n_agents=32, seed=0)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    callback = _Record()
    model.learn(300_000, callback=callback, log_interval=200)
    assert model.num_timesteps == callback.calls * 32 >= 300_000
    assert callback.finished == model._episode_num > 0 and model.ep_success_buffer
    assert greedy_success(model, n_episodes=100, seed=123) >= 0.9
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"rollout/success_rate", "rollout/goals_reached", "train/epsilon"} <= set(header)
    # seeded: the same table again; saved and loaded, it keeps n_agents and trains on
    tables = [QLearning(gym.make(ENV_ID), n_agents=32, seed=5).learn(20_000).q_table for _ in range(2)]
    np.testing.assert_array_equal(*tables)
    model.save(tmp_path / "q")
    loaded = QLearning.load(tmp_path / "q", env=gym.make(ENV_ID))
    assert loaded.n_agents == 32
    loaded.learn(3_200, reset_num_timesteps=False)
    assert loaded.num_timesteps == model.num_timesteps + 3_200


def test_agents_stop_on_callback_and_plain_rewards() -> None:
    from sb3_hrlmg.experiments.protocol import StopAfterEpisodes

    stop = StopAfterEpisodes(50)
    model = QLearning(gym.make(ENV_ID, max_episode_steps=20), n_agents=8, goal_segments=False, seed=1)
    model.learn(100_000, callback=stop)
    assert 50 <= stop.finished < 50 + 8 and model.num_timesteps % 8 == 0 and model.num_timesteps < 100_000
    assert np.all(model.q_table <= 0.0) and np.any(model.q_table < 0.0)


@pytest.mark.parametrize("n_agents", [0, -3, 1.5, True, "8", 70_000])
def test_bad_n_agents(n_agents: object) -> None:
    with pytest.raises(ValueError, match=r"n_agents .* must be an integer in \[1, 65536\]"):
        QLearning(ENV_ID, n_agents=n_agents)  # type: ignore[arg-type]


def test_agents_need_the_maze() -> None:
    class Wrapped(gym.Wrapper):
        pass

    model = QLearning(ENV_ID, n_agents=4)
    model.set_env(DummyVecEnv([lambda: Wrapped(gym.make(ENV_ID))]))
    model.learn(8)  # a wrapper is fine: the maze is its unwrapped env
    assert model.num_timesteps == 8
