"""docs/extending.md's example: a task written against the public contract only, checked by both
environment checkers and learned by HRL-MG in seconds; a task that breaks the contract is told which piece."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

from sb3_hrlmg import HRLMG
from sb3_hrlmg.analysis.evaluation import run_episodes, summarize

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "own_environment.py"


def load_example() -> ModuleType:
    spec = importlib.util.spec_from_file_location("own_environment", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["own_environment"] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def example() -> ModuleType:
    return load_example()


@pytest.mark.parametrize("n_goals", [1, 2])
def test_the_example_passes_both_environment_checkers(example: ModuleType, n_goals: int) -> None:
    gymnasium_check_env(example.DotMultiGoalEnv(n_goals=n_goals), skip_render_check=True)
    sb3_check_env(example.DotMultiGoalEnv(n_goals=n_goals), warn=True)


def test_hrlmg_learns_the_example(example: ModuleType) -> None:
    """The example's own settings, a shorter budget: every test episode visits both goals."""
    model = HRLMG("DotMultiGoal-v0", seed=0, learning_starts=1_000, batch_size=256, gradient_steps=10)
    model.learn(15_000)
    success = summarize(run_episodes(model, gym.make("DotMultiGoal-v0"), 30, seed=1))["success_rate"]["mean"]
    assert success >= 0.9, success


def broken(example: ModuleType, **changes: Any) -> gym.Env:
    env = example.DotMultiGoalEnv(n_goals=2)
    for name, value in changes.items():
        if value is None:
            delattr(env, name)
        else:
            setattr(env, name, value)
    return env


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"goal_spec": None}, r"needs env.unwrapped.goal_spec \(a sb3_hrlmg.envs.GoalSpec"),
        ({"max_episode_steps": None}, r"needs env.unwrapped.max_episode_steps"),
        ({"goal_spec": "box"}, r"goal_spec must be a sb3_hrlmg.envs.GoalSpec, got 'box'"),
    ],
)
def test_a_missing_piece_of_the_contract_is_named(example: ModuleType, change: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        HRLMG(broken(example, **change))


def test_a_goal_spec_that_does_not_fit_the_observation_is_named(example: ModuleType) -> None:
    from dataclasses import replace

    from gymnasium import spaces

    from sb3_hrlmg.envs import Projection

    env = example.DotMultiGoalEnv(n_goals=2)
    cube = spaces.Box(-4.0, 4.0, shape=(3,), dtype=np.float64)
    env.goal_spec = replace(env.goal_spec, goal_space=cube, goal_projection=Projection.select((0, 1, 2)))
    with pytest.raises(ValueError, match=r"'achieved_goal' has shape \(2,\), but goal_spec's goal space makes it \(3"):
        HRLMG(env)
    env = example.DotMultiGoalEnv(n_goals=2)
    env.goal_spec = replace(env.goal_spec, subgoal_projection=Projection.select((0, 5)))
    with pytest.raises(ValueError, match=r"subgoal_projection must select 2 entries of the 2-entry state"):
        HRLMG(env)


@pytest.mark.parametrize("key", ["newly_reached", "goals_reached"])
def test_an_info_without_the_keys_the_algorithms_read_is_named(example: ModuleType, key: str) -> None:
    env = example.DotMultiGoalEnv(n_goals=2, max_episode_steps=5)
    tracker_info = env.tracker.info
    env.tracker.info = lambda newly: {k: v for k, v in tracker_info(newly).items() if k != key}
    model = HRLMG(env, learning_starts=10_000, buffer_size=1_000)
    with pytest.raises(ValueError, match=rf"reads info\['{key}'\]"):
        model.learn(20)
