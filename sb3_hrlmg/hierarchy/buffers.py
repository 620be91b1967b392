"""Replay buffers of the hierarchy, on SB3's ``DictReplayBuffer``.

* :class:`GoalSequenceBuffer` is the buffer of one goal-conditioned level: it stores transitions in
  *sequences* (one bottom-level attempt at a subgoal, or one option of the upper level), relabels
  goals in hindsight when sampling (HER, a "future", "final", "episode" or "hac" strategy within the
  sequence, see :class:`GoalSelectionStrategy`) and can
  relabel the open sequence in place, which is how the dynamic goal test rewrites an option's upper
  level transitions to the goal that was actually reached.
* :class:`OptionReplayBuffer` is the selector's buffer: one transition per option, with the selector's
  reward (paper Eq. 2) and the dynamic goal test's relabelling of the chosen goal computed from the
  option's outcome.

Both sample with vectorised numpy indexing: no per-sample Python loop.
"""

from __future__ import annotations

from enum import Enum
from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import DictReplayBuffer
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from sb3_hrlmg.envs.core import GoalTest, goal_reward


class GoalSelectionStrategy(str, Enum):
    """Which achieved goal replaces the desired goal of a relabelled transition."""

    #: an achieved goal of the same transition or a later one of its sequence
    FUTURE = "future"
    #: the achieved goal at the end of the sequence
    FINAL = "final"
    #: an achieved goal of any transition of the sequence, earlier ones included (SB3's "episode")
    EPISODE = "episode"
    #: HAC's two hindsight copies of every transition, half each: the sequence's final achieved goal,
    #: and that of a transition drawn uniformly from the whole sequence
    HAC = "hac"


class OptionOutcome(NamedTuple):
    """What one option of the selector produced.

    :param chosen: the goal index the selector chose.
    :param newly_reached: goals reached during the option, shape ``(n_goals,)`` bool.
    :param first_reached: the first goal reached during the option (-1 if none).
    :param mission_done: whether every goal is reached at the end of the option.
    :param steps: the primitive steps the option took.
    """

    chosen: int
    newly_reached: np.ndarray
    first_reached: int
    mission_done: bool
    steps: int = 0


class StagedTransition(NamedTuple):
    """A transition of an open sequence, held until :meth:`GoalSequenceBuffer.end_sequence`.

    :param state: the state it acted in, ``(state_dim,)``.
    :param goal: its desired goal, ``(goal_dim,)``.
    :param action: its action in the buffer's units, ``(action_dim,)``.
    :param next_state: the state it reached.
    :param next_achieved: the goal ``next_state`` achieves, in the buffer's dtype.
    :param reward: its reward.
    :param done: no bootstrap from ``next_state``.
    :param relabel: whether hindsight may rewrite its goal and reward (False: a subgoal-test penalty).
    """

    state: np.ndarray
    goal: np.ndarray
    action: np.ndarray
    next_state: np.ndarray
    next_achieved: np.ndarray
    reward: float
    done: bool
    relabel: bool


class SequenceRows(NamedTuple):
    """A closed sequence as arrays, ``n`` transitions each, in the order they were stored.

    What :meth:`GoalSequenceBuffer.end_sequence` writes into the ring, or hands to the buffer's
    ``sequence_sink`` in an actor process (:mod:`sb3_hrlmg.hierarchy.asynchronous`), whose learner
    writes it with :meth:`GoalSequenceBuffer.write_rows`.

    :param states: ``(n, state_dim)``.
    :param goals: ``(n, goal_dim)``: the desired goals.
    :param actions: ``(n, ...)``: the actions in the buffer's units.
    :param next_states: ``(n, state_dim)``.
    :param next_achieved: ``(n, goal_dim)``: the goals the next states achieve.
    :param rewards: ``(n,)``.
    :param dones: ``(n,)`` float: 1 where no bootstrap follows.
    :param relabel: ``(n,)`` bool: whether hindsight may rewrite the transition.
    """

    states: np.ndarray
    goals: np.ndarray
    actions: np.ndarray
    next_states: np.ndarray
    next_achieved: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    relabel: np.ndarray

    def __len__(self) -> int:  # type: ignore[override]
        return int(self.rewards.shape[0])


