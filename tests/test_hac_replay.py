"""HAC's replay mix as options: the "episode" and "hac" hindsight strategies, penalties sampled at a
weight, and a smaller top-level memory (``top_buffer_size``)."""

from __future__ import annotations

import pickle

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

from envs.core import GoalTest
from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.hierarchy.buffers import GoalSequenceBuffer, sequence_starts


def _buffer(size: int = 100, **kwargs: object) -> GoalSequenceBuffer:
    space = spaces.Box(-1e4, 1e4, shape=(1,))
    return GoalSequenceBuffer(
        size,
        spaces.Dict({"observation": space, "desired_goal": space}),
        space,
        goal_test=GoalTest(np.array([0.1])),
        device="cpu",
        her_ratio=1.0,
        **kwargs,  # type: ignore[arg-type]
    )


def _add_sequence(buffer: GoalSequenceBuffer, first: int, length: int, penalty_at: int | None = None) -> None:
    """A sequence whose ``t``-th transition is at state ``first + t`` and achieves the goal ``first + t``."""
    for t in range(length):
        step = np.array([float(first + t)])
        penalty = t == penalty_at
        buffer.add_transition(step, np.array([-50.0]), np.zeros(1), step, step, -1.0, penalty, relabel=not penalty)
    buffer.end_sequence()


def _relabelled(buffer: GoalSequenceBuffer, n: int = 20_000) -> tuple[np.ndarray, np.ndarray]:
    """The states and hindsight goals of ``n`` samples (every relabel-able one relabelled)."""
    np.random.seed(0)
    data = buffer.sample(n)
    return data.observations["observation"].numpy()[:, 0], data.observations["desired_goal"].numpy()[:, 0]


def test_episode_goals_come_from_the_whole_sequence_and_only_from_it() -> None:
    buffer = _buffer(goal_selection_strategy="episode")
    _add_sequence(buffer, 0, 10)
    _add_sequence(buffer, 100, 5)
    states, goals = _relabelled(buffer)
    first = states < 100
    # every goal of the own sequence, earlier ones included, none of the other
    assert set(np.unique(goals[first])) == set(map(float, range(10)))
    assert set(np.unique(goals[~first])) == set(map(float, range(100, 105)))
    assert (goals[first] < states[first]).any()
    # uniform over the sequence: each of the first sequence's 10 goals about a tenth of its samples
    shares = np.bincount(goals[first].astype(np.int64), minlength=10) / first.sum()
    np.testing.assert_allclose(shares, 0.1, atol=0.015)


def test_hac_goals_are_half_the_final_one_and_half_drawn_from_the_sequence() -> None:
    buffer = _buffer(goal_selection_strategy="hac")
    _add_sequence(buffer, 0, 10)
    _, goals = _relabelled(buffer)
    shares = np.bincount(goals.astype(np.int64), minlength=10) / goals.size
    # the final goal: a half, plus its tenth of the uniform half
    assert shares[9] == pytest.approx(0.5 + 0.05, abs=0.015)
    np.testing.assert_allclose(shares[:9], 0.05, atol=0.01)


def test_the_window_bounds_episode_goals_on_both_sides() -> None:
    buffer = _buffer(goal_selection_strategy="episode", future_window=3)
    _add_sequence(buffer, 0, 10)
    states, goals = _relabelled(buffer)
    assert np.abs(goals - states).max() == 2.0


def test_a_full_ring_never_relabels_with_an_overwritten_goal() -> None:
    buffer = _buffer(size=10, goal_selection_strategy="episode")
    _add_sequence(buffer, 0, 8)  # positions 0..7
    _add_sequence(buffer, 100, 5)  # positions 8, 9, 0, 1, 2: the first sequence keeps 3..7
    assert buffer.full and buffer.pos == 3
    states, goals = _relabelled(buffer)
    old = states < 100
    assert set(np.unique(goals[old])) == {3.0, 4.0, 5.0, 6.0, 7.0}
    assert set(np.unique(goals[~old])) == set(map(float, range(100, 105)))


