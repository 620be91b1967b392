"""Falls: the Ant's ``terminate_on_fall`` option and how the goal hierarchies store a failed episode."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

import sb3_hrlmg  # noqa: F401  (registers the ids)
from sb3_hrlmg import HAC, HRLMG

TINY: dict[str, Any] = dict(buffer_size=5_000, batch_size=16, gradient_steps=1, net_arch=(16,), learning_starts=10_000)


def _upside_down(env: gym.Env) -> None:
    """Turn the ant's torso upside down (half a turn about x) where it stands."""
    ant = env.unwrapped
    qpos, qvel = ant.data.qpos.copy(), ant.data.qvel.copy()
    qpos[3:7] = (0.0, 1.0, 0.0, 0.0)  # quaternion (w, x, y, z)
    ant.set_state(qpos, qvel)


@pytest.mark.parametrize("env_id", ["AntMultiGoal-v0", "AntFourRoomsMultiGoal-v0"])
def test_terminate_on_fall_ends_the_episode_unsuccessfully(env_id: str) -> None:
    env = gym.make(env_id, terminate_on_fall=True)
    env.reset(seed=0)
    _, _, terminated, truncated, info = env.step(np.zeros(8))
    assert not terminated and not info["fell_over"]  # standing: nothing changes
    _upside_down(env)
    _, reward, terminated, truncated, info = env.step(np.zeros(8))
    assert info["fell_over"] and terminated and not truncated
    assert reward == 0.0 and not info["is_success"]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(8))


def test_without_the_option_a_fall_goes_on() -> None:
    env = gym.make("AntMultiGoal-v0")
    env.reset(seed=0)
    _upside_down(env)
    _, _, terminated, _, info = env.step(np.zeros(8))
    assert info["fell_over"] and not terminated


def test_bad_terminate_on_fall_raises() -> None:
    with pytest.raises(ValueError, match="terminate_on_fall must be True or False"):
        gym.make("AntMultiGoal-v0", terminate_on_fall="yes")


def test_the_algorithms_terminate_on_fall_switches_only_the_training_environment() -> None:
    """Made without the option, a training Ant ends its episodes on a fall once ``learn`` starts;
    an environment the model is evaluated on stays as made."""
    train_env, test_env = gym.make("AntFourRoomsMultiGoal-v0"), gym.make("AntFourRoomsMultiGoal-v0")
    model = HRLMG(train_env, seed=0, **TINY)
    assert model.terminate_on_fall  # HRL-MG's four-rooms default (sb3_hrlmg.defaults)
    assert not train_env.unwrapped.terminate_on_fall  # constructing changes nothing
    model.learn(5)
    assert train_env.unwrapped.terminate_on_fall
    obs, _ = test_env.reset(seed=0)
    model.predict(obs, deterministic=True)
    assert not test_env.unwrapped.terminate_on_fall
    # False leaves an environment made with the option as it was made
    made_so = gym.make("AntMultiGoal-v0", terminate_on_fall=True)
    HAC(made_so, seed=0, terminate_on_fall=False, **TINY).learn(5)
    assert made_so.unwrapped.terminate_on_fall


def test_terminate_on_fall_defaults_and_old_models() -> None:
    assert not HRLMG("AntMultiGoal-v0").terminate_on_fall  # the reacher's defaults met the paper without it
    assert not HAC("AntFourRoomsMultiGoal-v0").terminate_on_fall  # the baseline as published
    assert not HRLMG("PointMultiGoal-v0").terminate_on_fall
    published = Path(__file__).resolve().parent.parent / "models" / "hrlmg_point2.zip"
    assert not HRLMG.load(published).terminate_on_fall  # saved before the setting: trained without it


def test_terminate_on_fall_on_an_environment_without_falls_is_refused_early() -> None:
    with pytest.raises(ValueError, match="terminate_on_fall=True needs environments with a set_terminate_on_fall"):
        HRLMG("PointMultiGoal-v0", terminate_on_fall=True)


class FailAt(gym.Wrapper):
    """Terminates every episode unsuccessfully at step ``step`` (as a fallen Ant with ``terminate_on_fall``)."""

    def __init__(self, env: gym.Env, step: int) -> None:
        super().__init__(env)
        self.fail_step, self.elapsed = step, 0

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self.elapsed = 0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.elapsed += 1
        if self.elapsed == self.fail_step and not terminated:
            terminated, truncated = True, False
            info = dict(info, is_success=False, fell_over=True)
        return obs, reward, terminated, truncated, info


