"""HAC baseline: smoke runs with 2 and 3 levels, listed-order end goals, persistence."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import sb3_hrlmg
from sb3_hrlmg import HAC

TINY = dict(buffer_size=5_000, batch_size=32, gradient_steps=2, learning_starts=50, net_arch=(16, 16))


def make_hac(env_id: str = "PointMultiGoal-v0", n_levels: int = 2, seed: int = 0, **kwargs: object) -> HAC:
    return HAC(gym.make(env_id, max_episode_steps=150), n_levels=n_levels, seed=seed, **{**TINY, **kwargs})  # type: ignore[arg-type]


@pytest.mark.parametrize("n_levels", [2, 3])
@pytest.mark.parametrize("env_id", sorted(sb3_hrlmg.ENV_ENTRY_POINTS))
def test_learn_smoke(env_id: str, n_levels: int) -> None:
    model = make_hac(env_id, n_levels)
    model.learn(200)
    assert model.num_timesteps == 200
    sizes = [level.buffer.size() for level in model._goal_levels().values()]
    assert sizes[0] == 200 and all(size > 0 for size in sizes)
    action, state = model.predict(model.env.reset(), deterministic=True)
    assert model.env.action_space.contains(action[0])
    assert state.shape == model.initial_state(1).shape


def _propose_far(states: np.ndarray, *rest: object, **keywords: object) -> tuple[np.ndarray, np.ndarray]:
    """A pinned subgoal proposal, (5, 5): far from the point the prediction tests use."""
    return np.tile([5.0, 5.0], (len(states), 1)), np.tile([0.4, 0.4], (len(states), 1))


def test_prediction_pursues_every_subgoal_for_up_to_h_actions_on_three_levels() -> None:
    """A point that does not move reaches no subgoal: each of the middle level's H subgoals is kept for
    H primitive actions, the last one too, before the top level proposes again (the training rule)."""
    model = make_hac(n_levels=3, horizon=3)
    model.level1.act_rows = model.level2.act_rows = _propose_far  # type: ignore[method-assign]
    obs, _ = gym.make("PointMultiGoal-v0").reset(seed=0, options={"start": np.zeros(2)})
    batch = {key: value[None] for key, value in obs.items()}
    state, taken = None, []
    for call in range(11):
        _, state = model.predict(batch, state=state, episode_start=np.array([call == 0]), deterministic=True)
        taken.append(tuple(int(n) for n in state[0, 1:4]))  # actions taken by level 0, 1, 2
    expected = [(bottom, middle, 1) for middle in (1, 2, 3) for bottom in (1, 2, 3)] + [(1, 1, 2), (2, 1, 2)]
    assert taken == expected


def test_default_horizon_follows_hac() -> None:
    two = HAC("AntMultiGoal-v0", n_levels=2, _init_setup_model=False)
    three = HAC("AntMultiGoal-v0", n_levels=3, _init_setup_model=False)
    assert two.horizon == 23  # HAC's value for the Ant reacher, 500 steps per goal
    assert three.horizon == 8


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="n_levels"):
        HAC("PointMultiGoal-v0", n_levels=4)
    with pytest.raises(ValueError, match="critic_bound_mode"):
        HAC("PointMultiGoal-v0", critic_bound_mode="tanh")


def test_end_goal_is_the_first_unreached_in_listed_order() -> None:
    model = make_hac()
    env = gym.make("PointMultiGoal-v0")
    obs, _ = env.reset(seed=0)
    batch = {key: value[None] for key, value in obs.items()}
    _, state = model.predict(batch, episode_start=np.array([True]), deterministic=True)
    assert state[0, 0] == 0
    batch["reached"] = np.array([[1, 0]], dtype=np.int8)
    _, state = model.predict(batch, state=state, episode_start=np.array([False]), deterministic=True)
    assert state[0, 0] == 1


def test_save_load_and_resume(tmp_path) -> None:
    model = make_hac(n_levels=3)
    model.learn(400)
    model.save(tmp_path / "hac")
    model.save_replay_buffer(tmp_path / "buffers")
    loaded = HAC.load(tmp_path / "hac")
    assert loaded.n_levels == 3
    for key, tensor in model.policy.state_dict().items():
        assert th.equal(tensor, loaded.policy.state_dict()[key]), key
    obs = gym.make("PointMultiGoal-v0").reset(seed=1)[0]
    batch = {key: value[None] for key, value in obs.items()}
    action_a, _ = model.predict(batch, deterministic=True)
    action_b, _ = loaded.predict(batch, deterministic=True)
    np.testing.assert_allclose(action_a, action_b)

    resumed = HAC.load(tmp_path / "hac", env=gym.make("PointMultiGoal-v0", max_episode_steps=150))
    resumed.load_replay_buffer(tmp_path / "buffers")
    updates = resumed.level0.model._n_updates
    assert updates == model.level0.model._n_updates
    resumed.learn(300, reset_num_timesteps=False)
    assert resumed.num_timesteps == model.num_timesteps + 300
    assert resumed.level0.model._n_updates > updates
