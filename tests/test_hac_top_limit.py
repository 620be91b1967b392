"""HAC's top level out of attempts in training (``limit_top_level_in_training``): the published rule, under
which a training episode ends once the top level has proposed ``horizon`` subgoals for its goal."""

from __future__ import annotations

import copy
import json
import zipfile
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecMonitor

from sb3_hrlmg import HAC
from sb3_hrlmg.hierarchy.actuator import GoalHierarchy

# H = 5 on the point task: a training episode under the limit is at most 5 x 5 primitive steps per goal
TINY: dict[str, Any] = dict(
    horizon=5, buffer_size=5_000, batch_size=32, gradient_steps=2, learning_starts=100, net_arch=(16, 16)
)


def _point(n_envs: int = 2) -> Any:
    return make_vec_env("PointMultiGoal-v0", n_envs=n_envs, env_kwargs={"n_goals": 2}, seed=0)


def test_training_episodes_end_when_the_top_levels_attempts_run_out() -> None:
    env = _point()
    model = HAC(env, seed=0, limit_top_level_in_training=True, **TINY)
    model.learn(2_000)
    assert model.actuator.training_top_limit == 5 and model.actuator.limits[-1] is None
    lengths = [episode["l"] for episode in model.ep_info_buffer]
    # far more episodes than the 400-step limit allows, none longer than the top level's 5 x 5 steps
    assert len(lengths) > 50 and max(lengths) <= 25
    # each environment's Monitor recorded every episode the loop ended, as the statistics did
    monitors = env.envs  # type: ignore[attr-defined]
    assert sum(len(monitor.get_episode_lengths()) for monitor in monitors) == model._episode_num
    # every episode got its training phase: the updates follow the episodes, not the step limit
    unlimited = HAC(_point(), seed=0, limit_top_level_in_training=False, **TINY)
    unlimited.learn(2_000)
    assert max(episode["l"] for episode in unlimited.ep_info_buffer) == 400
    assert model.level0.model._n_updates > 5 * unlimited.level0.model._n_updates


def test_the_loop_ends_exactly_the_episodes_whose_top_attempt_ran_out(monkeypatch: pytest.MonkeyPatch) -> None:
    # on every training step, the rows the loop cut are those whose top-level attempt the step ended,
    # its goal not reached: what end_attempts computes on the rows before the cut
    checked = {"cut": 0, "steps": 0}
    original_predicate = GoalHierarchy.top_attempts_run_out
    original_end = GoalHierarchy.end_attempts
    last: dict[str, Any] = {}

    def predicate(self: GoalHierarchy, rows: Any, next_states: Any, newly_reached: Any, stop: Any, *args: Any) -> Any:
        cut = original_predicate(self, rows, next_states, newly_reached, stop, *args)
        last.update(cut=cut.copy(), stop=np.asarray(stop).copy())
        return cut

    def end_attempts(
        self: GoalHierarchy, rows: Any, next_states: Any, newly_reached: Any, stop: Any, *args: Any, **kw: Any
    ) -> Any:
        if kw.get("training") and last:
            cut, before = last.pop("cut"), last.pop("stop")
            shadow = copy.deepcopy(rows)
            ended = original_end(self, shadow, next_states, newly_reached, before, *args, **kw).ended
            top_ended = ended[-1] if len(ended) == self.n_levels else np.zeros(len(cut), dtype=bool)
            goal_reached = shadow.newly_reached[np.arange(len(cut)), rows.end_goal_index]
            np.testing.assert_array_equal(cut, top_ended & ~before & ~goal_reached)
            checked["cut"] += int(cut.sum())
            checked["steps"] += 1
        return original_end(self, rows, next_states, newly_reached, stop, *args, **kw)

    monkeypatch.setattr(GoalHierarchy, "top_attempts_run_out", predicate)
    monkeypatch.setattr(GoalHierarchy, "end_attempts", end_attempts)
    model = HAC(_point(), seed=1, limit_top_level_in_training=True, **TINY)
    model.learn(1_500)
    assert checked["steps"] == 750 and checked["cut"] > 20


def test_test_episodes_keep_the_unlimited_top_level() -> None:
    model = HAC(_point(1), seed=0, limit_top_level_in_training=True, **TINY)
    env = gym.make("PointMultiGoal-v0", n_goals=2)
    obs, _ = env.reset(seed=3)
    state = model.initial_state(1)
    steps, done = 0, False
    while not done:
        batched = {key: value[None] for key, value in obs.items()}
        action, state = model.predict(batched, state=state, deterministic=True)
        obs, _, terminated, truncated, _ = env.step(action[0])
        done, steps = terminated or truncated, steps + 1
    assert steps > 25  # an untrained hierarchy's test episode runs past the training limit


def test_the_setting_is_saved_and_a_wrapped_vec_env_is_refused(tmp_path: Path) -> None:
    model = HAC(_point(1), seed=0, limit_top_level_in_training=True, **TINY)
    model.save(tmp_path / "hac.zip")
    loaded = HAC.load(tmp_path / "hac.zip", env=_point(1))
    assert loaded.limit_top_level_in_training and loaded.actuator.training_top_limit == 5
    HAC(_point(1), seed=0, limit_top_level_in_training=False, **TINY).save(tmp_path / "unlimited.zip")
    assert not HAC.load(tmp_path / "unlimited.zip", env=_point(1)).limit_top_level_in_training
    # a zip saved before the setting existed (the default is True now) loads with the unlimited top level,
    with zipfile.ZipFile(tmp_path / "hac.zip") as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    # as are the replay settings newer than it: penalties at full weight, every level's capacity the same
    for name in ("limit_top_level_in_training", "top_buffer_size", "penalty_replay_weight"):
        del data[name]
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(tmp_path / "old.zip", "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    old = HAC.load(tmp_path / "old.zip", env=_point(1))
    assert not old.limit_top_level_in_training and old.actuator.training_top_limit is None
    assert (old.top_buffer_size, old.penalty_replay_weight) == (TINY["buffer_size"], 1.0)
    wrapped = HAC(VecMonitor(_point(1)), seed=0, limit_top_level_in_training=True, **TINY)
    with pytest.raises(ValueError, match=r"limit_top_level_in_training=True.*needs a DummyVecEnv.*VecMonitor"):
        wrapped.learn(10)


def test_a_bad_value_is_named() -> None:
    with pytest.raises(ValueError, match="limit_top_level_in_training must be True or False"):
        HAC(_point(1), limit_top_level_in_training="yes")  # type: ignore[arg-type]


def test_a_cut_episode_carries_the_monitors_info_keywords() -> None:
    # the zoo's Monitor(info_keywords=("is_success",)): an episode the loop ends has them as any other does
    env = make_vec_env(
        "PointMultiGoal-v0",
        n_envs=1,
        env_kwargs={"n_goals": 2},
        seed=0,
        monitor_kwargs={"info_keywords": ("is_success",)},
    )
    model = HAC(env, seed=0, **TINY)  # the published limit is HAC's default
    model.learn(300)
    assert model.limit_top_level_in_training and len(model.ep_info_buffer) >= 10
    assert all(episode["l"] <= 25 and episode["is_success"] in (0, 1, False, True) for episode in model.ep_info_buffer)


def test_actor_processes_keep_the_limit() -> None:
    # with n_actors the episodes are collected in another process, under the same rule
    model = HAC(_point(1), seed=0, n_actors=1, **TINY)
    model.learn(600)
    lengths = [episode["l"] for episode in model.ep_info_buffer]
    assert model.num_timesteps == 600 and len(lengths) >= 20 and max(lengths) <= 25
