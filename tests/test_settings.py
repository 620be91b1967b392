"""The actuator settings HRL-MG and HAC share: checks, resolution, one LevelConfig rule, keywords, old zips."""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import warnings
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.envs.core import GoalSpec
from sb3_hrlmg.experiments.protocol import resolved_hyperparameters
from sb3_hrlmg.hierarchy.settings import GRID_OPTIONS, RESOLVED_FIELDS, ActuatorSettings

ROOT = Path(__file__).resolve().parents[1]
#: a zip saved before ActuatorSettings existed (flat attributes `horizon`, `gamma`, ...)
OLD_ZIP = ROOT / "models" / "hrlmg_point2.zip"
#: the update settings every environment default lists (sb3_hrlmg.defaults.GENERIC_DEFAULTS)
UPDATES = {"gradient_steps": 40, "batch_size": 1024}
TINY = dict(buffer_size=2_000, batch_size=16, gradient_steps=1, learning_starts=0, net_arch=(8,))


def point_spec() -> GoalSpec:
    return gym.make("PointMultiGoal-v0").unwrapped.goal_spec  # type: ignore[attr-defined]


def maze_spec() -> GoalSpec:
    return gym.make("Maze2DMultiGoal-v0", m=0).unwrapped.goal_spec  # type: ignore[attr-defined]


# ------------------------------------------------------------------------------------------- the object
def test_settings_are_frozen_and_the_model_attributes_read_only() -> None:
    settings = ActuatorSettings(horizon=7)
    with pytest.raises(dataclasses.FrozenInstanceError):
        settings.horizon = 8  # type: ignore[misc]
    model = HRLMG("PointMultiGoal-v0", actuator_settings=settings, **TINY)
    assert model.horizon == 7
    with pytest.raises(AttributeError, match=r"horizon is one of the model's frozen actuator settings.*load\(\)"):
        model.horizon = 8


#: one bad value per field that has a range, and the range the message names
BAD_VALUES = [
    ("horizon", 0, "integer >= 1"),
    ("learning_rate", -1e-3, "finite number >= 0"),
    ("buffer_size", 0, "integer >= 1"),
    ("batch_size", 2.5, "integer >= 1"),
    ("gradient_steps", -1, ">= 0"),
    ("max_updates_per_step", 0.0, r"a number > 0 \(math.inf: no cap\)"),
    ("learning_starts", -1, ">= 0"),
    ("gamma", 1.5, r"in \[0, 1\]"),
    ("primitive_action_scale", 0.0, r"a number in \(0, 1\]"),
    ("redraw_without_progress", "yes", "None, True or False"),
    ("terminate_on_fall", 1, "None, True or False"),
    ("deterministic_action_scale", 1.2, r"a number in \(0, 1\]"),
    ("tau", -0.1, r"in \[0, 1\]"),
    ("level_algorithm", "sac", "'ddpg' or 'td3'"),
    ("net_arch", [16, 0], "integer >= 1"),
    ("random_action_prob", -0.1, r"in \[0, 1\]"),
    ("action_noise_std", 1.5, r"in \[0, 1\]"),
    ("subgoal_test_rate", 1.5, r"in \[0, 1\]"),
    ("subgoal_penalty", 1.0, r"<= 0, or None"),
    ("critic_bound", 0.0, r"> 0, or None"),
    ("critic_bound_mode", "tanh", "'target' or 'sigmoid'"),
    ("discrete_subgoals", "yes", "None, True or False"),
    ("one_hot_cells", 1, "None, True or False"),
    ("reachable_subgoals", 1, "None, True or False"),
    ("propose_reachable_goal", "yes", "None, True or False"),
    ("avoid_repeated_subgoals", 2, "None, True or False"),
    ("free_space_subgoals", "yes", "None, True or False"),
    ("middle_horizon", 0, "integer >= 1"),
    ("null_subgoal_redraws", -1, "integer >= 0"),
    ("null_subgoal_redraw_noise", "uniform", "one of"),
    ("subgoal_penalty_rule", "always", "one of"),
    ("her_ratio", 1.1, r"in \[0, 1\]"),
    ("goal_selection_strategy", "random", r"one of \['future', 'final', 'episode', 'hac'\]"),
    ("penalty_replay_weight", 0.0, r"a number in \(0, 1\]"),
    ("top_buffer_size", 0, "integer >= 1"),
    ("torch_num_threads", 0, "integer >= 1, or None"),
    ("hindsight_across_subgoals", "yes", "True or False"),
    ("action_l2", -1.0, "a finite number >= 0"),
    ("subgoal_search", 1.5, "integer >= 0"),
]


