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

from sb3_hrlmg import HAC, HRLMG, QLearning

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


def _maze_model() -> tuple[QLearning, dict[str, np.ndarray]]:
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2)
    obs, _ = env.reset(seed=0)
    return QLearning(env, seed=0), obs


@pytest.mark.parametrize("key", ["observation", "achieved_goal", "desired_goals", "reached"])
def test_qlearning_predict_refuses_an_observation_without_a_key(key: str) -> None:
    model, obs = _maze_model()
    del obs[key]
    with pytest.raises(ValueError, match=rf"keys \[.*\]; got one without \['{key}'\]"):
        model.predict(obs, deterministic=True)
    with pytest.raises(ValueError, match="a dict with keys"):
        model.predict(np.zeros(11), deterministic=True)  # type: ignore[arg-type]


QLEARNING_BATCHES: list[tuple[str, int]] = [("reached", 1), ("observation", 1), ("achieved_goal", 3)]


@pytest.mark.parametrize("key, rows", QLEARNING_BATCHES, ids=[f"{k}:{r}" for k, r in QLEARNING_BATCHES])
def test_qlearning_predict_refuses_entries_of_different_batch_sizes(key: str, rows: int) -> None:
    model, obs = _maze_model()
    batch = {name: np.stack([value, value]) for name, value in obs.items()}
    batch[key] = np.stack([obs[key]] * rows)
    with pytest.raises(ValueError, match=r"a batch of the same size, got shapes .*\(2, 2, 2\)"):
        model.predict(batch, deterministic=True)
    model.predict({name: np.stack([value, value]) for name, value in obs.items()}, deterministic=True)


def test_qlearning_predict_refuses_another_observation_layout() -> None:
    model, obs = _maze_model()
    three_goals = {**obs, "desired_goals": np.concatenate([obs["desired_goals"], obs["desired_goals"][:1]])}
    with pytest.raises(ValueError, match=r"'desired_goals' has shape \(3, 2\); this model's is \(2, 2\)"):
        model.predict(three_goals, deterministic=True)


BAD_SEEDS: list[Any] = ["a", 1.5, np.float64(2.0), True, -1, 2**32]


@pytest.mark.parametrize("seed", BAD_SEEDS, ids=repr)
def test_check_seed_names_seed_and_the_accepted_values(seed: Any) -> None:
    from sb3_hrlmg.hierarchy.settings import check_seed

    with pytest.raises(ValueError, match=r"HRLMG: seed must be None or an integer in \[0, 4294967295\]"):
        check_seed(seed, "HRLMG")
    with pytest.raises(ValueError, match=r"in \[0, 4294967291\]"):
        check_seed(2**32 - 4, "HRLMG", headroom=4)  # the levels' seeds (seed + 4) must stay numpy seeds
    assert check_seed(None, "HRLMG") is None
    assert type(check_seed(np.int64(3), "HRLMG")) is int  # SB3's seeding refuses numpy integers


@pytest.mark.parametrize("seed", BAD_SEEDS, ids=repr)
def test_qlearning_refuses_a_seed_that_is_no_integer(seed: Any) -> None:
    with pytest.raises(ValueError, match=r"QLearning: seed must be None or an integer in \[0, "):
        QLearning(gym.make("Maze2DMultiGoal-v0", m=0), seed=seed)
    assert QLearning(gym.make("Maze2DMultiGoal-v0", m=0), seed=np.int64(3)).seed == 3


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_a_hierarchy_refuses_a_seed_that_is_no_integer(algorithm: type) -> None:
    for seed in BAD_SEEDS:
        with pytest.raises(ValueError, match="seed must be None or an integer"):
            algorithm(_env(), seed=seed)
    assert algorithm(_env(), seed=np.int64(3)).seed == 3