class GoalSequenceBuffer(DictReplayBuffer):
    """Hindsight replay buffer of one goal-conditioned level.

    Observations are dicts ``{"observation": state, "desired_goal": goal}``; each stored transition
    also keeps the goal its next state achieved (``next_achieved``), which is what hindsight goals
    are drawn from and what rewards are recomputed with (``goal_test.reward``: 0 if reached, else
    -1; a reached goal ends the bootstrap, ``done = 1``).

    Transitions form sequences (one attempt of one environment). Several environments (rows)
    write at once, each with its own open sequence: :meth:`add_transition` holds a transition in
    the open sequence of its ``row`` (a small per-row staging list, not yet in the ring), and
    :meth:`end_sequence` (``row``) closes that sequence by writing it into the ring *contiguously*.
    Every sequence in the ring is therefore closed and contiguous whatever the interleaving of the
    rows, and the ring arithmetic below needs no per-row pointer. Worked example, ring of size 10,
    ``pos = 8``: row 0 stages A1, A2 and row 1 stages B1 (in the order A1, B1, A2); row 1 closes
    first: B1 goes to position 8 (``seq_end[8] = 8``); then row 0 closes: A1, A2 go to positions
    9, 0 (``seq_end = 0`` for both), ``pos = 1`` and the ring is full. The later transitions of
    position 9 number ``(seq_end - pos) % size = (0 - 9) % 10 = 1`` (position 0), exactly as for
    one environment; B1 at 8 has ``(8 - 8) % 10 = 0``.

    An open transition is not sampled before its sequence closes (the old single-environment buffer
    sampled it relabelled with its own achieved goal only; training there happens when every
    sequence is closed, so with one environment both store and sample the same). :meth:`size`
    counts the ring only.

    Transitions stored with ``relabel=False`` (subgoal-test penalties) keep their goal, reward and
    ``done`` when sampled.

    :param buffer_size: maximum number of transitions.
    :param observation_space: the level's ``Dict`` observation space.
    :param action_space: the level's action space.
    :param goal_test: the goal test of the level's goal space.
    :param device: torch device of sampled tensors.
    :param n_envs: must be 1: SB3's environment axis of the arrays; the hierarchy's environments
        are rows of the open sequences (``row`` arguments), not this axis.
    :param her_ratio: share of sampled transitions that get a hindsight goal, in [0, 1]
        (SB3's ``n_sampled_goal=k`` corresponds to ``k / (k + 1)``).
    :param goal_selection_strategy: "future", "final", "episode" or "hac" (:class:`GoalSelectionStrategy`).
    :param future_window: hindsight goals are achieved at most this many transitions from the
        relabelled one, counting the transition itself (later ones; "episode" and "hac" earlier ones
        too); ``None``: anywhere in its sequence (SB3's strategies). With sequences longer than a
        level's attempts (a hierarchy's ``hindsight_across_subgoals``) it keeps the relabelled goals
        within the level's reach.
    :param penalty_weight: how often a transition stored with ``relabel=False`` (a penalty) is sampled,
        relative to any other, in (0, 1]. HAC stores every other transition three times (its original
        goal and two hindsight goals, the "hac" strategy with ``her_ratio`` 2/3) and a penalty once, so
        1/3 replays HAC's mix; 1 samples every stored transition alike.
    :param optimize_memory_usage: unsupported, must be False.
    :param handle_timeout_termination: unused; time limits never set ``done`` here.
    """

    #: where closed sequences go instead of the ring (an actor process's list; ``None``: the ring)
    sequence_sink: list[SequenceRows] | None = None

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        goal_test: GoalTest | None = None,
        device: th.device | str = "auto",
        n_envs: int = 1,
        her_ratio: float = 0.8,
        goal_selection_strategy: GoalSelectionStrategy | str = "future",
        future_window: int | None = None,
        penalty_weight: float = 1.0,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = False,
    ) -> None:
        if goal_test is None:
            raise ValueError("GoalSequenceBuffer needs the level's goal_test (from the environment's goal_spec)")
        if n_envs != 1:
            raise ValueError(f"GoalSequenceBuffer supports n_envs=1 only, got {n_envs}")
        if not 0.0 <= her_ratio <= 1.0:
            raise ValueError(f"her_ratio must be in [0, 1], got {her_ratio}")
        window_ok = future_window is None or (
            isinstance(future_window, int | np.integer) and not isinstance(future_window, bool) and future_window >= 1
        )
        if not window_ok:
            raise ValueError(f"future_window must be an integer >= 1 or None, got {future_window!r}")
        if isinstance(penalty_weight, bool) or not 0.0 < penalty_weight <= 1.0:
            raise ValueError(f"penalty_weight must be a number in (0, 1], got {penalty_weight!r}")
        if optimize_memory_usage:
            raise ValueError("GoalSequenceBuffer does not support optimize_memory_usage=True")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=1)
        self.goal_test = goal_test
        self.her_ratio = float(her_ratio)
        self.goal_selection_strategy = GoalSelectionStrategy(goal_selection_strategy)
        self.future_window = None if future_window is None else int(future_window)
        self.penalty_weight = float(penalty_weight)
        goal_dim = int(np.prod(observation_space["desired_goal"].shape or (1,)))
        self.next_achieved = np.zeros((self.buffer_size, goal_dim), dtype=np.float32)
        self.seq_end = np.zeros(self.buffer_size, dtype=np.int64)
        self.seq_start = np.zeros(self.buffer_size, dtype=np.int64)
        self.relabel_allowed = np.zeros(self.buffer_size, dtype=bool)
        #: the open sequence of every row (environment), oldest transition first
        self._open: dict[int, list[StagedTransition]] = {}

    def __setstate__(self, state: dict[str, Any]) -> None:
        # a buffer pickled before rows existed kept its one open sequence in the ring
        # (positions _seq_start.. of length _seq_len): close it there with the old arithmetic
        open_start, open_len = state.pop("_seq_start", None), state.pop("_seq_len", 0)
        self.__dict__.update(state)
        self.__dict__.setdefault("future_window", None)  # pickled before the window existed
        self.__dict__.setdefault("penalty_weight", 1.0)
        if "_open" not in state:
            self._open = {}
            if open_start is not None and open_len > 0:
                indices = (open_start + np.arange(open_len)) % self.buffer_size
                self.seq_end[indices] = indices[-1]
        if "seq_start" not in state:
            self.seq_start = sequence_starts(self.seq_end, wraps=bool(self.full))

    def add_transition(
        self,
        state: np.ndarray,
        goal: np.ndarray,
        action: np.ndarray,
        next_state: np.ndarray,
        next_achieved: np.ndarray,
        reward: float,
        done: bool,
        relabel: bool = True,
        row: int = 0,
    ) -> None:
        """Add one transition to the open sequence of ``row``; ``action`` is in the policy's scaled units."""
        # next_achieved in the ring's dtype now: relabel_open_sequence tests goals against it, as
        # it did when open transitions were written into the ring at once
        transition = StagedTransition(
            np.array(state),
            np.array(goal),
            np.array(action),
            np.array(next_state),
            np.asarray(next_achieved, dtype=self.next_achieved.dtype).copy(),
            float(reward),
            bool(done),
            bool(relabel),
        )
        self._open.setdefault(row, []).append(transition)

    def add(self, *args: Any, **kwargs: Any) -> None:  # type: ignore[override]
        raise TypeError("GoalSequenceBuffer is filled by the hierarchy: use add_transition() and end_sequence()")

    def open_size(self, row: int | None = None) -> int:
        """Transitions held in the open sequence of ``row`` (``None``: of every row)."""
        if row is None:
            return sum(len(sequence) for sequence in self._open.values())
        return len(self._open.get(row, ()))

    def end_sequence(self, row: int | None = None) -> None:
        """Close the open sequence of ``row`` (``None``: of every row, in row order).

        Its transitions are written to the ring contiguously and may now be sampled and relabelled
        with later goals of the sequence.
        """
        rows = sorted(self._open) if row is None else [row]
        for key in rows:
            sequence = self._open.pop(key, [])
            if sequence:
                self._write_sequence(sequence)

    def _write_sequence(self, sequence: list[StagedTransition]) -> None:
        sequence = sequence[-self.buffer_size :]  # a sequence longer than the ring keeps its end
        # in the ring's dtypes (what assigning into the ring casts to): an actor's packets stay small
        state_dtype = self.observations["observation"].dtype
        rows = SequenceRows(
            np.stack([t.state for t in sequence]).astype(state_dtype, copy=False),
            np.stack([t.goal for t in sequence]).astype(self.observations["desired_goal"].dtype, copy=False),
            np.stack([t.action for t in sequence]).astype(self.actions.dtype, copy=False),
            np.stack([t.next_state for t in sequence]).astype(state_dtype, copy=False),
            np.stack([t.next_achieved for t in sequence]),
            np.array([t.reward for t in sequence], dtype=self.rewards.dtype),
            np.array([float(t.done) for t in sequence], dtype=self.dones.dtype),
            np.array([t.relabel for t in sequence], dtype=bool),
        )
        if self.sequence_sink is not None:
            self.sequence_sink.append(rows)
        else:
            self.write_rows(rows)

    def write_rows(self, rows: SequenceRows) -> None:
        """Write one closed sequence into the ring contiguously (an actor's, in asynchronous training)."""
        if len(rows) > self.buffer_size:  # a sequence longer than the ring keeps its end
            rows = SequenceRows(*(column[-self.buffer_size :] for column in rows))
        n = len(rows)
        indices = (self.pos + np.arange(n)) % self.buffer_size  # (n,)
        self.observations["observation"][indices, 0] = rows.states
        self.observations["desired_goal"][indices, 0] = rows.goals
        self.next_observations["observation"][indices, 0] = rows.next_states
        self.next_observations["desired_goal"][indices, 0] = rows.goals
        self.actions[indices, 0] = rows.actions.reshape(n, *self.actions.shape[2:])
        self.rewards[indices, 0] = rows.rewards
        self.dones[indices, 0] = rows.dones
        self.next_achieved[indices] = rows.next_achieved
        self.seq_end[indices] = indices[-1]
        self.seq_start[indices] = indices[0]
        self.relabel_allowed[indices] = rows.relabel
        if self.pos + n >= self.buffer_size:
            self.full = True
        self.pos = int((self.pos + n) % self.buffer_size)

    def relabel_open_sequence(self, goal: np.ndarray, row: int = 0) -> int:
        """Rewrite the desired goal of every transition of the open sequence of ``row``; return how many.

        Rewards and ``done`` of relabel-able transitions are recomputed with the goal test; penalty
        transitions (``relabel=False``) keep their reward. This is the dynamic goal test's relabelling
        of an option's upper-level transitions.
        """
        sequence = self._open.get(row, [])
        if not sequence:
            return 0
        goal = np.array(goal)
        hits = self.goal_test(np.stack([t.next_achieved for t in sequence]), goal)  # (n,)
        rewards = goal_reward(hits)  # (n,)
        self._open[row] = [
            t._replace(goal=goal, reward=float(reward), done=bool(hit)) if t.relabel else t._replace(goal=goal)
            for t, hit, reward in zip(sequence, hits, rewards, strict=True)
        ]
        return len(sequence)

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> DictReplayBufferSamples:  # type: ignore[override]
        """``batch_size`` transitions, a share ``her_ratio`` of them with hindsight goals (within
        ``future_window`` transitions where that is set), penalties drawn at ``penalty_weight``."""
        upper = self.buffer_size if self.full else self.pos
        if upper == 0:
            raise ValueError("cannot sample from an empty GoalSequenceBuffer")
        indices = self._sample_indices(batch_size, upper)
        goals = self.observations["desired_goal"][indices, 0].copy()  # (batch, goal_dim)
        rewards = self.rewards[indices, 0].copy()  # (batch,)
        dones = self.dones[indices, 0].copy()  # (batch,)

        relabel = (np.random.random(batch_size) < self.her_ratio) & self.relabel_allowed[indices]
        if relabel.any():
            rows = indices[relabel]
            new_goals = self.next_achieved[self._hindsight_indices(rows)]  # (n_relabel, goal_dim)
            hit = self.goal_test(self.next_achieved[rows], new_goals)
            goals[relabel] = new_goals
            rewards[relabel] = goal_reward(hit)
            dones[relabel] = hit.astype(np.float32)

        observations = {
            "observation": self.to_torch(self.observations["observation"][indices, 0]),
            "desired_goal": self.to_torch(goals),
        }
        next_observations = {
            "observation": self.to_torch(self.next_observations["observation"][indices, 0]),
            "desired_goal": observations["desired_goal"],
        }
        return DictReplayBufferSamples(
            observations=observations,
            actions=self.to_torch(self.actions[indices, 0]),
            next_observations=next_observations,
            dones=self.to_torch(dones.reshape(-1, 1)),
            rewards=self.to_torch(rewards.reshape(-1, 1)),
        )

    def _sample_indices(self, batch_size: int, upper: int) -> np.ndarray:
        """``batch_size`` ring positions below ``upper``, uniform, except that a penalty transition
        (``relabel=False``) is kept with probability ``penalty_weight`` and redrawn otherwise (a
        rejection draw: the kept ones are uniform over the others and the weighted penalties)."""
        indices = np.random.randint(0, upper, size=batch_size)  # (batch,)
        if self.penalty_weight == 1.0:
            return indices
        drawn = np.arange(batch_size)  # the positions of ``indices`` drawn last, to be tested
        while drawn.size:
            penalties = ~self.relabel_allowed[indices[drawn]]  # (n_drawn,)
            drawn = drawn[penalties & (np.random.random(drawn.size) >= self.penalty_weight)]  # the rejected
            indices[drawn] = np.random.randint(0, upper, size=drawn.size)
        return indices

    def _hindsight_indices(self, rows: np.ndarray) -> np.ndarray:
        """The ring positions whose achieved goals relabel the transitions at ``rows`` ``(n,)``, by the
        strategy, within ``future_window`` transitions where that is set: ``(n,)``."""
        size = self.buffer_size
        # later transitions of the same sequence, counted through the ring
        later = (self.seq_end[rows] - rows) % size  # (n,)
        if self.future_window is not None:
            later = np.minimum(later, self.future_window - 1)
        strategy = self.goal_selection_strategy
        if strategy is GoalSelectionStrategy.FUTURE:
            return (rows + (np.random.random(rows.size) * (later + 1)).astype(np.int64)) % size
        if strategy is GoalSelectionStrategy.FINAL:
            return (rows + later) % size
        # earlier transitions of the same sequence still in the ring: a full ring has overwritten
        # the start of its oldest sequence, whose transitions from ``pos`` on are left
        earlier = (rows - self.seq_start[rows]) % size  # (n,)
        if self.full:
            earlier = np.minimum(earlier, (rows - self.pos) % size)
        if self.future_window is not None:
            earlier = np.minimum(earlier, self.future_window - 1)
        offsets = (np.random.random(rows.size) * (earlier + later + 1)).astype(np.int64) - earlier  # (n,)
        if strategy is GoalSelectionStrategy.HAC:
            offsets = np.where(np.random.random(rows.size) < 0.5, later, offsets)
        return (rows + offsets) % size


