"""The training loop: reproducible parameters, and training on VecEnvs."""

from __future__ import annotations

import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnvWrapper, VecNormalize

from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.hierarchy.actuator import PursuitEnd
from sb3_hrlmg.hierarchy.algorithm import HierarchicalAlgorithm
from sb3_hrlmg.hierarchy.buffers import GoalSequenceBuffer

TINY = dict(buffer_size=20_000, batch_size=64, gradient_steps=2, net_arch=(32, 32))
SELECTOR = dict(selector_batch_size=16, selector_learning_starts=5, selector_gradient_steps=2, selector_net_arch=(16,))


def _train(algorithm: type[HierarchicalAlgorithm], env: Any, seed: int = 3) -> HierarchicalAlgorithm:
    kwargs: dict[str, Any] = dict(TINY, learning_starts=300)
    if algorithm is HRLMG:
        kwargs.update(SELECTOR)
    else:  # HAC's published top-level limit ends episodes itself, on a DummyVecEnv only
        kwargs.update(limit_top_level_in_training=False)
    model = algorithm(env, seed=seed, **kwargs)  # type: ignore[arg-type]
    model.learn(2_000)  # the top levels past their 250-transition warm-up
    return model


class _OpaqueVecEnv(VecEnvWrapper):
    """A VecEnv that is no ``DummyVecEnv`` to ``learn``: stepped through SB3's ``VecEnv.step``."""

    def reset(self) -> Any:
        return self.venv.reset()

    def step_wait(self) -> Any:
        return self.venv.step_wait()


def _point_envs(n_envs: int) -> DummyVecEnv:
    return DummyVecEnv([lambda: Monitor(gym.make("PointMultiGoal-v0", max_episode_steps=100)) for _ in range(n_envs)])


def _assert_same_parameters(a: HierarchicalAlgorithm, b: HierarchicalAlgorithm) -> None:
    assert (a.num_timesteps, a._episode_num) == (b.num_timesteps, b._episode_num)
    expected, actual = a.policy.state_dict(), b.policy.state_dict()
    assert expected.keys() == actual.keys()
    for key in expected:
        assert th.equal(expected[key], actual[key]), key


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
@pytest.mark.parametrize("n_envs", [1, 2])
def test_learned_parameters_are_reproducible_however_the_envs_are_stepped(
    algorithm: type[HierarchicalAlgorithm], n_envs: int
) -> None:
    """A fixed seed gives bit-for-bit the same parameters run after run, and the same whether ``learn``
    steps a ``DummyVecEnv``'s environments itself (its shortcut) or through ``VecEnv.step``.

    Both are comparisons within one process, so they hold on any CPU (no stored checksums).
    """
    direct = _train(algorithm, _point_envs(n_envs))
    assert all(level.model._n_updates > 0 for level in direct._goal_levels().values())
    if n_envs == 1:
        _assert_same_parameters(direct, _train(algorithm, _point_envs(n_envs)))
    _assert_same_parameters(direct, _train(algorithm, _OpaqueVecEnv(_point_envs(n_envs))))


# ------------------------------------------------------------------ VecEnvs
def _two_point_envs(steps: tuple[int, int] = (60, 110)) -> DummyVecEnv:
    """Two point environments with different episode lengths."""

    def maker(max_steps: int) -> Callable[[], gym.Env]:
        return lambda: Monitor(gym.make("PointMultiGoal-v0", max_episode_steps=max_steps))

    return DummyVecEnv([maker(n) for n in steps])


