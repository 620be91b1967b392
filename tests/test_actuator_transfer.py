"""Starting an n-goal HRL-MG from a trained model's actuator, with a fresh selector (actuator_from)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

from sb3_hrlmg import HRLMG

SMALL = dict(learning_starts=50, gradient_steps=2, batch_size=32, buffer_size=5_000)


@pytest.fixture(scope="module")
def source_path(tmp_path_factory: pytest.TempPathFactory) -> str:
    model = HRLMG(gym.make("PointMultiGoal-v0", n_goals=2), seed=0, **SMALL)
    model.learn(600)
    path = tmp_path_factory.mktemp("source") / "two_goals"
    model.save(path)
    return str(path) + ".zip"


def test_actuator_is_copied_and_selector_is_fresh(source_path: str) -> None:
    source = HRLMG.load(source_path)
    model = HRLMG(gym.make("PointMultiGoal-v0", n_goals=4), seed=1, actuator_from=source_path, **SMALL)
    for name in ("bottom", "upper"):
        mine = getattr(model, name).model.policy.state_dict()
        theirs = getattr(source, name).model.policy.state_dict()
        assert all(th.equal(mine[key], theirs[key]) for key in theirs)
        # Adam's moments come along (the upper level may not have trained yet in so few steps)
        mine_adam = getattr(model, name).model.actor.optimizer.state_dict()["state"]
        theirs_adam = getattr(source, name).model.actor.optimizer.state_dict()["state"]
        assert mine_adam.keys() == theirs_adam.keys()
        assert all(th.equal(mine_adam[k]["exp_avg"], theirs_adam[k]["exp_avg"]) for k in theirs_adam)
    assert source.bottom.model.actor.optimizer.state_dict()["state"], "the source's bottom level has trained"
    assert model.selector.action_space.n == 4
    assert model.actuator_source == source_path
    # the copied actuator acts as the source's does
    state, goal = np.zeros(4), np.array([3.0, -2.0])
    np.testing.assert_array_equal(
        model.bottom.act(state, goal, explore=False, rng=np.random.default_rng(0))[0],
        source.bottom.act(state, goal, explore=False, rng=np.random.default_rng(0))[0],
    )
    model.learn(200)  # trains on with the transferred actuator
    assert model.num_timesteps == 200


def test_incompatible_sources_are_refused(source_path: str) -> None:
    with pytest.raises(ValueError, match="goal_spec"):
        HRLMG("PointFourRoomsMultiGoal-v0", actuator_from=source_path, **SMALL)
    with pytest.raises(ValueError, match="actuator_levels"):
        HRLMG("PointMultiGoal-v0", actuator_levels=3, actuator_from=source_path, **SMALL)
    with pytest.raises(ValueError, match="horizon"):
        HRLMG("PointMultiGoal-v0", horizon=7, actuator_from=source_path, **SMALL)
    with pytest.raises(ValueError, match="networks of level"):
        HRLMG("PointMultiGoal-v0", net_arch=(32, 32), actuator_from=source_path, **SMALL)


def test_transfer_selector_copies_the_learned_selector(source_path: str) -> None:
    source = HRLMG.load(source_path)
    model = HRLMG(
        gym.make("PointMultiGoal-v0", n_goals=2), seed=1, actuator_from=source_path, transfer_selector=True, **SMALL
    )
    mine, theirs = model.selector.policy.state_dict(), source.selector.policy.state_dict()
    assert mine.keys() == theirs.keys()
    assert all(th.equal(mine[key], theirs[key]) for key in theirs)
    assert model.transfer_selector
    # the same greedy choices as the source on the same observation
    observation = gym.make("PointMultiGoal-v0", n_goals=2).reset(seed=3)[0]
    assert (
        model.predict(observation, deterministic=True)[0].tolist()
        == source.predict(observation, deterministic=True)[0].tolist()
    )
    # without it the selector is fresh: its weights differ from the source's
    fresh = HRLMG(gym.make("PointMultiGoal-v0", n_goals=2), seed=1, actuator_from=source_path, **SMALL)
    assert not all(th.equal(fresh.selector.policy.state_dict()[key], theirs[key]) for key in theirs)


def test_transfer_selector_refuses_other_goal_counts_and_rules(source_path: str) -> None:
    with pytest.raises(ValueError, match=r"same number of goals.*among 2 goals.*has 4"):
        HRLMG(gym.make("PointMultiGoal-v0", n_goals=4), actuator_from=source_path, transfer_selector=True, **SMALL)
    with pytest.raises(ValueError, match=r"selector='nearest'.*both must be 'dqn'"):
        HRLMG("PointMultiGoal-v0", selector="nearest", actuator_from=source_path, transfer_selector=True, **SMALL)
    with pytest.raises(ValueError, match="transfer_selector=True needs actuator_from"):
        HRLMG("PointMultiGoal-v0", transfer_selector=True, **SMALL)