def sequence_starts(seq_end: np.ndarray, wraps: bool) -> np.ndarray:
    """The first ring position of each position's sequence, ``(size,)``, from the sequences' last
    positions ``seq_end`` ``(size,)``: a sequence is one run of equal ``seq_end`` (its transitions are
    written contiguously, each sequence ending at its own position), through the end of the ring to
    its start only where the ring has been filled (``wraps``). For buffers pickled before the starts
    were kept; positions never written get their run's start too."""
    size = seq_end.size
    positions = np.arange(size)
    first = seq_end != np.roll(seq_end, 1)  # (size,): a run begins here
    if not wraps:
        first[0] = True
    if not first.any():
        return np.full(size, (int(seq_end[0]) + 1) % size, dtype=np.int64)
    # the latest run start at or before each position, through the ring (before the first start: the last one)
    latest = np.maximum.accumulate(np.where(first, positions, -1))
    last_start = int(np.flatnonzero(first)[-1])
    return np.where(latest < 0, last_start, latest).astype(np.int64)


class OptionRow(NamedTuple):
    """One option's transition as the selector's buffer stores it.

    :param obs: the unbatched selector observation the option began from.
    :param next_obs: the one it ended on.
    :param action: the goal index stored (the chosen one, or the one reached under the dynamic goal test).
    :param reward: the selector's reward (paper Eq. 2) for ``action``.
    :param terminated: no bootstrap from ``next_obs``.
    :param steps: the option's primitive steps.
    """

    obs: dict[str, np.ndarray]
    next_obs: dict[str, np.ndarray]
    action: int
    reward: float
    terminated: bool
    steps: int