@pytest.mark.parametrize(("name", "value", "accepted"), BAD_VALUES, ids=[case[0] for case in BAD_VALUES])
def test_a_bad_value_is_refused_naming_the_field_and_its_range(name: str, value: Any, accepted: str) -> None:
    with pytest.raises(ValueError, match=rf"^{name}\b.*{accepted}"):
        ActuatorSettings(**{name: value})


def test_every_field_but_the_switches_has_a_range_check() -> None:
    switches = {"subgoal_testing", "hindsight_action", "bounded_critic"}
    checked = {case[0] for case in BAD_VALUES}
    assert checked | switches == {item.name for item in dataclasses.fields(ActuatorSettings)}


def test_reachable_subgoals_need_discrete_subgoals() -> None:
    with pytest.raises(ValueError, match="reachable_subgoals=True needs discrete_subgoals"):
        ActuatorSettings(discrete_subgoals=False, reachable_subgoals=True)


def test_net_arch_is_kept_as_a_tuple() -> None:
    assert ActuatorSettings(net_arch=[32, 32]).net_arch == (32, 32)


# ------------------------------------------------------------------------------------------- resolution
@pytest.mark.parametrize(
    ("steps_per_goal", "depth", "horizon"),
    [(500, 2, 23), (500, 3, 8), (512, 3, 8), (700, 2, 27), (200, 2, 15), (3, 2, 2)],
)
def test_the_default_horizon_follows_hac(steps_per_goal: float, depth: int, horizon: int) -> None:
    resolved = ActuatorSettings().resolve(point_spec(), steps_per_goal, depth, {**UPDATES, "learning_starts": 0})
    assert resolved.horizon == horizon
    assert resolved.horizon == max(2, math.ceil(steps_per_goal ** (1 / depth) - 1e-9))


def test_resolution_fills_every_none_and_keeps_given_values() -> None:
    resolved = ActuatorSettings().resolve(point_spec(), 200, 2, {**UPDATES, "learning_starts": 5_000})
    assert resolved.is_resolved and not ActuatorSettings().is_resolved
    assert all(getattr(resolved, name) is not None for name in RESOLVED_FIELDS)
    assert (resolved.horizon, resolved.learning_starts) == (15, 5_000)
    assert resolved.subgoal_penalty == -15.0 and resolved.critic_bound == 15.0
    given = ActuatorSettings(horizon=10, learning_starts=7, subgoal_penalty=-3.0, critic_bound=4.0)
    kept = given.resolve(point_spec(), 200, 2, {**UPDATES, "learning_starts": 5_000})
    assert (kept.horizon, kept.learning_starts, kept.subgoal_penalty, kept.critic_bound) == (10, 7, -3.0, 4.0)
    # resolved settings resolve to themselves, also without an environment
    assert resolved.resolve(point_spec(), None, 2) == resolved


def test_the_grid_options_follow_the_subgoal_cells() -> None:
    point = ActuatorSettings().resolve(point_spec(), 200, 2, {**UPDATES, "learning_starts": 0})
    assert (point.discrete_subgoals, point.one_hot_cells, point.reachable_subgoals) == (False, False, False)
    maze = ActuatorSettings().resolve(maze_spec(), 50, 2, {**UPDATES, "learning_starts": 0})
    assert (maze.discrete_subgoals, maze.one_hot_cells, maze.reachable_subgoals) == (True, True, True)
    assert maze.propose_reachable_goal is True and point.propose_reachable_goal is False
    assert maze.avoid_repeated_subgoals is True and point.avoid_repeated_subgoals is False
    continuous = ActuatorSettings(discrete_subgoals=False).resolve(
        maze_spec(), 50, 2, {**UPDATES, "learning_starts": 0}
    )
    assert continuous.reachable_subgoals is False and continuous.one_hot_cells is True
    for name in GRID_OPTIONS:
        with pytest.raises(ValueError, match=rf"{name}=True needs an environment whose goal_spec lists subgoal_cells"):
            ActuatorSettings(**{name: True}).resolve(point_spec(), 200, 2, {**UPDATES, "learning_starts": 0})


def test_what_cannot_be_resolved_says_what_to_give() -> None:
    with pytest.raises(ValueError, match="give an environment or a horizon"):
        ActuatorSettings().resolve(point_spec(), None, 2, {**UPDATES, "learning_starts": 0})
    with pytest.raises(ValueError, match="learning_starts=None"):
        ActuatorSettings(horizon=5).resolve(point_spec(), None, 2, UPDATES)
    with pytest.raises(ValueError, match="batch_size=None"):
        ActuatorSettings(horizon=5).resolve(point_spec(), None, 2)
    with pytest.raises(ValueError, match="not resolved"):
        ActuatorSettings().level_config("ddpg")


