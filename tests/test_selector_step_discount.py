"""The selector's discount per primitive step (``selector_step_gamma``, SMDP Q-learning; beyond the paper)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sb3_hrlmg import HRLMG
from sb3_hrlmg.hierarchy.buffers import OptionOutcome, OptionReplayBuffer

SMALL = dict(
    buffer_size=5_000,
    batch_size=16,
    gradient_steps=1,
    learning_starts=50,
    net_arch=(16,),
    selector_learning_starts=1,
    selector_batch_size=4,
)


def selector_buffer(model: HRLMG) -> OptionReplayBuffer:
    buffer = model.selector.replay_buffer
    assert isinstance(buffer, OptionReplayBuffer)
    return buffer


def store_options(model: HRLMG, steps: list[int]) -> None:
    """Store one failed option per entry of ``steps`` (that many primitive steps each)."""
    obs = {key: np.asarray(space.sample()) for key, space in model.observation_space.spaces.items()}  # type: ignore[union-attr]
    obs["reached"] = np.zeros_like(obs["reached"])
    n_goals = obs["reached"].shape[0]
    for count in steps:
        outcome = OptionOutcome(0, np.zeros(n_goals, dtype=bool), -1, False, count)
        selector_buffer(model).add_option(obs, obs, outcome, terminated=False, dynamic_goal_test=True)


def test_samples_carry_the_discount_of_their_options_steps() -> None:
    model = HRLMG("PointMultiGoal-v0", seed=0, **SMALL)
    store_options(model, [3, 10, 0])
    buffer = selector_buffer(model)
    np.testing.assert_array_equal(buffer.option_steps[:3, 0], [3, 10, 0])
    # the paper's target: no discounts in the samples, the DQN's gamma per option applies
    assert buffer._get_samples(np.array([0, 1, 2])).discounts is None
    buffer.step_gamma = 0.9
    discounts = buffer._get_samples(np.array([0, 1, 2, 1])).discounts
    assert discounts is not None and tuple(discounts.shape) == (4, 1)  # as the rewards
    np.testing.assert_allclose(discounts.numpy()[:, 0], [0.9**3, 0.9**10, 1.0, 0.9**10], rtol=1e-6)


def test_an_options_steps_are_the_primitive_steps_it_took(monkeypatch: pytest.MonkeyPatch) -> None:
    model = HRLMG("PointMultiGoal-v0", seed=0, selector_step_gamma=0.99, **SMALL)
    outcomes: list[OptionOutcome] = []
    store = model._store_option

    def record(selector_obs, final_obs, outcome, terminated=None):  # type: ignore[no-untyped-def]
        outcomes.append(outcome)
        return store(selector_obs, final_obs, outcome, terminated)

    monkeypatch.setattr(model, "_store_option", record)
    model.learn(600)
    # every step belongs to one option, and learn ends the open ones when it stops
    assert len(outcomes) > 1 and all(outcome.steps >= 1 for outcome in outcomes)
    assert sum(outcome.steps for outcome in outcomes) == model.num_timesteps
    stored = selector_buffer(model).option_steps[: selector_buffer(model).size(), 0]
    np.testing.assert_array_equal(stored, [outcome.steps for outcome in outcomes])
    # the selector trained on those discounts (its buffer's discount set from the model's)
    assert selector_buffer(model).step_gamma == 0.99
    assert model.selector._n_updates > 0


def test_selector_step_gamma_is_checked_saved_and_off_by_default(tmp_path: Path) -> None:
    for bad in (0.0, 1.5, -0.1, True, "0.99"):
        with pytest.raises(ValueError, match=r"selector_step_gamma must be None or in \(0, 1\]"):
            HRLMG("PointMultiGoal-v0", selector_step_gamma=bad, **SMALL)
    assert HRLMG("PointMultiGoal-v0", **SMALL).selector_step_gamma is None
    model = HRLMG("PointMultiGoal-v0", seed=0, selector_step_gamma=0.995, **SMALL)
    model.save(tmp_path / "model.zip")
    assert HRLMG.load(tmp_path / "model.zip").selector_step_gamma == 0.995


def test_a_selector_buffer_saved_before_the_steps_were_kept_loads() -> None:
    model = HRLMG("PointMultiGoal-v0", seed=0, **SMALL)
    buffer = selector_buffer(model)
    state = dict(buffer.__dict__)
    del state["option_steps"]
    restored = OptionReplayBuffer.__new__(OptionReplayBuffer)
    restored.__setstate__(state)
    assert restored.option_steps.shape == (buffer.buffer_size, 1) and not restored.option_steps.any()
