"""hindsight_across_subgoals: the levels below the top keep one hindsight sequence per option and draw
their hindsight goals from their next H transitions (the buffer's ``future_window``)."""

from __future__ import annotations

import copy
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from envs.core import GoalTest
from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.hierarchy.buffers import GoalSequenceBuffer
from sb3_hrlmg.hierarchy.levels import GoalLevel, LevelConfig


def _line_buffer(length: int, future_window: int | None) -> GoalSequenceBuffer:
    """One closed sequence of ``length`` transitions whose ``t``-th achieves the 1-D goal ``t``."""
    space = spaces.Box(-1e3, 1e3, shape=(1,))
    buffer = GoalSequenceBuffer(
        100,
        spaces.Dict({"observation": space, "desired_goal": space}),
        space,
        goal_test=GoalTest(np.array([0.1])),
        device="cpu",
        her_ratio=1.0,
        future_window=future_window,
    )
    for t in range(length):
        step = np.array([float(t)])
        buffer.add_transition(step, np.array([-50.0]), np.zeros(1), step, step, -1.0, False)
    buffer.end_sequence()
    return buffer


@pytest.mark.parametrize("future_window", [1, 3, None])
def test_future_goals_stay_within_the_window(future_window: int | None) -> None:
    buffer = _line_buffer(10, future_window)
    np.random.seed(0)
    data = buffer.sample(4_000)
    step = data.observations["observation"].numpy()[:, 0]  # (batch,): the transition's own index
    ahead = data.observations["desired_goal"].numpy()[:, 0] - step  # achieved this many transitions later
    assert ahead.min() == 0.0
    # the window counts the transition itself: goals at most window - 1 transitions later
    assert ahead.max() == (9.0 if future_window is None else future_window - 1)
    assert np.all(step + ahead <= 9.0)  # never past the sequence's end


@pytest.mark.parametrize("future_window", [0, -2, 2.5, True])
def test_a_bad_future_window_is_named(future_window: object) -> None:
    with pytest.raises(ValueError, match="future_window must be an integer >= 1 or None"):
        _line_buffer(2, future_window)  # type: ignore[arg-type]


def _sequence_count(buffer: GoalSequenceBuffer) -> int:
    assert not buffer.full
    return int(np.count_nonzero(buffer.seq_end[: buffer.pos] == np.arange(buffer.pos)))


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_the_bottom_levels_sequences_span_the_top_levels_attempts(algorithm: type[HRLMG] | type[HAC]) -> None:
    kwargs = dict(seed=0, learning_starts=10**9, horizon=4, goal_selection_strategy="future")

    def run(across: bool) -> tuple[GoalSequenceBuffer, GoalSequenceBuffer]:
        env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2)
        model = algorithm(env, hindsight_across_subgoals=across, **kwargs)  # type: ignore[arg-type]
        model.learn(600)
        bottom, top = model.actuator.levels[0].buffer, model.actuator.levels[-1].buffer
        return bottom, top

    bottom, top = run(across=True)
    assert bottom.future_window == 4 and top.future_window is None
    # every sequence of the bottom level closes with one of the top level's
    assert _sequence_count(bottom) == _sequence_count(top)
    plain_bottom, plain_top = run(across=False)
    assert plain_bottom.future_window is None
    assert _sequence_count(plain_bottom) > _sequence_count(plain_top)
    # the same transitions either way (the setting changes what is relabelled, not what is stored)
    assert bottom.pos == plain_bottom.pos


def test_the_window_is_the_models_after_a_save_and_load(tmp_path: Path) -> None:
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2)
    model = HRLMG(env, seed=0, learning_starts=10**9, horizon=4, hindsight_across_subgoals=True)
    model.learn(300)
    model.save(tmp_path / "model.zip")
    model.save_replay_buffer(tmp_path / "buffers.pkl")
    loaded = HRLMG.load(tmp_path / "model.zip", env=gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2))
    assert loaded.actuator_settings.hindsight_across_subgoals
    assert loaded.actuator.levels[0].buffer.future_window == 4
    # buffers saved without the setting take the loading model's window
    plain = HRLMG(gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2), seed=0, learning_starts=10**9, horizon=4)
    plain.learn(300)
    plain.save_replay_buffer(tmp_path / "plain.pkl")
    loaded.load_replay_buffer(tmp_path / "plain.pkl")
    assert loaded.actuator.levels[0].buffer.future_window == 4


def test_a_levels_attempts_are_relabelled_and_closed_through_the_level() -> None:
    # the protocol GoalHierarchy.observe and load_replay_buffer use: store, relabel_attempt, close_attempt
    space = spaces.Box(-10.0, 10.0, shape=(1,))
    level = GoalLevel(
        "bottom", space, space, GoalTest(np.array([0.1])), space, LevelConfig(buffer_size=50, net_arch=(8,)), seed=0
    )
    assert level.buffer_action_dim == 1
    for row in (0, 1):
        for t in range(3):  # row r's t-th transition achieves r + t, towards the goal 5
            achieved = np.array([float(row + t)])
            level.store(achieved, np.array([5.0]), np.zeros(1), achieved, achieved, reached=False, row=row)
    # the dynamic goal test: row 1's attempt becomes one at the goal its last transition achieved
    assert level.relabel_attempt(np.array([3.0]), row=1) == 3
    level.close_attempt(1)
    assert level.buffer.size() == 3 and level.buffer.open_size() == 3
    goals = level.buffer.observations["desired_goal"][:3, 0, 0]
    np.testing.assert_array_equal(goals, [3.0, 3.0, 3.0])
    np.testing.assert_array_equal(level.buffer.rewards[:3, 0], [-1.0, -1.0, 0.0])  # reached on its last one
    np.testing.assert_array_equal(level.buffer.dones[:3, 0], [0.0, 0.0, 1.0])
    level.close_all_attempts()
    assert level.buffer.size() == 6 and level.buffer.open_size() == 0
    np.testing.assert_array_equal(level.buffer.observations["desired_goal"][3:6, 0, 0], [5.0, 5.0, 5.0])
    level.set_hindsight_window(2)
    assert level.buffer.future_window == 2
    # a loaded buffer takes the level's window, and the attempts its run left open are closed
    loaded = copy.deepcopy(level.buffer)
    loaded.future_window = None
    achieved = np.array([1.0])
    loaded.add_transition(achieved, np.array([5.0]), np.zeros(1), achieved, achieved, -1.0, False, row=0)
    level.adopt_buffer(loaded)
    assert level.buffer is loaded and level.model.replay_buffer is loaded
    assert loaded.future_window == 2 and loaded.size() == 7 and loaded.open_size() == 0