def _failing_point_env(step: int) -> DummyVecEnv:
    return DummyVecEnv([lambda: Monitor(FailAt(gym.make("PointMultiGoal-v0", n_goals=2), step))])


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_a_failed_episode_stores_penalties_at_every_level(algorithm: type) -> None:
    """The failing step's transitions: reward ``subgoal_penalty``, no bootstrap, never relabelled."""
    # HAC's top level proposes to the step limit here, so that the episode reaches its failing step
    extra = {} if algorithm is HRLMG else {"limit_top_level_in_training": False}
    model = algorithm(_failing_point_env(30), seed=0, horizon=4, **TINY, **extra)
    model.learn(30)
    penalty = model.actuator.subgoal_penalty
    for level in model.actuator.levels:
        buffer = level.buffer
        assert buffer.open_size() == 0
        last = buffer.size() - 1
        assert buffer.rewards[last, 0] == penalty and buffer.dones[last, 0] == 1.0
        assert not buffer.relabel_allowed[last]
        # the earlier transitions are ordinary ones: -1 or 0, relabelled in hindsight
        assert set(np.unique(buffer.rewards[:last, 0][buffer.relabel_allowed[:last]])) <= {-1.0, 0.0}
    bottom = model.actuator.levels[0].buffer
    assert bottom.size() == 30 and int((~bottom.relabel_allowed[: bottom.size()]).sum()) == 1
    if algorithm is HRLMG:
        selector = model.selector.replay_buffer
        last = selector.size() - 1
        # a failure, not the mission accomplished: -1 and no bootstrap from the failed state
        assert selector.rewards[last, 0] == -1.0 and selector.dones[last, 0] == 1.0


def test_an_unfailed_episode_stores_no_failure_penalty() -> None:
    model = HRLMG(_failing_point_env(10_000), seed=0, horizon=4, subgoal_testing=False, **TINY)
    model.learn(60)
    bottom = model.actuator.levels[0].buffer
    assert bottom.relabel_allowed[: bottom.size()].all()


class RecordActions(gym.Wrapper):
    """Keeps every action the environment is stepped with."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.taken: list[np.ndarray] = []

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        self.taken.append(np.array(action))
        return self.env.step(action)


def test_primitive_action_scale_shrinks_the_bottom_levels_actions(tmp_path) -> None:
    env = RecordActions(gym.make("PointMultiGoal-v0", n_goals=2))
    high = env.action_space.high
    model = HRLMG(env, seed=0, horizon=4, primitive_action_scale=0.5, **dict(TINY, learning_starts=0))
    model.learn(200)  # exploring: 30% uniform actions, which now stay in the smaller box too
    taken_actions = np.stack(env.taken)
    assert np.abs(taken_actions).max() <= 0.5 * high.max() + 1e-9
    assert np.abs(taken_actions).max() > 0.4 * high.max()  # the uniform draws fill it
    model.save(tmp_path / "model")
    obs, _ = env.reset(seed=1)
    full = HRLMG.load(tmp_path / "model", primitive_action_scale=1.0)
    action, _ = model.predict(obs, deterministic=True)
    assert np.all(np.abs(action) <= 0.5 * high + 1e-9)
    assert HRLMG.load(tmp_path / "model").actuator_settings.primitive_action_scale == 0.5
    assert full.actuator_settings.primitive_action_scale == 1.0


@pytest.mark.parametrize("scale", [0.0, 1.5, -0.2, True])
def test_bad_primitive_action_scale_raises(scale: Any) -> None:
    with pytest.raises(ValueError, match=r"primitive_action_scale must be a number in \(0, 1\]"):
        HRLMG("PointMultiGoal-v0", primitive_action_scale=scale)


def test_deterministic_action_scale_scales_only_deterministic_predictions() -> None:
    env = gym.make("PointMultiGoal-v0", n_goals=2)
    model = HRLMG(env, seed=0, horizon=4, **TINY)
    scaled = HRLMG(env, seed=0, horizon=4, deterministic_action_scale=0.5, **TINY)
    scaled.set_parameters(model.get_parameters())
    obs, _ = env.reset(seed=3)
    full_action, _ = model.predict(obs, deterministic=True)
    half_action, _ = scaled.predict(obs, deterministic=True)
    centre = (env.action_space.high + env.action_space.low) / 2
    np.testing.assert_allclose(half_action - centre, 0.5 * (full_action - centre), rtol=1e-6, atol=1e-7)
    # exploring predictions and training keep the policy's own scale: the same random stream, the same actions
    model._rng, scaled._rng = np.random.default_rng(5), np.random.default_rng(5)
    np.testing.assert_allclose(model.predict(obs, deterministic=False)[0], scaled.predict(obs, deterministic=False)[0])


def test_the_ants_deterministic_torques_default_to_0_8_and_0_6_on_four_rooms() -> None:
    assert HRLMG("AntMultiGoal-v0").actuator.deterministic_action_scale == 0.8
    assert HRLMG("AntFourRoomsMultiGoal-v0").actuator.deterministic_action_scale == 0.6
    assert HRLMG("AntMultiGoal-v0", deterministic_action_scale=1.0).actuator.deterministic_action_scale == 1.0
    assert HRLMG("PointMultiGoal-v0").actuator.deterministic_action_scale == 1.0
    assert HAC("AntMultiGoal-v0").actuator.deterministic_action_scale == 1.0
