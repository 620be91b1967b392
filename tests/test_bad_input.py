"""Bad arguments get an error that names the parameter and what it accepts, before anything trains.

The input sets are kept here so that they can be run again: every value was once accepted silently
or failed later with a message that did not say what was wrong.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from sb3_hrlmg import HAC, HRLMG

SETTINGS_INPUTS: list[tuple[str, Any]] = [
    # integers: NaN, infinities, fractions, strings and booleans are no count of steps
    *[("learning_starts", value) for value in (math.nan, math.inf, 1.5, "5000", -1)],
    *[("gradient_steps", value) for value in (math.nan, math.inf, 1.5, "40")],
    *[("horizon", value) for value in (True, 2.5, 0)],
    ("batch_size", 64.0),
    # booleans: a string is not a switch
    *[(name, value) for name in ("subgoal_testing", "bounded_critic", "hindsight_action") for value in ("no", 1)],
    # numbers in [0, 1]
    *[(name, value) for name in ("gamma", "subgoal_test_rate", "tau") for value in ("0.9", math.nan, True, 1.5)],
    # hidden layers
    # (an empty list is a network without hidden layers, as in SB3: tests/test_user_surface.py)
    *[("net_arch", value) for value in (64, "64", [64, 0])],
]

HRLMG_INPUTS: list[tuple[str, Any]] = [
    *[("option_attempts", value) for value in (math.nan, 1.5, 0)],
    *[("selector_gradient_steps", value) for value in (math.nan, math.inf, 1.5, -1)],
    *[("selector_learning_starts", value) for value in (math.nan, 2.5)],
    *[("dynamic_goal_test", value) for value in ("no", 0)],
    *[("selector_exploration_fraction", value) for value in (0, 0.0, -0.1, "0.3")],
    *[("selector_gamma", value) for value in ("0.9", math.nan)],
    *[("selector_net_arch", value) for value in (64, [16, -1])],
]


def _env() -> gym.Env:
    return gym.make("PointMultiGoal-v0", n_goals=2)


@pytest.mark.parametrize("name, value", SETTINGS_INPUTS, ids=[f"{n}={v!r}" for n, v in SETTINGS_INPUTS])
@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_a_bad_setting_is_refused_naming_it(algorithm: type, name: str, value: Any) -> None:
    with pytest.raises(ValueError, match=name):
        algorithm(_env(), **{name: value})


@pytest.mark.parametrize("name, value", HRLMG_INPUTS, ids=[f"{n}={v!r}" for n, v in HRLMG_INPUTS])
def test_a_bad_selector_argument_is_refused_naming_it(name: str, value: Any) -> None:
    with pytest.raises(ValueError, match=name):
        HRLMG(_env(), **{name: value})


@pytest.mark.parametrize("value", [0, -1, 2.5, "100"])
def test_stats_window_size(value: Any) -> None:
    with pytest.raises(ValueError, match="stats_window_size"):
        HAC(_env(), stats_window_size=value)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        # 0 trains nothing, as in SB3 (tests/test_user_surface.py)
        *[(dict(total_timesteps=value), "total_timesteps") for value in (-5, math.nan, 1.5, math.inf, "100")],
        (dict(total_timesteps=100, log_interval=-1), "log_interval"),
        (dict(total_timesteps=100, log_interval=2.5), "log_interval"),
    ],
)
def test_learn_refuses_a_bad_budget_before_training(kwargs: dict, name: str) -> None:
    model = HAC(_env(), buffer_size=1_000, net_arch=(8,))
    with pytest.raises(ValueError, match=name):
        model.learn(**kwargs)
    assert model.num_timesteps == 0


def test_load_refuses_a_keyword_the_constructor_does_not_take(tmp_path: Any) -> None:
    model = HAC(_env(), buffer_size=1_000, net_arch=(8,))
    model.save(tmp_path / "hac")
    with pytest.raises(TypeError, match="bogus_setting"):
        HAC.load(tmp_path / "hac", bogus_setting=1)
    assert HAC.load(tmp_path / "hac", horizon=7, seed=3).horizon == 7  # settings and SB3's arguments pass


def _published_point() -> tuple[HRLMG, dict[str, np.ndarray]]:
    model = HRLMG.load(Path(__file__).resolve().parents[1] / "models" / "hrlmg_point2.zip")
    obs, _ = _env().reset(seed=0)
    return model, obs


PREDICT_INPUTS: list[tuple[str, Any, str]] = [
    ("observation", math.nan, "NaN"),
    ("desired_goals", math.inf, "NaN or infinite"),
    ("reached", 2, "0 or 1"),
    ("observation", "drop", "keys"),
    ("achieved_goal", "drop", "keys"),
    ("observation", "extra column", "numbers"),
    ("desired_goals", "extra column", "numbers"),
    ("desired_goals", "extra goal", "one goal per entry"),
    ("reached", "extra goal", "one goal per entry"),
]


@pytest.mark.parametrize("key, change, match", PREDICT_INPUTS, ids=[f"{k}:{c}" for k, c, _ in PREDICT_INPUTS])
def test_predict_refuses_an_observation_that_is_not_the_models(key: str, change: Any, match: str) -> None:
    model, obs = _published_point()
    obs = {name: np.array(value, dtype=np.float64) for name, value in obs.items()}
    if change == "drop":
        del obs[key]
    elif change == "extra column":
        obs[key] = np.concatenate([obs[key], np.zeros((*obs[key].shape[:-1], 1))], axis=-1)
    elif change == "extra goal":
        obs[key] = np.concatenate([obs[key], obs[key][:1]], axis=0)
    else:
        obs[key] = np.full_like(obs[key], change)
    with pytest.raises(ValueError, match=match):
        model.predict(obs, deterministic=True)


def test_predict_refuses_another_goal_count_for_a_learned_selector_only() -> None:
    model, _ = _published_point()
    three_goals, _ = gym.make("PointMultiGoal-v0", n_goals=3).reset(seed=0)
    with pytest.raises(ValueError, match="among 2 goals"):
        model.predict(three_goals)
    with pytest.raises(ValueError, match="keys"):
        model.predict(np.zeros(4))  # type: ignore[arg-type]
    rule = HRLMG.load(Path(__file__).resolve().parents[1] / "models" / "hrlmg_point2.zip", selector="nearest")
    rule.predict(three_goals, deterministic=True)  # a rule takes any number of goals
