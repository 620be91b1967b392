"""The environment-dependent defaults: learn()'s budget, per-environment arguments, zoo configs in step."""

from __future__ import annotations

import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import pytest
import yaml
from stable_baselines3.common.callbacks import BaseCallback

from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.defaults import (
    ANT_MAZE_IDS,
    DEFAULT_TRAINING_EPISODES,
    ENVIRONMENT_DEFAULTS,
    GENERIC_DEFAULTS,
    POINT_MAZE_IDS,
    PerGoal,
    environment_defaults,
)
from sb3_hrlmg.registry import algorithm_names

CONFIGS = Path(__file__).resolve().parents[1] / "zoo_configs"


class StopAfterSteps(BaseCallback):
    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps

    def _on_step(self) -> bool:
        return self.n_calls < self.steps


@pytest.mark.parametrize(
    "env_id, n_goals, budget", [("AntMultiGoal-v0", 2, 2_000_000), ("PointMultiGoal-v0", 2, 800_000)]
)
def test_the_design_cards_line_trains_for_the_paper_protocol(env_id: str, n_goals: int, budget: int) -> None:
    # `HRLMG(env_id).learn()` as written; stopped by a callback after a few steps instead of run to the end
    model = HRLMG(gym.make(env_id, n_goals=n_goals))
    model.learn(callback=StopAfterSteps(5))
    assert model._total_timesteps == budget == DEFAULT_TRAINING_EPISODES * model._episode_step_limit()
    assert model.num_timesteps == 5


def test_environment_defaults_apply_unless_given() -> None:
    assert (
        HRLMG("AntMultiGoal-v0").learning_starts == ENVIRONMENT_DEFAULTS["HRLMG"]["AntMultiGoal-v0"]["learning_starts"]
    )
    assert HRLMG("PointMultiGoal-v0").learning_starts == GENERIC_DEFAULTS["HRLMG"]["learning_starts"]
    assert HRLMG("AntMultiGoal-v0", learning_starts=7).learning_starts == 7
    # the maze's updates are its own; HAC keeps its published ones there
    maze = {**GENERIC_DEFAULTS["HRLMG"], **ENVIRONMENT_DEFAULTS["HRLMG"]["Maze2DMultiGoal-v0"]}
    assert (HRLMG("Maze2DMultiGoal-v0").gradient_steps, HRLMG("Maze2DMultiGoal-v0").batch_size) == (
        maze["gradient_steps"],
        maze["batch_size"],
    )
    assert HRLMG("Maze2DMultiGoal-v0").batch_size < HRLMG("PointMultiGoal-v0").batch_size
    assert (HAC("Maze2DMultiGoal-v0").gradient_steps, HAC("Maze2DMultiGoal-v0").batch_size) == (40, 1024)
    assert HRLMG("Maze2DMultiGoal-v0", gradient_steps=3).gradient_steps == 3
    assert HAC(gym.make("AntFourRoomsMultiGoal-v0", n_goals=1)).learning_starts == 21_000


def test_the_robotics_mazes_defaults_cover_every_registered_maze() -> None:
    import sb3_hrlmg

    assert set(POINT_MAZE_IDS) | set(ANT_MAZE_IDS) == set(sb3_hrlmg.envs.ROBOTICS_ENV_IDS)
    ant = environment_defaults("HRLMG", ANT_MAZE_IDS[0])
    assert (ant["primitive_action_scale"], ant["deterministic_action_scale"], ant["terminate_on_fall"]) == (
        0.5,
        0.6,
        True,
    )
    # HAC stays as published: none of HRL-MG's additions on the mazes
    assert "primitive_action_scale" not in environment_defaults("HAC", ANT_MAZE_IDS[0])


def test_an_ant_maze_model_takes_the_mazes_defaults_unless_given() -> None:
    pytest.importorskip("gymnasium_robotics")
    settings = HRLMG(ANT_MAZE_IDS[0]).actuator_settings
    assert (settings.primitive_action_scale, settings.deterministic_action_scale) == (0.5, 0.6)
    assert settings.terminate_on_fall and settings.max_updates_per_step == 0.1
    given = HRLMG(ANT_MAZE_IDS[0], primitive_action_scale=1.0, terminate_on_fall=False).actuator_settings
    assert (given.primitive_action_scale, given.terminate_on_fall) == (1.0, False)
    assert HAC(ANT_MAZE_IDS[0]).actuator_settings.primitive_action_scale == 1.0
    assert HRLMG("PointMultiGoal-v0").actuator_settings.primitive_action_scale == 1.0


@pytest.mark.parametrize("algo", algorithm_names(hierarchical=True))
def test_zoo_configs_are_in_step_with_the_defaults(algo: str) -> None:
    entries = yaml.safe_load((CONFIGS / f"{algo}.yml").read_text())
    cls = {"hrlmg": HRLMG, "hac": HAC}[algo]
    for env_id, values in ENVIRONMENT_DEFAULTS[cls.__name__].items():
        for name, value in values.items():
            where = f"zoo_configs/{algo}.yml {env_id}: {name}"
            if isinstance(value, PerGoal):  # left to the class, so that it follows --env-kwargs n_goals:N
                assert name not in entries[env_id], where
            else:
                assert entries[env_id].get(name) == value, where


def test_per_goal_defaults_scale_with_the_goal_count() -> None:
    # HAC's published pre-training and memory count episodes: twice the steps for twice the goals
    one, two = (HAC(gym.make("AntMultiGoal-v0", n_goals=n)) for n in (1, 2))
    assert (one.learning_starts, one.buffer_size, one.top_buffer_size) == (12_500, 265_000, 12_500)
    assert (two.learning_starts, two.buffer_size, two.top_buffer_size) == (25_000, 530_000, 25_000)
    # a capacity given for the levels is the top level's too, unless that is given as well
    given = HAC(gym.make("AntMultiGoal-v0", n_goals=2), buffer_size=1_000)
    assert (given.buffer_size, given.top_buffer_size) == (1_000, 1_000)
    assert HAC(gym.make("AntMultiGoal-v0", n_goals=2), buffer_size=1_000, top_buffer_size=50).top_buffer_size == 50
    # without a listed memory: 500k, and the top level's is the others'
    point = HAC("PointMultiGoal-v0")
    assert (point.buffer_size, point.top_buffer_size) == (500_000, 500_000)
    assert HRLMG("AntMultiGoal-v0").top_buffer_size == HRLMG("AntMultiGoal-v0").buffer_size == 500_000
    with pytest.raises(ValueError, match="n_goals must be >= 1"):
        environment_defaults("HAC", "AntMultiGoal-v0", 0)
