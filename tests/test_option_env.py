"""The selector's option environment around a frozen actuator (SelectorOptionEnv).

One step is one option with HRL-MG's rules: the published point model run through the option
environment with its own selector plays its own episodes step for step, a scripted episode shows the
dynamic goal test and the rewards of paper Eq. 2, both environment checkers pass, a stock SB3 ``DQN``
learns on it a selector as good as the published one, and sb3-contrib's ``MaskablePPO`` uses its mask.
"""

from __future__ import annotations

import json
import time
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from sb3_contrib import MaskablePPO
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_hrlmg
from sb3_hrlmg.hierarchy.option_env import SelectorOptionEnv, evaluate_selector

MODELS = Path(__file__).resolve().parents[1] / "models"
POINT_MODEL = MODELS / "hrlmg_point2.zip"
#: start and goals of the scripted episode: goal 1 lies on the straight way to goal 0
PINNED = {"start": [0.0, 0.0], "goals": [[8.0, 0.0], [4.0, 0.0]]}


@pytest.fixture(scope="module")
def point_model() -> Any:
    return sb3_hrlmg.load(POINT_MODEL)


def point_option_env(model: Any, **kwargs: Any) -> SelectorOptionEnv:
    return SelectorOptionEnv(gym.make("PointMultiGoal-v0", n_goals=2), model, **kwargs)


def own_selector(model: Any) -> Any:
    """The published model's learned selector, deterministic, as a goal-choosing function."""

    def choose(obs: dict[str, np.ndarray]) -> int:
        batch = {key: np.asarray(value)[None] for key, value in obs.items()}
        return int(model.selector.predict(batch, deterministic=True)[0][0])

    return choose


def published_evaluation(name: str) -> dict[str, Any]:
    entries = json.loads((MODELS / "models.json").read_text())
    return next(entry for entry in entries if entry["name"] == name)


def test_spaces_only_view_as_hrlmg_builds_it(point_model: Any) -> None:
    space = point_model.observation_space
    view = SelectorOptionEnv(space)
    assert view.observation_space is space
    assert view.action_space == gym.spaces.Discrete(2)
    with pytest.raises(RuntimeError, match="SelectorOptionEnv\\(env, actuator_model\\)"):
        view.reset()
    with pytest.raises(RuntimeError, match="option loop"):
        view.step(0)
    with pytest.raises(ValueError, match="needs actuator_model"):
        SelectorOptionEnv(gym.make("PointMultiGoal-v0", n_goals=2))
    with pytest.raises(ValueError, match="pass the environment itself"):
        SelectorOptionEnv(space, point_model)


def test_environment_checkers_pass(point_model: Any) -> None:
    env = point_option_env(point_model)
    with warnings.catch_warnings():  # advice only: the robot state's unbounded Box, desired_goals' 2-D shape
        warnings.simplefilter("ignore")
        gymnasium_check_env(env, skip_render_check=True)
        sb3_check_env(env)


def test_options_replay_the_published_models_episodes(point_model: Any) -> None:
    """With the model's own selector, the option environment's episodes are ``model.predict``'s, step for step."""
    env = point_option_env(point_model)
    choose = own_selector(point_model)
    for seed in range(3):
        plain = gym.make("PointMultiGoal-v0", n_goals=2)
        obs, _ = plain.reset(seed=seed)
        state, done, path = None, False, [obs["observation"]]
        while not done:
            action, state = point_model.predict(obs, state=state, deterministic=True)
            obs, _, terminated, truncated, _ = plain.step(action)
            done = terminated or truncated
            path.append(obs["observation"])
        option_obs, _ = env.reset(seed=seed)
        done, steps = False, 0
        while not done:
            option_obs, _, terminated, truncated, info = env.step(choose(option_obs))
            done = terminated or truncated
            steps += info["primitive_steps"]
            # every option ends on the primitive step model.predict's selector decides again on
            np.testing.assert_array_equal(option_obs["observation"], path[steps])
        assert steps == len(path) - 1


def test_dynamic_goal_test_ends_the_option_on_another_goal(point_model: Any) -> None:
    env = point_option_env(point_model)
    env.reset(seed=0, options=PINNED)
    np.testing.assert_array_equal(env.action_masks(), [True, True])
    # heading for goal 0, the point passes goal 1 first: the option ends there, credited with goal 1
    _, reward, terminated, truncated, info = env.step(0)
    assert (reward, terminated, truncated) == (0.0, False, False)
    assert info["chosen_goal"] == 0 and info["credited_goal"] == 1 and not info["chose_reached_goal"]
    np.testing.assert_array_equal(info["option_reached"], [False, True])
    assert info["goals_reached"] == 1 and 0 < info["primitive_steps"] < 50
    np.testing.assert_array_equal(env.action_masks(), [True, False])
    # choosing the reached goal: allowed (stock DQN cannot mask), it reaches nothing: reward -1
    _, reward, terminated, _, info = env.step(1)
    assert (reward, terminated, info["chose_reached_goal"], info["credited_goal"]) == (-1.0, False, True, 1)
    np.testing.assert_array_equal(info["option_reached"], [False, False])
    # the last goal: mission accomplished, +1, the episode terminates
    _, reward, terminated, _, info = env.step(np.int64(0))
    assert (reward, terminated, info["is_success"], info["credited_goal"]) == (1.0, True, True, 0)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(0)


