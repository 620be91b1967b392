"""The flat goal-env view: SB3's checkers, the goal-test reward, the target switch, DDPG/DQN + HER runs."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest
import yaml
from stable_baselines3 import DDPG, DQN, HerReplayBuffer
from stable_baselines3.common.env_checker import _check_goal_env_compute_reward, _check_goal_env_obs, check_env

import sb3_hrlmg
from sb3_hrlmg.baselines.her import FlatGoalEnv, make_ddpg_her, make_dqn_her

CONFIG = Path(__file__).resolve().parents[1] / "zoo_configs" / "ddpg_her.yml"


@pytest.mark.parametrize("n_goals", [1, 2])
@pytest.mark.parametrize("env_id", sorted(sb3_hrlmg.ENV_ENTRY_POINTS))
def test_check_env_and_goal_env_contract(env_id: str, n_goals: int) -> None:
    env = FlatGoalEnv(gym.make(env_id, n_goals=n_goals))
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict)
    env.reset(seed=0)
    env.action_space.seed(0)
    check_env(env, warn=True)
    # check_env finds goal envs through env.unwrapped (the multi-goal env): run its goal-env checks here
    obs, _ = env.reset(seed=1)
    _check_goal_env_obs(obs, space, "reset")
    for _ in range(20):
        target = env.target_index
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        _check_goal_env_obs(obs, space, "step")
        assert space.contains(obs)
        if env.target_index == target:  # no switch on this step: SB3's own assertion applies as is
            _check_goal_env_compute_reward(dict(obs), env, float(reward), info)  # type: ignore[arg-type]
        if terminated or truncated:
            break


@pytest.mark.parametrize("env_id", ["PointMultiGoal-v0", "Maze2DMultiGoal-v0"])
def test_compute_reward_is_the_vectorised_goal_test(env_id: str) -> None:
    env = FlatGoalEnv(gym.make(env_id, n_goals=2))
    test = env.unwrapped.goal_spec.goal_test  # type: ignore[attr-defined]
    rng = np.random.default_rng(0)
    space = env.observation_space["desired_goal"]  # type: ignore[index]
    desired = rng.uniform(space.low, space.high, size=(64, space.shape[0]))
    achieved = desired + rng.uniform(-2.0, 2.0, size=desired.shape) * test.threshold
    rewards = env.compute_reward(achieved, desired, [{}] * 64)
    assert rewards.shape == (64,) and rewards.dtype == np.float32
    np.testing.assert_array_equal(rewards, np.where(test(achieved, desired), 0.0, -1.0))
    assert 0 < np.count_nonzero(rewards == 0) < 64
    np.testing.assert_array_equal(env.compute_reward(achieved[None], desired[None], {}), rewards[None])


def test_target_switches_exactly_when_reached() -> None:
    env = FlatGoalEnv(gym.make("PointMultiGoal-v0", n_goals=2))
    goals = np.array([[2.0, 0.0], [5.0, 0.0]])
    obs, _ = env.reset(options={"start": (0.0, 0.0), "goals": goals})
    np.testing.assert_array_equal(obs["desired_goal"], goals[0])
    reached_before = np.zeros(2)
    for _ in range(200):
        target = env.target_index
        obs, reward, terminated, _, info = env.step(np.array([1.0, 0.0]))
        reached_now = obs["observation"][-2:]
        assert reward == (0.0 if reached_now[target] > reached_before[target] else -1.0)
        expected = target if not reached_now[target] or terminated else int(np.flatnonzero(reached_now == 0)[0])
        assert env.target_index == expected
        np.testing.assert_array_equal(obs["desired_goal"], goals[expected])
        np.testing.assert_array_equal(reached_now, info["newly_reached"] | (reached_before > 0))
        reached_before = reached_now
        if terminated:
            break
    assert terminated and info["is_success"] and env.target_index == 1


def test_goal_passed_out_of_order_is_skipped() -> None:
    env = FlatGoalEnv(gym.make("PointMultiGoal-v0", n_goals=2))
    goals = np.array([[5.0, 0.0], [2.0, 0.0]])  # the second listed goal lies on the way to the first
    env.reset(options={"start": (0.0, 0.0), "goals": goals})
    rewards, targets = [], []
    for _ in range(200):
        obs, reward, terminated, _, info = env.step(np.array([1.0, 0.0]))
        rewards.append(reward)
        targets.append(env.target_index)
        if info["newly_reached"][1]:
            assert reward == -1.0 and env.target_index == 0  # passing goal 1 is not reaching the target
            assert obs["observation"][-1] == 1.0
        if terminated:
            break
    assert terminated and set(targets[:-1]) == {0} and rewards[-1] == 0.0 and rewards.count(0.0) == 1
    assert targets[-1] == 1  # every goal reached: the rule's answer, the last listed goal


def test_rejects_envs_without_the_layout() -> None:
    with pytest.raises(ValueError, match="multi-goal"):
        FlatGoalEnv(gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match="make_dqn_her"):
        make_ddpg_her("Maze2DMultiGoal-v0")
    with pytest.raises(ValueError, match="make_ddpg_her"):
        make_dqn_her("PointMultiGoal-v0")


SMALL: dict[str, Any] = dict(learning_starts=100, batch_size=64, gradient_steps=5, buffer_size=2_000, seed=0)


def test_ddpg_her_learn_point() -> None:
    model = make_ddpg_her("PointMultiGoal-v0", env_kwargs=dict(max_episode_steps=50), **SMALL)
    assert isinstance(model, DDPG) and isinstance(model.replay_buffer, HerReplayBuffer)
    assert model.gamma == 0.98 and model.policy_kwargs["net_arch"] == [64, 64, 64]
    model.learn(300)
    assert model.num_timesteps == 300 and model.replay_buffer.size() > 0


def test_dqn_her_learn_maze() -> None:
    model = make_dqn_her("Maze2DMultiGoal-v0", env_kwargs=dict(max_episode_steps=50), **SMALL)
    assert isinstance(model, DQN) and isinstance(model.replay_buffer, HerReplayBuffer)
    model.learn(300)
    assert model.num_timesteps == 300


def test_zoo_config_covers_every_env_and_builds() -> None:
    entries = yaml.safe_load(CONFIG.read_text())
    assert set(sb3_hrlmg.ENV_ENTRY_POINTS) <= set(entries)
    for env_id, entry in entries.items():
        entry = dict(entry)
        assert entry.pop("env_wrapper") == "sb3_hrlmg.baselines.her.FlatGoalEnv"
        assert entry.pop("replay_buffer_class") == "HerReplayBuffer"
        assert entry.pop("n_timesteps") > 0
        env = FlatGoalEnv(gym.make(env_id, **entry.pop("env_kwargs", {})))
        algo = DQN if isinstance(env.action_space, gym.spaces.Discrete) else DDPG
        for key in ("policy_kwargs", "replay_buffer_kwargs"):
            entry[key] = eval(entry[key])  # the RL Zoo evaluates these strings the same way
        entry.pop("noise_type", None), entry.pop("noise_std", None)
        assert "is_success" in eval(entry.pop("monitor_kwargs"))["info_keywords"]  # the zoo's, for its Monitor
        if isinstance(entry.get("train_freq"), list):
            entry["train_freq"] = tuple(entry["train_freq"])
        entry.update(buffer_size=1_000)
        model = algo(env=env, replay_buffer_class=HerReplayBuffer, **entry)
        assert model.replay_buffer is not None
