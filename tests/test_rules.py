"""One rule per concept: "first unreached goal", the observation keys and the sparse reward, and their users."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest

import sb3_hrlmg
from sb3_hrlmg import HAC, QLearning
from sb3_hrlmg.baselines.her import FlatGoalEnv
from sb3_hrlmg.envs.core import MULTI_GOAL_KEYS, GoalTest, check_multi_goal_space, goal_reward
from sb3_hrlmg.hierarchy.policies import random_unreached
from sb3_hrlmg.hierarchy.selectors import REFERENCE_SELECTORS, first_unreached, first_unreached_goal

#: reached masks of three goals and their first unreached goal (the last goal when all are reached)
MASKS = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 1], [1, 0, 1], [1, 1, 1]], dtype=np.int8)
FIRST = np.array([0, 1, 2, 0, 1, 2])


# ------------------------------------------------------------------ first unreached goal
def test_first_unreached_goal_single_batched_and_all_reached() -> None:
    for mask, expected in zip(MASKS, FIRST, strict=True):
        answer = first_unreached_goal(mask)
        assert answer.shape == () and int(answer) == expected
        assert first_unreached({"reached": mask}) == expected  # the "listed" selector
    np.testing.assert_array_equal(first_unreached_goal(MASKS), FIRST)
    np.testing.assert_array_equal(first_unreached_goal(MASKS.reshape(2, 3, 3)), FIRST.reshape(2, 3))
    np.testing.assert_array_equal(first_unreached_goal(MASKS.astype(np.float32)), FIRST)  # masks from a VecEnv
    assert int(first_unreached_goal(np.ones(1))) == 0  # one goal, reached
    assert REFERENCE_SELECTORS["listed"] is first_unreached


def test_every_goal_choosing_rule_answers_the_last_goal_when_all_are_reached() -> None:
    obs = {
        "reached": np.ones(3),
        "desired_goals": np.array([[0.0, 0.0], [5.0, 0.0], [9.0, 0.0]]),
        "achieved_goal": np.zeros(2),
    }
    for name, rule in REFERENCE_SELECTORS.items():
        assert rule(obs) == 2, name
    rows = np.array([[1.0, 1.0, 1.0], [1.0, 0.0, 1.0]])
    assert random_unreached(rows, np.random.default_rng(0)).tolist() == [2, 1]
    obs["reached"] = np.array([1.0, 0.0, 0.0])
    assert REFERENCE_SELECTORS["nearest"](obs) == 1  # the nearest unreached one, as before


def test_flat_goal_env_target_follows_the_rule_to_the_terminal_step() -> None:
    env = FlatGoalEnv(gym.make("PointMultiGoal-v0", n_goals=2))
    # the second listed goal lies on the way to the first: passed first, then the first is reached
    goals = np.array([[5.0, 0.0], [2.0, 0.0]])
    obs, _ = env.reset(options={"start": (0.0, 0.0), "goals": goals})
    assert env.target_index == int(first_unreached_goal(obs["observation"][-2:]))
    terminated = False
    for _ in range(200):
        obs, _, terminated, _, _ = env.step(np.array([1.0, 0.0]))
        reached = obs["observation"][-2:]
        assert env.target_index == int(first_unreached_goal(reached))
        np.testing.assert_array_equal(obs["desired_goal"], goals[env.target_index])
        if terminated:
            break
    assert terminated and env.target_index == 1  # every goal reached: the last listed goal


def test_qlearning_state_key_follows_the_rule() -> None:
    model = QLearning(gym.make("Maze2DMultiGoal-v0", n_goals=3))
    env = gym.make("Maze2DMultiGoal-v0", n_goals=3)
    obs, _ = env.reset(seed=0)
    batch = {key: np.repeat(value[None], len(MASKS), axis=0) for key, value in obs.items()}
    batch["reached"] = MASKS
    _, targets = model.policy.state_keys(batch)
    np.testing.assert_array_equal(targets, model.policy.cells(obs["desired_goals"][FIRST]))


def test_hac_end_goal_follows_the_rule() -> None:
    model = HAC(gym.make("PointMultiGoal-v0", n_goals=3), seed=0, buffer_size=100, net_arch=(8,))
    obs, _ = gym.make("PointMultiGoal-v0", n_goals=3).reset(seed=0)
    for mask, expected in zip(MASKS[:-1], FIRST[:-1], strict=True):  # a whole mask ends the episode first
        batch = {**{key: value[None] for key, value in obs.items()}, "reached": mask[None]}
        _, state = model.predict(batch, episode_start=np.array([True]), deterministic=True)
        assert state[0, 0] == expected


# ------------------------------------------------------------------ keys and reward
@pytest.mark.parametrize("env_id", sorted(sb3_hrlmg.ENV_ENTRY_POINTS))
def test_every_environment_has_the_one_layout(env_id: str) -> None:
    space = gym.make(env_id).observation_space
    assert set(check_multi_goal_space(space, env_id).spaces) == set(MULTI_GOAL_KEYS)
    with pytest.raises(ValueError, match=r"QLearning needs the multi-goal observation layout"):
        check_multi_goal_space(gym.spaces.Dict({"observation": space["observation"]}), "QLearning")


def test_goal_reward_is_the_goal_tests_reward() -> None:
    assert float(goal_reward(True)) == 0.0 and float(goal_reward(False)) == -1.0
    hits = np.array([[True, False], [False, True]])
    rewards = goal_reward(hits)
    assert rewards.dtype == np.float32 and rewards.tolist() == [[0.0, -1.0], [-1.0, 0.0]]
    test = GoalTest(np.array([0.5, 0.5]))
    achieved, desired = np.zeros((3, 2)), np.array([[0.0, 0.0], [1.0, 0.0], [0.2, 0.4]])
    np.testing.assert_array_equal(test.reward(achieved, desired), goal_reward(test(achieved, desired)))