def test_without_the_dynamic_goal_test_the_option_runs_to_its_goal(point_model: Any) -> None:
    env = point_option_env(point_model, dynamic_goal_test=False)
    assert point_option_env(point_model).dynamic_goal_test  # the model's own setting by default
    env.reset(seed=0, options=PINNED)
    _, reward, terminated, _, info = env.step(0)
    # goal 1 is reached on the way, but the option goes on to goal 0, which ends the mission
    np.testing.assert_array_equal(info["option_reached"], [True, True])
    assert (reward, terminated, info["credited_goal"]) == (1.0, True, 0)


@pytest.mark.parametrize("goal_index", [2, -1, 0.0, "0", np.array([0, 1])])
def test_invalid_goal_index_is_a_clear_error(point_model: Any, goal_index: Any) -> None:
    env = point_option_env(point_model)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"goal_index .* must be an integer in \[0, 1\]"):
        env.step(goal_index)


def test_actuator_must_fit_the_environment(point_model: Any) -> None:
    with pytest.raises(ValueError, match="robot state shape"):
        SelectorOptionEnv(gym.make("AntMultiGoal-v0", n_goals=2), point_model)
    with pytest.raises(ValueError, match="trained actuator"):
        SelectorOptionEnv(gym.make("PointMultiGoal-v0", n_goals=2), object())


def test_stock_dqn_learns_a_selector_as_good_as_the_published_one(point_model: Any) -> None:
    """Stock SB3 DQN on the point twin's frozen actuator reaches at least the published selector's success.

    Both selectors play the same episodes: the published evaluation's (enjoy's, in models.json), whose
    number the published selector reproduces through the option environment, continued to
    200: over its 50 episodes one failure moves the rate by 0.02, about the gap between any
    two good selectors on this actuator (its options fail from some states whatever the order).
    """
    episodes = 200
    published = published_evaluation("hrlmg_point2")
    assert published["env"] == "PointMultiGoal-v0" and published["env_kwargs"] == {"n_goals": 2}
    evaluation = published["evaluation"]
    eval_env = point_option_env(point_model)
    own = own_selector(point_model)
    assert evaluate_selector(eval_env, own, evaluation["episodes"], evaluation["seed"]).success_rate == pytest.approx(
        evaluation["success_rate"]
    )
    reference = evaluate_selector(eval_env, own, episodes, evaluation["seed"])
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    started = time.time()
    try:
        dqn = DQN(
            "MultiInputPolicy",
            point_option_env(point_model),
            learning_rate=1e-3,
            buffer_size=10_000,
            learning_starts=100,
            batch_size=64,
            gamma=0.9,  # per option, HRL-MG's selector_gamma
            train_freq=1,
            gradient_steps=4,  # an option's primitive steps cost more than a few updates
            target_update_interval=100,
            exploration_fraction=0.3,
            policy_kwargs=dict(net_arch=[64, 64]),
            seed=0,
            device="cpu",
        )
        dqn.learn(1500)
    finally:
        torch.set_num_threads(threads)
    trained_s = time.time() - started
    learned = evaluate_selector(
        eval_env, lambda obs: int(dqn.predict(obs, deterministic=True)[0]), episodes, evaluation["seed"]
    )
    print(f"DQN on the option environment ({trained_s:.1f} s of training): {learned}; published: {reference}")
    assert learned.success_rate >= reference.success_rate


def test_maskable_ppo_never_chooses_a_reached_goal(point_model: Any) -> None:
    """sb3-contrib's MaskablePPO reads ``action_masks()``: in its rollouts no option pursues a reached goal."""
    chosen_reached: list[bool] = []

    class RecordChoices(BaseCallback):
        def _on_step(self) -> bool:
            chosen_reached.extend(info["chose_reached_goal"] for info in self.locals["infos"])
            return True

    ppo = MaskablePPO("MultiInputPolicy", point_option_env(point_model), n_steps=32, batch_size=32, n_epochs=1, seed=0)
    ppo.learn(32, callback=RecordChoices())
    assert len(chosen_reached) == 32 and not any(chosen_reached)