def _sequences(buffer: GoalSequenceBuffer) -> list[np.ndarray]:
    """The ring positions of every stored sequence, in storage order (the ring not wrapped)."""
    assert not buffer.full
    ends = np.flatnonzero(buffer.seq_end[: buffer.pos] == np.arange(buffer.pos))
    starts = np.concatenate([[0], ends[:-1] + 1])
    return [np.arange(start, end + 1) for start, end in zip(starts, ends, strict=True)]


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_vec_env_with_different_episode_lengths(algorithm: type[HierarchicalAlgorithm]) -> None:
    kwargs: dict[str, Any] = dict(TINY, learning_starts=100, horizon=5)
    if algorithm is HRLMG:
        kwargs.update(SELECTOR, option_attempts=4)
    else:  # episodes of the step limits' lengths (HAC's published top-level limit would end them earlier)
        kwargs.update(limit_top_level_in_training=False)
    model = algorithm(_two_point_envs(), seed=1, **kwargs)  # type: ignore[arg-type]
    phases: list[int] = []
    train = model.train
    model.train = lambda gradient_steps, batch_size: (  # type: ignore[method-assign]
        phases.append(model.num_timesteps),
        train(gradient_steps, batch_size),
    )[1]
    model.learn(660)
    assert model.num_timesteps == 660  # 330 steps of each environment
    # 330 steps: 5 episodes of 60 steps and 3 of 110; the cut counts as no extra episode
    assert model._episode_num == 8
    assert len(model.ep_info_buffer) == 8
    assert sorted({info["l"] for info in model.ep_info_buffer}) == [60, 110]
    bottom = model.actuator.levels[0].buffer
    assert bottom.size() == 660 and bottom.open_size() == 0  # every sequence is closed at the cut
    # one training phase per finished episode, after the step that finished it
    assert phases == sorted([120 * k for k in range(1, 6)] + [220 * k for k in range(1, 4)])
    assert all(level.model._n_updates % 2 == 0 for level in model.actuator.levels)
    assert model.actuator.levels[0].model._n_updates > 0
    # every bottom sequence is one attempt of one environment: consecutive states chain up
    for positions in _sequences(bottom):
        assert positions.size <= 5
        states = bottom.observations["observation"][positions, 0]
        next_states = bottom.next_observations["observation"][positions, 0]
        np.testing.assert_array_equal(next_states[:-1], states[1:])


def test_subgoal_tests_per_row_store_one_penalty_per_missed_test() -> None:
    """Every proposal is tested (rate 1): each row's missed subgoals give one penalty transition each."""
    model = HAC(_two_point_envs((40, 70)), seed=2, subgoal_test_rate=1.0, horizon=4, **TINY, learning_starts=10_000)  # type: ignore[arg-type]
    ends: list[PursuitEnd] = []
    model._on_option_end = lambda option_obs, final_obs, end, terminated: ends.append(end)  # type: ignore[method-assign]
    model.learn(280)
    assert {end.row for end in ends} == {0, 1}
    attempts = sum(end.child_attempts[0] for end in ends)
    misses = attempts - sum(end.child_hits[0] for end in ends)
    top = model.level1.buffer
    penalties = ~top.relabel_allowed[: top.size()]
    assert misses > 0 and int(penalties.sum()) == misses
    assert top.size() == attempts + misses
    np.testing.assert_array_equal(top.rewards[: top.size(), 0][penalties], model.actuator.subgoal_penalty)
    # a tested level tests the levels below it: no exploration noise at the bottom either
    assert model.actuator.subgoal_test_rate == 1.0


def _pinned_two_rows(dynamic_goal_test: bool) -> tuple[HRLMG, list[PursuitEnd]]:
    """Both rows pursue goal 0 at (4, 0) from (0, 0), the bottom pushing +x; row 0 has goal 1 on the way."""
    model = HRLMG(
        _two_point_envs((150, 150)),  # type: ignore[arg-type]
        seed=0,
        dynamic_goal_test=dynamic_goal_test,
        horizon=10,
        option_attempts=10,
        subgoal_testing=False,
        selector="listed",
        **TINY,
        learning_starts=10_000,
    )
    _, callback = model._setup_learn(10_000)
    goals = [np.array([[4.0, 0.0], [2.0, 0.0]]), np.array([[4.0, 0.0], [-4.0, 3.0]])]
    model.env.set_options([{"start": np.zeros(2), "goals": g} for g in goals])
    model._last_obs = model.env.reset()
    model.bottom.act_rows = lambda states, goals, explore, rng, *rest: (  # type: ignore[method-assign]
        np.tile([1.0, 0.0], (len(states), 1)),
        np.tile([1.0, 0.0], (len(states), 1)),
    )
    ends: list[PursuitEnd] = []
    original = model._on_option_end

    def record(option_obs: Any, final_obs: Any, end: PursuitEnd, terminated: bool) -> None:
        ends.append(end)
        original(option_obs, final_obs, end, terminated)

    model._on_option_end = record  # type: ignore[method-assign]
    collection = model._new_rollout_state()
    while {end.row for end in ends} != {0, 1}:
        model._collect_step(collection, callback)
    return model, ends


