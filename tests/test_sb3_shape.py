"""The hierarchies in SB3's shape: collect_rollouts / train, the callback hooks, predict in the policy,
constructors that list their arguments."""

from __future__ import annotations

import inspect
import warnings
from dataclasses import fields
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback, StopTrainingOnMaxEpisodes
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.type_aliases import RolloutReturn

from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.hierarchy.algorithm import HierarchicalAlgorithm
from sb3_hrlmg.hierarchy.policies import HierarchyPolicy
from sb3_hrlmg.hierarchy.settings import ActuatorSettings

TINY: dict[str, Any] = dict(buffer_size=5_000, batch_size=16, gradient_steps=2, learning_starts=100, net_arch=(16,))
SELECTOR: dict[str, Any] = dict(selector_batch_size=8, selector_learning_starts=2, selector_net_arch=(8,))


class HookCounter(BaseCallback):
    """Counts every hook SB3's callbacks have and checks their order."""

    def __init__(self) -> None:
        super().__init__()
        self.counts = {"training_start": 0, "rollout_start": 0, "step": 0, "rollout_end": 0, "training_end": 0}
        self.in_rollout = False

    def _on_training_start(self) -> None:
        self.counts["training_start"] += 1

    def _on_rollout_start(self) -> None:
        assert not self.in_rollout, "on_rollout_start twice without on_rollout_end"
        self.in_rollout = True
        self.counts["rollout_start"] += 1

    def _on_step(self) -> bool:
        assert self.in_rollout, "on_step outside a rollout"
        self.counts["step"] += 1
        return True

    def _on_rollout_end(self) -> None:
        assert self.in_rollout
        self.in_rollout = False
        self.counts["rollout_end"] += 1

    def _on_training_end(self) -> None:
        self.counts["training_end"] += 1


def _point_env(max_episode_steps: int = 50) -> gym.Env:
    return gym.make("PointMultiGoal-v0", n_goals=2, max_episode_steps=max_episode_steps)


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_learn_fires_every_sb3_callback_hook(algorithm: type[HierarchicalAlgorithm]) -> None:
    # HAC's top level proposes to the step limit here (its published limit would end episodes earlier)
    kwargs = dict(TINY, **SELECTOR) if algorithm is HRLMG else dict(TINY, limit_top_level_in_training=False)
    model = algorithm(_point_env(), seed=0, horizon=5, **kwargs)
    counter = HookCounter()
    model.learn(300, callback=counter)
    counts = counter.counts
    assert counts["training_start"] == counts["training_end"] == 1
    assert counts["step"] == 300
    # one rollout per episode (50 steps each: 6 of them), the budget's end closes the last
    assert counts["rollout_start"] == counts["rollout_end"] == 6
    assert model._episode_num == 6 and model.actuator.levels[0].model._n_updates > 0


def test_collect_rollouts_collects_until_an_episode_ends_and_train_updates_every_learner() -> None:
    model = HRLMG(_point_env(40), seed=1, horizon=5, **dict(TINY, learning_starts=0), **SELECTOR)
    _, callback = model._setup_learn(10_000, HookCounter())
    assert model.env is not None
    rollout = model.collect_rollouts(model.env, callback)
    assert isinstance(rollout, RolloutReturn)
    assert (rollout.episode_timesteps, rollout.n_episodes, rollout.continue_training) == (40, 1, True)
    assert model.num_timesteps == 40 and model.selector.replay_buffer.size() >= 1
    for _ in range(6):  # the bottom level's buffer warm (the levels' own learning_starts: 250 transitions)
        model.collect_rollouts(model.env, callback)
    bottom = model.actuator.levels[0]
    assert bottom.buffer.size() == 280 and bottom.model._n_updates == 0
    model.train(gradient_steps=3, batch_size=8)
    assert bottom.model._n_updates == 3
    assert model.selector._n_updates > 0  # the selector trains after the levels


