"""Bad arguments to the environments get an error that names the parameter and what it accepts; an
action outside the action space is clipped as before, with one warning per environment.

The input sets are kept here so that they can be run again (see tests/test_bad_input.py).
"""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import sb3_hrlmg  # noqa: F401  (registers the environments)

MUJOCO_IDS = ["PointMultiGoal-v0", "AntMultiGoal-v0", "PointFourRoomsMultiGoal-v0", "AntFourRoomsMultiGoal-v0"]

RENDER_INPUTS: list[tuple[dict[str, Any], str]] = [
    (dict(width=0), r"width \(of rendered images, in pixels\) must be an integer >= 1, got 0"),
    (dict(width=-64), r"width .* must be an integer >= 1, got -64"),
    (dict(height=0), r"height .* must be an integer >= 1, got 0"),
    (dict(width=64.0), r"width .* must be an integer >= 1, got 64.0"),
    (dict(height="64"), r"height .* must be an integer >= 1, got '64'"),
    (dict(camera_name="side"), r"camera_name must be one of this model's cameras \['top'\], got 'side'"),
    (dict(camera_id=5), r"camera_id must be an integer in \[-1, 0\] \(-1: the free camera; cameras \['top'\]\)"),
    (dict(camera_id=-2), r"camera_id must be an integer in \[-1, 0\]"),
]


@pytest.mark.parametrize("kwargs, match", RENDER_INPUTS, ids=[repr(kwargs) for kwargs, _ in RENDER_INPUTS])
@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_a_bad_render_setting_is_refused_at_construction(env_id: str, kwargs: dict[str, Any], match: str) -> None:
    # the image size and camera are the constructor's: render() would draw an empty image or abort
    with pytest.raises(ValueError, match=match):
        gym.make(env_id, render_mode="rgb_array", **kwargs)


@pytest.mark.parametrize("options", ["x", ["start"], ("start", (0.0, 0.0)), 3])
@pytest.mark.parametrize("env_id", [*MUJOCO_IDS[:2], "Maze2DMultiGoal-v0"])
def test_reset_options_that_are_no_dict_are_refused(env_id: str, options: Any) -> None:
    env = gym.make(env_id)
    with pytest.raises(ValueError, match=r"options must be None or a dict with keys among \['start', 'goals'\]"):
        env.reset(seed=0, options=options)
    env.reset(seed=0, options={})


THRESHOLDS: list[Any] = ["abc", True, [[0.5]], [0.5, 0.5, 0.5, 0.5], np.nan, -1.0, 0]


@pytest.mark.parametrize("threshold", THRESHOLDS, ids=repr)
@pytest.mark.parametrize(
    "env_id, goal_dim", [("PointMultiGoal-v0", 2), ("AntMultiGoal-v0", 3), ("Maze2DMultiGoal-v0", 2)]
)
def test_a_bad_goal_threshold_is_refused_naming_the_length(env_id: str, goal_dim: int, threshold: Any) -> None:
    message = rf"goal_threshold must be one positive finite number or {goal_dim} of them \(one per goal dimension\)"
    with pytest.raises(ValueError, match=message):
        gym.make(env_id, goal_threshold=threshold)
    wrong_length = [0.5] * (5 - goal_dim)  # 3 for a 2-D goal, 2 for the ant's 3-D one
    with pytest.raises(ValueError, match=message):
        gym.make(env_id, goal_threshold=wrong_length)
    gym.make(env_id, goal_threshold=[0.5] * goal_dim)
    gym.make(env_id, goal_threshold=np.float32(0.5))


@pytest.mark.parametrize("env_id", MUJOCO_IDS)
def test_an_action_out_of_the_space_is_clipped_as_before_and_warns_once(env_id: str) -> None:
    clipped, plain = gym.make(env_id, n_goals=1).unwrapped, gym.make(env_id, n_goals=1).unwrapped
    obs_a, _ = clipped.reset(seed=0)
    obs_b, _ = plain.reset(seed=0)
    n = clipped.action_space.shape[0]
    low, high = -np.ones(n), np.ones(n)
    outside = np.where(np.arange(n) % 2 == 0, 5.0, -np.inf).astype(np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # an action inside the bounds, on them included, warns nothing
        clipped.step(np.zeros(n, dtype=np.float32))
        clipped.step(high.astype(np.float32))
        plain.step(np.zeros(n, dtype=np.float32))
        plain.step(high.astype(np.float32))
    bounds = r"outside the action space \(low \[-1.0, .*\], high \[1.0, .*\]\) and was clipped"
    with pytest.warns(UserWarning, match=bounds):
        obs_a = clipped.step(outside)[0]
    obs_b = plain.step(np.clip(outside, low, high))[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once per environment
        for _ in range(3):
            obs_a = clipped.step(outside)[0]
            obs_b = plain.step(np.clip(outside, low, high))[0]
    for key in obs_a:  # the clipping, and so the physics, is the same as before
        np.testing.assert_array_equal(obs_a[key], obs_b[key])
    with pytest.warns(UserWarning, match="clipped"):  # another environment warns again
        plain.step(outside)
