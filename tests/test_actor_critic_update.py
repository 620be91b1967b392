"""The continuous levels' batched update is SB3's ``TD3.train`` (DDPG included), bit for bit."""

from __future__ import annotations

import copy

import gymnasium as gym
import pytest
import torch as th
from samples import concatenate_samples

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HRLMG
from sb3_hrlmg.hierarchy import levels
from sb3_hrlmg.hierarchy.fast.actor_critic import supports_actor_critic_updates


def _state(level: levels.GoalLevel) -> dict[str, object]:
    policy = level.model.policy
    return copy.deepcopy(
        {
            "policy": policy.state_dict(),
            "actor_optimizer": policy.actor.optimizer.state_dict(),
            "critic_optimizer": policy.critic.optimizer.state_dict(),
            "n_updates": level.model._n_updates,
        }
    )


def _restore(level: levels.GoalLevel, state: dict[str, object]) -> None:
    policy = level.model.policy
    policy.load_state_dict(state["policy"])
    policy.actor.optimizer.load_state_dict(state["actor_optimizer"])
    policy.critic.optimizer.load_state_dict(state["critic_optimizer"])
    level.model._n_updates = state["n_updates"]


def _assert_same(actual: object, expected: object, where: str = "") -> None:
    if isinstance(expected, dict):
        assert isinstance(actual, dict) and actual.keys() == expected.keys(), where
        for key in expected:
            _assert_same(actual[key], expected[key], f"{where}.{key}")
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), where
        for index, (mine, theirs) in enumerate(zip(actual, expected, strict=True)):
            _assert_same(mine, theirs, f"{where}[{index}]")
    elif isinstance(expected, th.Tensor):
        th.testing.assert_close(actual, expected, rtol=0.0, atol=0.0, msg=where)
    else:
        assert actual == expected, where


@pytest.mark.parametrize(
    ("level_algorithm", "critic_bound_mode"), [("ddpg", "target"), ("ddpg", "sigmoid"), ("td3", "target")]
)
@pytest.mark.parametrize("level_name", ["bottom", "upper"])
def test_the_continuous_levels_update_is_sb3s_td3_update(
    level_name: str, level_algorithm: str, critic_bound_mode: str
) -> None:
    # the same minibatches through TD3.train and through the level's batched update, in two phases
    # (Adam's lazy initialisation, then its moments; TD3's delayed actor across the phases): the same
    # parameters, target networks, optimizer states and update counts, bit for bit
    env = gym.make("PointMultiGoal-v0", n_goals=2, max_episode_steps=100)
    model = HRLMG(
        env,
        seed=0,
        learning_starts=10**9,
        buffer_size=5_000,
        level_algorithm=level_algorithm,
        critic_bound_mode=critic_bound_mode,
    )
    model.learn(600)
    level = getattr(model, level_name)
    assert supports_actor_critic_updates(level.model)
    steps, batch_size = 3, 32
    phases = [[level.buffer.sample(batch_size) for _ in range(steps)] for _ in range(2)]
    start = _state(level)

    queue = [batch for phase in phases for batch in phase]
    level.buffer.sample = lambda size, env=None: queue.pop(0)  # type: ignore[method-assign]
    th.manual_seed(1)  # TD3's target policy noise
    for _ in phases:
        level.model.train(gradient_steps=steps, batch_size=batch_size)
    expected = _state(level)

    _restore(level, start)
    phase_queue = list(phases)
    level.buffer.sample = lambda size, env=None: concatenate_samples(phase_queue.pop(0))  # type: ignore[method-assign]
    th.manual_seed(1)
    for _ in phases:
        level._train_actor_critic(steps, batch_size)
    assert not queue and not phase_queue
    _assert_same(_state(level), expected)


def test_a_level_with_a_learned_features_extractor_takes_td3s_own_update(monkeypatch: pytest.MonkeyPatch) -> None:
    # features computed once per phase would not see the extractor's gradient: SB3's train instead
    env = gym.make("PointMultiGoal-v0", n_goals=2, max_episode_steps=100)
    model = HRLMG(env, seed=0, learning_starts=10**9, buffer_size=5_000)
    model.learn(300)
    level = model.bottom
    extractor = level.model.policy.actor.features_extractor
    extractor.register_parameter("scale", th.nn.Parameter(th.ones(1)))
    assert not supports_actor_critic_updates(level.model)
    calls: list[int] = []
    monkeypatch.setattr(level.model, "train", lambda gradient_steps, batch_size: calls.append(gradient_steps))
    level._train_actor_critic(2, 16)
    assert calls == [2]


def test_action_l2_shrinks_the_bottom_levels_actions_and_leaves_the_upper_levels_loss() -> None:
    # the same minibatches with and without the penalty: with a heavy one the bottom level's actor
    # proposes smaller actions than without it; the upper level (subgoal positions) takes no penalty
    env = gym.make("PointMultiGoal-v0", n_goals=2, max_episode_steps=100)
    model = HRLMG(env, seed=0, learning_starts=10**9, buffer_size=5_000, action_l2=50.0)
    assert model.bottom.config.action_l2 == 50.0 and model.upper.config.action_l2 == 0.0
    model.learn(600)
    level = model.bottom
    steps, batch_size = 20, 64
    batches = [level.buffer.sample(batch_size) for _ in range(steps)]
    observations = concatenate_samples(batches).observations
    start = _state(level)

    def mean_square_action_after(weight: float) -> float:
        _restore(level, start)
        level.config.action_l2 = weight
        level.buffer.sample = lambda size, env=None: concatenate_samples(batches)  # type: ignore[method-assign]
        level._train_actor_critic(steps, batch_size)
        with th.no_grad():
            actions = level.model.policy.actor(observations)  # (steps * batch_size, action_dim), in [-1, 1]
        return float(actions.pow(2).mean())

    assert mean_square_action_after(50.0) < 0.5 * mean_square_action_after(0.0)


def test_action_l2_on_a_discrete_bottom_level_is_refused() -> None:
    with pytest.raises(ValueError, match=r"action_l2 > 0 .*discrete actions"):
        HRLMG(gym.make("Maze2DMultiGoal-v0", m=0, layout="room"), action_l2=1.0)
