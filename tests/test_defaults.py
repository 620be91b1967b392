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
from sb3_hrlmg.defaults import DEFAULT_TRAINING_EPISODES, ENVIRONMENT_DEFAULTS, GENERIC_DEFAULTS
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
    assert (
        HAC("AntFourRoomsMultiGoal-v0").learning_starts
        == ENVIRONMENT_DEFAULTS["HAC"]["AntFourRoomsMultiGoal-v0"]["learning_starts"]
    )


@pytest.mark.parametrize("algo", algorithm_names(hierarchical=True))
def test_zoo_configs_are_in_step_with_the_defaults(algo: str) -> None:
    entries = yaml.safe_load((CONFIGS / f"{algo}.yml").read_text())
    cls = {"hrlmg": HRLMG, "hac": HAC}[algo]
    for env_id, values in ENVIRONMENT_DEFAULTS[cls.__name__].items():
        for name, value in values.items():
            assert entries[env_id].get(name) == value, f"zoo_configs/{algo}.yml {env_id}: {name}"