def test_dynamic_goal_test_relabels_per_row() -> None:
    model, ends = _pinned_two_rows(dynamic_goal_test=True)
    first = {end.row: end for end in reversed(ends)}
    # row 0 reached goal 1 on the way: its option ended there and was relabelled; row 1 went on to goal 0
    assert first[0].first_reached == 1 and first[0].relabelled_transitions > 0
    assert first[1].first_reached == 0 and first[1].relabelled_transitions == 0
    selector = model.selector.replay_buffer
    assert selector is not None
    # each row's first option, told apart by goal 1's x coordinate
    goal1_x = selector.observations["desired_goals"][: selector.size(), 0, 1, 0]  # type: ignore[index]
    row0, row1 = int(np.flatnonzero(goal1_x == 2.0)[0]), int(np.flatnonzero(goal1_x == -4.0)[0])
    assert selector.actions[row0, 0, 0] == 1 and selector.rewards[row0, 0] == 0.0  # relabelled to goal 1
    assert selector.actions[row1, 0, 0] == 0
    upper = model.upper.buffer
    n = upper.size()
    goals = upper.observations["desired_goal"][:n, 0]
    n0 = first[0].relabelled_transitions
    # row 0's option closed first (goal 1 lies before goal 0): its transitions come first, towards goal 1
    np.testing.assert_array_equal(goals[:n0], np.tile([2.0, 0.0], (n0, 1)))
    np.testing.assert_array_equal(goals[n0:], np.tile([4.0, 0.0], (n - n0, 1)))
    assert upper.rewards[n0 - 1, 0] == 0.0 and upper.dones[n0 - 1, 0] == 1.0


def test_without_dynamic_goal_test_rows_keep_their_goal() -> None:
    model, ends = _pinned_two_rows(dynamic_goal_test=False)
    assert all(end.relabelled_transitions == 0 for end in ends)
    upper = model.upper.buffer
    np.testing.assert_array_equal(upper.observations["desired_goal"][: upper.size(), 0, 0], 4.0)


def test_save_load_and_resume_with_two_envs(tmp_path: Any) -> None:
    model = HRLMG(_two_point_envs(), seed=4, **TINY, **SELECTOR, learning_starts=100, horizon=5)  # type: ignore[arg-type]
    model.learn(400)
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "buffers")
    loaded = HRLMG.load(tmp_path / "model", env=_two_point_envs())
    loaded.load_replay_buffer(tmp_path / "buffers")
    for key, tensor in model.policy.state_dict().items():
        assert th.equal(tensor, loaded.policy.state_dict()[key]), key
    obs = loaded.env.reset()
    actions_a, _ = model.predict(obs, deterministic=True)
    actions_b, state = loaded.predict(obs, deterministic=True)
    np.testing.assert_array_equal(actions_a, actions_b)
    assert actions_b.shape == (2, 2) and state.shape[0] == 2
    sizes = [buffer.size() for buffer in loaded.replay_buffer]
    updates = loaded.bottom.model._n_updates
    loaded.learn(300, reset_num_timesteps=False)
    assert loaded.num_timesteps == 700
    assert loaded.bottom.model._n_updates > updates
    assert all(buffer.size() > size for buffer, size in zip(loaded.replay_buffer, sizes, strict=True))


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_subproc_vec_env_smoke(algorithm: type[HierarchicalAlgorithm]) -> None:
    # "module:id" registers the package's environments in the worker processes too
    env = make_vec_env(
        "sb3_hrlmg:PointMultiGoal-v0", n_envs=2, vec_env_cls=SubprocVecEnv, env_kwargs={"max_episode_steps": 80}
    )
    try:
        kwargs: dict[str, Any] = dict(TINY, learning_starts=100)
        if algorithm is HRLMG:
            kwargs.update(SELECTOR)
        else:  # HAC's published top-level limit needs a DummyVecEnv
            kwargs.update(limit_top_level_in_training=False)
        model = algorithm(env, seed=0, **kwargs)  # type: ignore[arg-type]
        model.learn(320)
        assert model.num_timesteps == 320 and model._episode_num == 4  # 2 episodes of 80 steps per env
        assert model.actuator.levels[0].buffer.size() == 320
    finally:
        env.close()