def test_predict_delegates_to_the_policy() -> None:
    model = HRLMG(_point_env(), seed=2, horizon=5, **TINY, **SELECTOR)
    assert isinstance(model.policy, HierarchyPolicy)
    obs, _ = model.env.envs[0].reset(seed=3)  # type: ignore[union-attr]
    model._rng = np.random.default_rng(7)
    start = np.ones(1, dtype=bool)  # each call a fresh episode
    by_model = [model.predict(obs, episode_start=start)[0] for _ in range(3)]
    model.policy.rng = np.random.default_rng(7)
    by_policy = [model.policy.predict(obs, episode_start=start)[0] for _ in range(3)]
    # the same exploring draws from the same generator: model.predict is the policy's
    np.testing.assert_array_equal(np.stack(by_model), np.stack(by_policy))
    action, state = model.policy.predict(obs, deterministic=True)
    assert action.shape == model.action_space.shape and state.shape[0] == 1


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_constructors_list_every_setting(algorithm: type[HierarchicalAlgorithm]) -> None:
    parameters = inspect.signature(algorithm).parameters
    for item in fields(ActuatorSettings):
        assert item.name in parameters, item.name
        if algorithm is HRLMG:  # HAC's published defaults differ (tests/test_settings.py lists them)
            assert parameters[item.name].default == item.default
        assert f":param {item.name}:" in (algorithm.__doc__ or "")
    assert not any(p.kind is p.VAR_KEYWORD for p in parameters.values())  # no **kwargs to guess through


def test_keywords_replace_the_fields_of_a_given_settings_object() -> None:
    settings = ActuatorSettings(horizon=7, gamma=0.9)
    model = HAC(_point_env(), actuator_settings=settings, gamma=0.95, **TINY)
    assert model.actuator_settings.horizon == 7 and model.gamma == 0.95
    with pytest.raises(TypeError, match="unexpected keyword"):
        HAC(_point_env(), horizn=5)  # type: ignore[call-arg]


def test_learn_below_learning_starts_warns_once() -> None:
    model = HAC(_point_env(), seed=0, horizon=5, **TINY)  # learning_starts=100
    with pytest.warns(UserWarning, match="before learning_starts=100"):
        model.learn(60)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model.learn(30, reset_num_timesteps=False)  # once per model
        model.learn(200)  # past learning_starts: no warning


def test_callbacks_see_the_run_name(capsys: pytest.CaptureFixture[str]) -> None:
    model = HAC(_point_env(), seed=0, horizon=5, limit_top_level_in_training=False, **TINY)
    model.learn(1_000, callback=StopTrainingOnMaxEpisodes(max_episodes=2, verbose=1))
    assert model.num_timesteps == 100  # two 50-step episodes
    assert "because the HAC model reached max_episodes=2" in capsys.readouterr().out


@pytest.mark.parametrize("net_arch", [[24, 24], dict(pi=[24, 24], qf=[24, 24])])
def test_policy_kwargs_net_arch_is_every_levels_net_arch(net_arch: Any) -> None:
    model = HRLMG(_point_env(), policy_kwargs=dict(net_arch=net_arch), buffer_size=1_000)
    assert model.net_arch == (24, 24)
    hidden = [layer.out_features for layer in model.bottom.model.actor.mu if hasattr(layer, "out_features")]
    assert hidden[:2] == [24, 24]


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(policy_kwargs=dict(net_arch=dict(pi=[8], qf=[16]))), "pi == qf"),
        (dict(policy_kwargs=dict(net_arch=[8]), net_arch=(16,)), "pass one"),
        (dict(policy_kwargs=dict(n_critics=1)), "n_critics"),
        (dict(action_noise=NormalActionNoise(np.zeros(2), 0.1 * np.ones(2))), "action_noise_std"),
    ],
)
def test_sb3_arguments_without_a_counterpart_are_refused_naming_the_setting(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        HAC(_point_env(), **kwargs)