def test_the_middle_horizon_sets_the_middle_levels_limit_and_needs_three_levels(tmp_path: Path) -> None:
    model = HRLMG("PointMultiGoal-v0", actuator_levels=3, horizon=23, middle_horizon=5, seed=0)
    # bottom, middle, then the top's attempts per option (option_attempts: the horizon)
    assert model.actuator.limits == [23, 5, 23]
    # the shared penalty and critic bound follow the longest H
    assert (model.actuator_settings.critic_bound, model.actuator_settings.subgoal_penalty) == (23.0, -23.0)
    longer = HRLMG("PointMultiGoal-v0", actuator_levels=3, horizon=5, middle_horizon=12, seed=0)
    assert longer.actuator.limits == [5, 12, 5] and longer.actuator_settings.critic_bound == 12.0
    assert HAC("PointMultiGoal-v0", n_levels=3, horizon=10, middle_horizon=4).actuator.limits == [10, 4, None]
    model.save(tmp_path / "model.zip")
    assert HRLMG.load(tmp_path / "model.zip").actuator.limits == [23, 5, 23]
    with pytest.raises(ValueError, match=r"middle_horizon .* needs three goal levels"):
        HRLMG("PointMultiGoal-v0", middle_horizon=5)


def test_redraw_without_progress_without_redraws_is_refused() -> None:
    # the rule marks proposals to draw again; with no redraws it would silently change nothing
    with pytest.raises(ValueError, match="redraw_without_progress=True needs null_subgoal_redraws >= 1"):
        HAC("AntMultiGoal-v0", redraw_without_progress=True)
    with pytest.raises(ValueError, match="null_subgoal_redraws=0"):
        HRLMG("PointMultiGoal-v0", redraw_without_progress=True, null_subgoal_redraws=0)
    assert HAC("AntMultiGoal-v0", redraw_without_progress=True, null_subgoal_redraws=1).actuator.redraw_without_progress


def test_the_model_attributes_read_the_resolved_settings() -> None:
    model = HRLMG("PointMultiGoal-v0", _init_setup_model=False)
    assert model.actuator_settings.is_resolved
    assert model.subgoal_penalty == -float(model.horizon) and model.critic_bound == float(model.horizon)
    assert model.learning_starts == 5_000 and model.discrete_subgoals is False
    assert (model.gradient_steps, model.batch_size) == (40, 1024)
    assert model.net_arch == (64, 64, 64) and model.learning_rate == 1e-3


# ------------------------------------------------------------------------------------- one rule for both
def test_hrlmg_and_hac_build_the_same_levels_from_the_same_settings() -> None:
    # null_subgoal_redraws and max_updates_per_step given: their defaults differ between the two
    # (HRL-MG 10 redraws and, on the maze, 0.1 updates per step; the HAC baseline 0 and no cap)
    given = {**TINY, "horizon": 6, "gamma": 0.9, "tau": 0.5, "net_arch": (8, 8), "critic_bound": 4.0}
    given["null_subgoal_redraws"] = 2
    given["max_updates_per_step"] = 0.5
    settings = ActuatorSettings(**given)  # type: ignore[arg-type]
    for env_id in ("PointMultiGoal-v0", "Maze2DMultiGoal-v0"):
        env_kwargs = {"m": 0} if env_id.startswith("Maze") else {}
        hrlmg = HRLMG(gym.make(env_id, **env_kwargs), actuator_settings=settings)
        hac = HAC(gym.make(env_id, **env_kwargs), actuator_settings=settings)
        assert hrlmg.actuator_settings == hac.actuator_settings
        assert hrlmg.bottom.config == hac.level0.config  # type: ignore[attr-defined]
        assert hrlmg.upper.config == hac.level1.config  # type: ignore[attr-defined]
        assert hrlmg.actuator.limits[:-1] == hac.actuator.limits[:-1] == [6]
        assert hrlmg.actuator.subgoal_penalty == hac.actuator.subgoal_penalty == -6.0