def test_vec_normalize_is_refused_with_the_reason() -> None:
    env = VecNormalize(make_vec_env("PointMultiGoal-v0", n_envs=2), norm_obs_keys=["observation"])
    with pytest.raises(ValueError, match=r"VecNormalize.*raw"):
        HRLMG(env)


def test_the_maze_caps_its_updates_per_step_by_default() -> None:
    assert HRLMG("Maze2DMultiGoal-v0").max_updates_per_step == 0.1
    assert HRLMG("PointMultiGoal-v0").max_updates_per_step == math.inf


def test_max_updates_per_step_arithmetic() -> None:
    model = HRLMG("Maze2DMultiGoal-v0", seed=0, gradient_steps=40, max_updates_per_step=0.1)
    phases = []
    for steps in (25, 25, 1_000, 5):
        phases.extend(model._phases_gradient_steps([steps]))
    # 2.5 -> 2 (0.5 carried), 0.5 + 2.5 -> 3, 100 -> the 40 of gradient_steps (surplus dropped), 0.5 -> 0
    assert phases == [2, 3, 40, 0]
    uncapped = HRLMG("Maze2DMultiGoal-v0", seed=0, gradient_steps=40, max_updates_per_step=math.inf)
    assert uncapped._phases_gradient_steps([1, 1, 1]) == [40, 40, 40]


def test_max_updates_per_step_counts_each_environments_own_steps() -> None:
    env = make_vec_env("Maze2DMultiGoal-v0", n_envs=3, env_kwargs={"m": 5, "n_goals": 2}, seed=0)
    model = HRLMG(env, seed=0, gradient_steps=40, max_updates_per_step=0.1)
    # environments 0 and 2 end their episodes on the 930th step, environment 1 on the 960th
    for step in range(1, 961):
        model._count_collection_step(np.array([step == 930, step == 960, step == 930]), cut=False)
        if step == 930:
            assert model._phase_steps == [930, 930]
    assert model._phase_steps == [960]
    assert model._env_steps_since_phase.tolist() == [30, 0, 30]
    # each phase is its own episode's: min(40, 0.1 x 930) twice, then min(40, 0.1 x 960)
    assert model._phases_gradient_steps([930, 930]) == [40, 40]
    assert model._phases_gradient_steps([960]) == [40]
    # a short episode's credit is its own, with the fraction carried: 2.5 -> 2, then 0.5 + 2.5 -> 3
    assert model._phases_gradient_steps([25, 25]) == [2, 3]
    # a cut collection with no episode ended: one phase, for the longest unfinished episode
    model._count_collection_step(np.zeros(3, dtype=bool), cut=True)
    assert model._phase_steps == [31]
    assert model._env_steps_since_phase.tolist() == [0, 0, 0]