def selector_reward(outcome: OptionOutcome, action: int) -> float:
    """Paper Eq. 2: +1 when the mission is accomplished, 0 when the goal ``action`` was reached, else -1."""
    if outcome.mission_done:
        return 1.0
    return 0.0 if outcome.newly_reached[action] else -1.0


class OptionReplayBuffer(DictReplayBuffer):
    """The selector's replay buffer: one transition per option.

    :meth:`add_option` derives the stored action and reward from the option's outcome. With the
    dynamic goal test on, an option that reached another unreached goal instead of the chosen one is
    stored as if that goal had been chosen (the paper's relabelling of the selector transition), with
    the reward recomputed; with it off, the chosen goal and its reward are kept.

    Each transition also keeps the option's primitive steps. With :attr:`step_gamma` set (HRL-MG's
    ``selector_step_gamma``), samples carry the discount ``step_gamma ** steps`` of their option, which
    SB3's DQN uses instead of its ``gamma`` (SMDP Q-learning); ``None``: the DQN's ``gamma`` per option,
    the paper's target.
    """

    #: the per-step discount of the samples' options (``None``: the DQN's ``gamma`` per option)
    step_gamma: float | None = None
    #: where stored options go instead of the buffer (an actor process's list; ``None``: the buffer)
    option_sink: list[OptionRow] | None = None

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.option_steps = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)

    def __setstate__(self, state: dict[str, Any]) -> None:
        # a buffer saved before the steps were kept: its options count as 0 steps (discount 1 under
        # step_gamma, which such models were not trained with)
        self.__dict__.update(state)
        if "option_steps" not in state:
            self.option_steps = np.zeros((self.buffer_size, self.n_envs), dtype=np.float32)

    def add_option(
        self,
        obs: dict[str, np.ndarray],
        next_obs: dict[str, np.ndarray],
        outcome: OptionOutcome,
        terminated: bool,
        dynamic_goal_test: bool,
    ) -> tuple[int, bool]:
        """Store the option's transition; return the stored action and whether it was relabelled.

        ``obs`` and ``next_obs`` hold single (unbatched) selector observations.
        """
        action = outcome.chosen
        relabelled = False
        if dynamic_goal_test and not outcome.newly_reached[action] and outcome.first_reached >= 0:
            action = outcome.first_reached
            relabelled = True
        row = OptionRow(obs, next_obs, action, selector_reward(outcome, action), terminated, outcome.steps)
        if self.option_sink is not None:
            self.option_sink.append(row)
        else:
            self.write_option(row)
        return action, relabelled

    def write_option(self, row: OptionRow) -> None:
        """Store one option's transition as :meth:`add_option` derived it (an actor's, in asynchronous training)."""
        batched_obs = {key: value[None] for key, value in row.obs.items()}
        batched_next = {key: value[None] for key, value in row.next_obs.items()}
        self.option_steps[self.pos] = row.steps  # before add() moves pos on
        super().add(
            batched_obs,
            batched_next,
            np.array([[row.action]]),
            np.array([row.reward], dtype=np.float32),
            np.array([row.terminated]),
            [{}],
        )

    def _get_samples(  # type: ignore[override]
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> DictReplayBufferSamples:
        samples = super()._get_samples(batch_inds, env)
        if self.step_gamma is None:
            return samples
        if self.n_envs != 1:
            raise ValueError(f"step_gamma needs the selector's one-environment buffer, got n_envs={self.n_envs}")
        steps = self.option_steps[batch_inds, 0].reshape(-1, 1)  # (batch, 1), as the rewards
        return samples._replace(discounts=self.to_torch(np.power(self.step_gamma, steps, dtype=np.float32)))