def test_keywords_and_the_settings_object_combine() -> None:
    model = HAC("PointMultiGoal-v0", n_levels=3, actuator_settings=ActuatorSettings(horizon=7), tau=0.5, **TINY)
    assert (model.horizon, model.tau, model.batch_size) == (7, 0.5, 16)
    # an argument left at HAC's own default (tau 1.0, not the settings' 0.05) keeps the object's field, with a
    # warning that names the settings' own defaults where HAC's published ones differ
    with pytest.warns(UserWarning, match=r"own defaults \(HRL-MG's\) for .*tau=0.05.*HAC.default_settings"):
        assert HAC("PointMultiGoal-v0", actuator_settings=ActuatorSettings(horizon=7), **TINY).tau == 0.05
    published = dataclasses.replace(HAC.default_settings(), horizon=7)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hac = HAC("PointMultiGoal-v0", actuator_settings=published, **TINY)
        assert (hac.horizon, hac.tau, hac.her_ratio, hac.limit_top_level_in_training) == (7, 1.0, 0.6667, True)
        # the settings' defaults given as keywords too: meant, no warning
        keywords = dict(tau=0.05, her_ratio=0.8, goal_selection_strategy="future", penalty_replay_weight=1.0)
        keywords.update(subgoal_penalty_rule="missed")
        HAC("PointMultiGoal-v0", actuator_settings=ActuatorSettings(horizon=7), **TINY, **keywords)
    assert model.actuator.limits == [7, 7, None]


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_an_unknown_keyword_is_refused_naming_it(algorithm: type) -> None:
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'horizn'"):
        algorithm("PointMultiGoal-v0", horizn=10)


def test_hac_refuses_hrlmg_only_arguments() -> None:
    with pytest.raises(TypeError, match=r"unexpected keyword argument 'selector_gamma'"):
        HAC("PointMultiGoal-v0", selector_gamma=0.5)


#: HAC's published defaults where they differ from the settings' (its signature's; the Ant memory per goal)
HAC_PUBLISHED = {
    "tau": 1.0,
    "subgoal_penalty_rule": "exhausted",
    "her_ratio": 0.6667,
    "goal_selection_strategy": "hac",
    "penalty_replay_weight": 0.3333,
    "buffer_size": None,
}


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_the_signature_lists_every_setting_and_the_record_holds_them(algorithm: type) -> None:
    parameters = inspect.signature(algorithm).parameters
    published = HAC_PUBLISHED if algorithm is HAC else {}
    for item in dataclasses.fields(ActuatorSettings):
        assert parameters[item.name].kind is inspect.Parameter.KEYWORD_ONLY
        assert parameters[item.name].default == published.get(item.name, item.default), item.name
    assert "seed" in parameters and not any(p.kind is p.VAR_KEYWORD for p in parameters.values())
    record = resolved_hyperparameters(algorithm("PointMultiGoal-v0", _init_setup_model=False))
    assert record["horizon"] == 15 and record["subgoal_penalty"] == -15.0 and record["net_arch"] == [64, 64, 64]
    assert {item.name for item in dataclasses.fields(ActuatorSettings)} <= set(record)


# ------------------------------------------------------------------------------------------- persistence
def test_a_model_saved_before_the_settings_object_loads() -> None:
    with zipfile.ZipFile(OLD_ZIP) as archive:
        data = json.loads(archive.read("data"))
    assert "horizon" in data and "actuator_settings" not in data  # the old, flat layout
    model = HRLMG.load(OLD_ZIP)
    assert model.actuator_settings.is_resolved
    assert model.horizon == data["horizon"] and model.gamma == data["gamma"]
    assert model.subgoal_penalty == -float(data["horizon"])  # saved as None: resolved as before
    assert "horizon" not in vars(model)  # read into the settings
    # load keyword overrides take effect
    changed = HRLMG.load(OLD_ZIP, subgoal_test_rate=0.1, selector="nearest", reachable_subgoals=False)
    assert changed.actuator.subgoal_test_rate == 0.1 and changed.selector_rule == "nearest"


def test_save_keeps_the_flat_layout_and_load_restores_the_settings(tmp_path: Path) -> None:
    model = HAC("PointMultiGoal-v0", horizon=9, subgoal_penalty=-2.0, **TINY)
    model.save(tmp_path / "model")
    with zipfile.ZipFile(tmp_path / "model.zip") as archive:
        data = json.loads(archive.read("data"))
    assert data["horizon"] == 9 and data["subgoal_penalty"] == -2.0 and "actuator_settings" not in data
    assert "horizon" not in vars(model)  # the entries were only lent to the save
    loaded = HAC.load(tmp_path / "model")
    assert loaded.actuator_settings == model.actuator_settings
    assert HAC.load(tmp_path / "model", gamma=0.5).level0.config.gamma == 0.5  # type: ignore[attr-defined]