def test_episodes_that_end_together_on_n_environments_get_their_updates() -> None:
    # the environments of a maze run start together and, before any success, run to the step limit in
    # lockstep: every episode must get its min(gradient_steps, cap x length) updates
    env = make_vec_env("Maze2DMultiGoal-v0", n_envs=4, env_kwargs={"m": 5, "n_goals": 2}, seed=0)
    model = HRLMG(env, seed=0, **dict(TINY, gradient_steps=3, learning_starts=0), max_updates_per_step=0.1, **SELECTOR)
    phases: list[int] = []
    train = model.train

    def recording_train(gradient_steps: int, batch_size: int) -> None:
        phases.append(gradient_steps)
        train(gradient_steps, batch_size)

    model.train = recording_train  # type: ignore[method-assign]
    model.learn(4 * model._episode_step_limit())
    assert len(phases) == model._episode_num >= 4
    assert phases == [3] * len(phases)


def test_max_updates_per_step_caps_the_updates_of_short_episodes() -> None:
    kwargs: dict[str, Any] = dict(
        gradient_steps=40, batch_size=16, learning_starts=0, net_arch=(16,), selector_gradient_steps=10,
        selector_batch_size=4, selector_learning_starts=1, selector_net_arch=(8,),
    )  # fmt: skip

    def trained(**extra: Any) -> HRLMG:
        env = make_vec_env("Maze2DMultiGoal-v0", n_envs=2, env_kwargs={"m": 0, "n_goals": 2}, seed=0)
        model = HRLMG(env, seed=0, **kwargs, **extra)
        model.learn(2_000)
        return model

    uncapped, capped = trained(max_updates_per_step=math.inf), trained(max_updates_per_step=0.1)
    for model in (uncapped, capped):
        assert model._episode_num >= 10
    # without the cap every phase of a warm level runs gradient_steps updates
    for level in uncapped.actuator.levels:
        assert level.model._n_updates > 0 and level.model._n_updates % 40 == 0
    # with it, at most 0.1 per primitive step collected (over both environments), and the selector in step
    for level in capped.actuator.levels:
        assert 0 < level.model._n_updates <= 0.1 * capped.num_timesteps
    # the selector runs the phases' share of its 10 per phase: at most 10 / 40 of the levels' cap
    assert 0 < capped.selector._n_updates <= 0.1 * capped.num_timesteps * 10 / 40 + 1
    assert capped.selector._n_updates < uncapped.selector._n_updates


def test_hacs_penalty_rule_penalises_only_attempts_that_used_every_action() -> None:
    """``subgoal_penalty_rule="exhausted"`` (HAC's rule) skips the missed tests whose attempt the episode's end
    cut short; the acting and every other transition are those of ``"missed"``."""
    counts = {}
    for rule in ("missed", "exhausted"):
        # 42-step episodes with H = 4: ten whole attempts, then one cut after 2 actions, in each episode
        model = HAC(
            _two_point_envs((42, 42)),  # type: ignore[arg-type]
            seed=2,
            subgoal_test_rate=1.0,
            horizon=4,
            subgoal_penalty_rule=rule,
            **TINY,
            learning_starts=10_000,
        )
        ends: list[PursuitEnd] = []
        model._on_option_end = lambda option_obs, final_obs, end, terminated, ends=ends: ends.append(end)  # type: ignore[method-assign,misc]
        model.learn(420)  # 5 episodes of each environment
        top = model.level1.buffer
        attempts = sum(end.child_attempts[0] for end in ends)
        hits = sum(end.child_hits[0] for end in ends)
        counts[rule] = (attempts, hits, int((~top.relabel_allowed[: top.size()]).sum()))
    (attempts, hits, missed_penalties), (attempts_e, hits_e, exhausted_penalties) = (
        counts["missed"],
        counts["exhausted"],
    )
    assert (attempts, hits) == (attempts_e, hits_e)  # the same episodes
    assert missed_penalties == attempts - hits
    # at most one cut attempt per episode (10 episodes), and the cut ones of untrained levels miss
    assert 0 < missed_penalties - exhausted_penalties <= 10