def test_penalties_are_sampled_at_their_weight() -> None:
    shares = {}
    for weight in (1.0, 1.0 / 3.0):
        buffer = _buffer(penalty_weight=weight)
        for first in range(0, 100, 10):
            _add_sequence(buffer, first, 10, penalty_at=9)  # a tenth of the transitions are penalties
        np.random.seed(1)
        data = buffer.sample(30_000)
        states = data.observations["observation"].numpy()[:, 0].astype(np.int64)
        shares[weight] = float(np.mean(states % 10 == 9))
        # a penalty keeps its reward and goal: it is never relabelled
        penalties = states % 10 == 9
        assert np.all(data.rewards.numpy()[penalties, 0] == -1.0)
        assert np.all(data.observations["desired_goal"].numpy()[penalties, 0] == -50.0)
    assert shares[1.0] == pytest.approx(0.1, abs=0.01)
    # weight w on a share p: w p / (w p + 1 - p)
    assert shares[1.0 / 3.0] == pytest.approx((0.1 / 3) / (0.1 / 3 + 0.9), abs=0.006)


def test_weight_one_draws_the_same_rows_as_before() -> None:
    # the default draws one uniform batch of positions, as the buffer did before the weight existed
    buffer = _buffer()
    _add_sequence(buffer, 0, 10, penalty_at=9)
    np.random.seed(3)
    expected = np.random.randint(0, 10, size=64)
    np.random.seed(3)
    states = buffer.sample(64).observations["observation"].numpy()[:, 0]
    np.testing.assert_array_equal(states, expected.astype(np.float32))


@pytest.mark.parametrize("bad", [0.0, 1.5, -1.0, True])
def test_a_bad_penalty_weight_is_named(bad: object) -> None:
    with pytest.raises(ValueError, match=r"penalty_weight must be a number in \(0, 1\]"):
        _buffer(penalty_weight=bad)


def test_sequence_starts_rebuild_what_the_buffer_kept() -> None:
    rng = np.random.default_rng(0)
    buffer = _buffer(size=50)
    first = 0
    while not buffer.full or buffer.pos < 20:
        length = int(rng.integers(1, 9))
        _add_sequence(buffer, first, length)
        first += length
    kept = buffer.seq_start.copy()
    rebuilt = sequence_starts(buffer.seq_end, wraps=True)
    # the oldest sequence lost its start to the newest: its rebuilt start is the oldest position left
    oldest = buffer.seq_end == buffer.seq_end[buffer.pos]
    np.testing.assert_array_equal(rebuilt[~oldest], kept[~oldest])
    assert np.all(rebuilt[oldest] == buffer.pos)
    # a buffer pickled before the starts were kept gets them back on loading
    state = buffer.__dict__.copy()
    del state["seq_start"], state["penalty_weight"]
    old = GoalSequenceBuffer.__new__(GoalSequenceBuffer)
    old.__setstate__(pickle.loads(pickle.dumps(state)))
    np.testing.assert_array_equal(old.seq_start, rebuilt)
    assert old.penalty_weight == 1.0


def test_an_unfilled_ring_starts_its_first_sequence_at_zero() -> None:
    np.testing.assert_array_equal(sequence_starts(np.array([0, 2, 2, 0, 0]), wraps=False), [0, 1, 1, 3, 3])


@pytest.mark.parametrize("algorithm", [HAC, HRLMG])
def test_the_settings_reach_the_levels(algorithm: type[HAC] | type[HRLMG]) -> None:
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2)
    model = algorithm(  # type: ignore[operator]
        env,
        seed=0,
        buffer_size=3_000,
        top_buffer_size=500,
        her_ratio=2 / 3,
        goal_selection_strategy="hac",
        penalty_replay_weight=1 / 3,
        learning_starts=200,
    )
    levels = model.actuator.levels
    assert [level.buffer.buffer_size for level in levels] == [3_000] * (len(levels) - 1) + [500]
    assert all(level.buffer.penalty_weight == pytest.approx(1 / 3) for level in levels)
    assert all(level.buffer.goal_selection_strategy.value == "hac" for level in levels)
    model.learn(1_500)  # trains with them
    assert levels[-1].buffer.size() > 0


def test_hindsight_across_subgoals_needs_the_future_strategy() -> None:
    with pytest.raises(ValueError, match=r"hindsight_across_subgoals=True .* needs goal_selection_strategy=.future."):
        HAC(
            gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2),
            hindsight_across_subgoals=True,
            goal_selection_strategy="hac",
        )
