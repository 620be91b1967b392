"""A stack of goal-conditioned levels that pursues a goal: HRL-MG's actuator and the HAC hierarchy.

:class:`GoalHierarchy` holds ``n_levels`` :class:`~sb3_hrlmg.common.levels.GoalLevel` components,
``levels[0]`` at the bottom (primitive actions) and ``levels[-1]`` at the top (conditioned on an end
goal). Training runs step-wise and batched over environments: :class:`TrainingRows` holds every
level's state with one row per environment, :meth:`training_actions` gives every row's primitive
action and :meth:`observe` stores what the step produced and ends the attempts it ended (``learn``
calls them once per VecEnv step). Prediction applies the same rules step by step (:meth:`act`).
:meth:`pursue` is the recursive nested attempt loop the step-wise path replaced, kept only as the
reference of the equality test (``tests/test_vec_training.py``).

Rules (HAC's, Levy et al. ICLR 2019), for level i pursuing goal g_i:

* level i takes at most ``limits[i]`` actions per goal (primitive steps at the bottom, subgoals
  above; ``None`` at the top: until the episode or the option ends);
* its attempt ends early when g_i is reached, when the goal of any level above is reached, when the
  episode ends, or, with ``stop_on_new_goal``, when any unreached end goal is reached (the dynamic
  goal test);
* after a child attempt, level i stores the transition towards g_i with, as its action, the
  subgoal it proposed if the child reached it, else the subgoal the child actually achieved
  (hindsight action transition); when the child was *tested* (pursued without exploration noise)
  and missed, a penalty transition is stored too. A tested level tests all levels below it;
* with ``reachable_subgoals``, a level over discrete subgoal cells greedily proposes only cells that
  the level below values as reachable within its limit (see :meth:`GoalHierarchy.reachable_cells`).

Transitions are stored in each level's :class:`~sb3_hrlmg.common.buffers.GoalSequenceBuffer`, one
sequence per attempt, relabelled in hindsight when sampled.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from sb3_hrlmg.common.levels import GoalLevel
from sb3_hrlmg.envs.core import GoalSpec, GoalTest, Projection


class StepResult(NamedTuple):
    """What one primitive step returned to the hierarchy.

    :param obs: the observation to act on next (after an automatic reset at an episode end).
    :param next_state: the robot state the step reached (the terminal one at an episode end).
    :param newly_reached: end goals reached on this step, ``(n_goals,)`` bool.
    :param episode_done: the episode ended (terminated or truncated).
    :param terminated: the episode terminated (all goals reached).
    :param keep_training: False when a callback or the step budget stops training.
    :param info: the environment's info of the step.
    """

    obs: dict[str, np.ndarray]
    next_state: np.ndarray
    newly_reached: np.ndarray
    episode_done: bool
    terminated: bool
    keep_training: bool
    info: dict[str, Any]


@dataclass
class PursuitResult:
    """The outcome of :meth:`GoalHierarchy.pursue`.

    :param obs: the observation to continue from.
    :param last_step: the last primitive step taken.
    :param newly_reached: end goals reached during the pursuit, ``(n_goals,)`` bool.
    :param first_reached: the first end goal reached during the pursuit (-1 if none).
    :param relabelled_transitions: top-level transitions rewritten by the dynamic goal test.
    :param child_attempts: subgoals proposed by each level ``i >= 1`` (index ``i - 1``).
    :param child_hits: how many of them the level below reached.
    """

    obs: dict[str, np.ndarray]
    last_step: StepResult
    newly_reached: np.ndarray
    first_reached: int = -1
    relabelled_transitions: int = 0
    child_attempts: list[int] = field(default_factory=list)
    child_hits: list[int] = field(default_factory=list)


class PursuitEnd(NamedTuple):
    """A pursuit (one option) that ended on one row of the step-wise training path.

    :param row: the environment row.
    :param end_goal_index: the end goal it pursued.
    :param newly_reached: end goals reached during the pursuit, ``(n_goals,)`` bool.
    :param first_reached: the first end goal reached during the pursuit (-1 if none).
    :param relabelled_transitions: top-level transitions rewritten by the dynamic goal test.
    :param child_attempts: subgoals proposed by each level ``i >= 1`` (index ``i - 1``).
    :param child_hits: how many of them the level below reached.
    """

    row: int
    end_goal_index: int
    newly_reached: np.ndarray
    first_reached: int
    relabelled_transitions: int
    child_attempts: tuple[int, ...]
    child_hits: tuple[int, ...]


@dataclass
class TrainingRows:
    """The per-environment state of every level on the step-wise training path, one row per env.

    Level ``i`` of row ``r`` is *active* while it pursues a goal (``goals[i][r]``). Every active level
    ``i >= 1`` whose child ``i - 1`` is active awaits the end of that child's attempt to store its
    own transition: the pending transition is ``(proposal_state[i, r], goals[i][r],
    proposal_action[i][r])``, with the proposed subgoal in ``goals[i - 1][r]``; the active levels of a
    row are always a top-down stack ``active[top:j-1:-1, r]``. Level 0's pending transition is the
    primitive action just taken.

    :param goals: per level (bottom first), the current goal of every row, ``(n_envs, goal_dim_i)``.
    :param active: ``(n_levels, n_envs)`` bool: the level pursues ``goals[i]``.
    :param taken: ``(n_levels, n_envs)``: actions taken under the current goal (its limit minus the
        actions left).
    :param testing: ``(n_levels, n_envs)`` bool: the level acts without exploration (its goal, or a
        goal above it, is under a subgoal test).
    :param proposal_state: ``(n_levels, n_envs, state_dim)``: the state the level last acted in.
    :param proposal_action: per level, the buffer action it last took, ``(n_envs, buffer_action_dim_i)``.
    :param end_goal_index: ``(n_envs,)``: the end goal each row pursues (-1: none yet).
    :param newly_reached: ``(n_envs, n_goals)`` bool: end goals reached during the current pursuit.
    :param first_reached: ``(n_envs,)``: the first end goal reached during it (-1: none).
    :param child_attempts: ``(n_levels - 1, n_envs)``: subgoals proposed by level ``i + 1`` in it.
    :param child_hits: ``(n_levels - 1, n_envs)``: how many of them level ``i`` reached.
    :param subgoals_needed: some row's bottom level has no goal (its attempt ended, or the pursuit
        just began): a level above must propose before the next primitive action.
    """

    goals: list[np.ndarray]
    active: np.ndarray
    taken: np.ndarray
    testing: np.ndarray
    proposal_state: np.ndarray
    proposal_action: list[np.ndarray]
    end_goal_index: np.ndarray
    newly_reached: np.ndarray
    first_reached: np.ndarray
    child_attempts: np.ndarray
    child_hits: np.ndarray
    subgoals_needed: bool = True

    @property
    def n_envs(self) -> int:
        return int(self.active.shape[1])

    def idle_rows(self) -> np.ndarray:
        """The rows without a pursuit (they need an end goal before the next step), ``(k,)``."""
        return np.flatnonzero(~self.active[-1])


class GoalHierarchy:
    """A stack of goal levels pursuing end goals (see the module docstring for the rules).

    :param levels: the levels, bottom first; the top one is conditioned on end goals.
    :param goal_spec: the environment's goal and subgoal spaces, projections and tests.
    :param limits: actions per goal of each level (bottom first); ``None`` for no limit (top only).
    :param subgoal_testing: enable subgoal testing.
    :param subgoal_test_rate: probability that a proposed subgoal is tested.
    :param subgoal_penalty: reward of a tested subgoal that was missed (negative).
    :param hindsight_action: store the achieved subgoal as the action when the child missed.
    :param reachable_subgoals: restrict the greedy proposals of levels over discrete subgoal cells
        to the cells the level below can reach by its own Q-values (it must be a discrete level).
    """

    def __init__(
        self,
        levels: Sequence[GoalLevel],
        goal_spec: GoalSpec,
        limits: Sequence[int | None],
        subgoal_testing: bool = True,
        subgoal_test_rate: float = 0.3,
        subgoal_penalty: float = -10.0,
        hindsight_action: bool = True,
        reachable_subgoals: bool = False,
    ) -> None:
        if len(levels) < 2:
            raise ValueError(f"a goal hierarchy needs at least 2 levels, got {len(levels)}")
        if len(limits) != len(levels) or any(limit is None for limit in limits[:-1]):
            raise ValueError("limits needs one entry per level, and only the top one may be None")
        self.levels = list(levels)
        self.goal_spec = goal_spec
        self.limits = list(limits)
        self.subgoal_testing = subgoal_testing
        self.subgoal_test_rate = subgoal_test_rate
        self.subgoal_penalty = subgoal_penalty
        self.hindsight_action = hindsight_action
        self.reachable_subgoals = reachable_subgoals
        if reachable_subgoals:
            for child, level in zip(self.levels[:-1], self.levels[1:], strict=True):
                if level.subgoal_cells is not None and not child.discrete:
                    raise ValueError(
                        f"reachable_subgoals needs a discrete (DQN) level below '{level.name}', whose Q-values "
                        f"tell which cells it reaches; '{child.name}' has continuous actions"
                    )
        top = len(levels) - 1
        # what each level's goals are: end goals at the top, subgoals below
        self.projections: list[Projection] = [
            goal_spec.goal_projection if i == top else goal_spec.subgoal_projection for i in range(len(levels))
        ]
        self.tests: list[GoalTest] = [
            goal_spec.goal_test if i == top else goal_spec.subgoal_test for i in range(len(levels))
        ]

    @property
    def n_levels(self) -> int:
        return len(self.levels)

    def reached(self, level: int, state: np.ndarray, goal: np.ndarray) -> bool:
        """Whether ``state`` reaches ``goal`` under level ``level``'s goal test."""
        return bool(self.tests[level](self.projections[level](state), goal))

    def reachable_cells(self, index: int, state: np.ndarray) -> np.ndarray | None:
        """Which subgoal cells level ``index`` may propose greedily from ``state``, ``(n_cells,)`` bool.

        A cell is reachable when the level below values it above the value of a goal reached on its
        last allowed action (``limits[index - 1]``): a subgoal it expects to miss is never proposed on
        purpose, so a deterministic hierarchy does not wait there with an undecided level below.
        ``None`` (no restriction) without ``reachable_subgoals`` or over a continuous subgoal space.
        """
        cells = self.levels[index].subgoal_cells
        if not self.reachable_subgoals or cells is None:
            return None
        child = self.levels[index - 1]
        limit = self.limits[index - 1]
        assert limit is not None
        return child.goal_values(state, cells) >= child.value_of_reaching_in(limit)

    # ------------------------------------------------------------ training
    def pursue(
        self,
        obs: dict[str, np.ndarray],
        end_goal: np.ndarray,
        end_goal_index: int,
        step: Callable[[Any], StepResult],
        rng: np.random.Generator,
        stop_on_new_goal: bool,
        relabel_on_new_goal: bool,
    ) -> PursuitResult:
        """Pursue ``end_goal`` with the whole stack, storing every level's transitions (one environment).

        The recursive reference of the step-wise path (:meth:`training_actions` / :meth:`observe`):
        ``learn`` runs it only with ``_recursive_reference`` set, for the test that both produce
        the same transitions and parameters.

        :param obs: the current (unbatched) multi-goal observation.
        :param end_goal: the end goal, ``(goal_dim,)``.
        :param end_goal_index: its index among the desired goals.
        :param step: takes a primitive action, returns a :class:`StepResult`.
        :param rng: the exploration random generator.
        :param stop_on_new_goal: end the pursuit when any unreached end goal is reached.
        :param relabel_on_new_goal: then relabel the top level's transitions of this pursuit to the
            first goal reached (the dynamic goal test), if it is not ``end_goal_index``.
        """
        n_goals = obs["reached"].shape[0]
        result = PursuitResult(
            obs=obs,
            last_step=None,  # type: ignore[arg-type]
            newly_reached=np.zeros(n_goals, dtype=bool),
            child_attempts=[0] * (self.n_levels - 1),
            child_hits=[0] * (self.n_levels - 1),
        )
        goal_stack: list[np.ndarray] = [end_goal] * self.n_levels
        top = self.n_levels - 1
        self._run_level(top, end_goal, False, goal_stack, step, rng, stop_on_new_goal, end_goal_index, result)
        if relabel_on_new_goal and not result.newly_reached[end_goal_index] and result.first_reached >= 0:
            goals = obs["desired_goals"]
            # the dynamic goal test: this pursuit's top-level transitions become transitions towards
            # the goal actually reached, with rewards recomputed by the goal test
            result.relabelled_transitions = self.levels[top].buffer.relabel_open_sequence(goals[result.first_reached])
        self.levels[top].buffer.end_sequence()
        return result

    def _run_level(
        self,
        index: int,
        goal: np.ndarray,
        testing: bool,
        goal_stack: list[np.ndarray],
        step: Callable[[Any], StepResult],
        rng: np.random.Generator,
        stop_on_new_goal: bool,
        end_goal_index: int,
        result: PursuitResult,
    ) -> bool:
        """Run level ``index`` towards ``goal``; return True when every level above must stop too."""
        level = self.levels[index]
        goal_stack[index] = goal
        limit = self.limits[index]
        taken = 0
        stop_all = False
        while limit is None or taken < limit:
            taken += 1
            state = result.obs["observation"].copy()
            if index == 0:
                action, buffer_action = level.act(state, goal, explore=not testing, rng=rng)
                last = step(action)
                result.last_step = last
                result.obs = last.obs
                if last.newly_reached.any():
                    if result.first_reached < 0:
                        result.first_reached = int(np.flatnonzero(last.newly_reached)[0])
                    result.newly_reached |= last.newly_reached
                next_state = last.next_state
                achieved = self.projections[0](next_state)
                goal_reached = bool(self.tests[0](achieved, goal))
                level.store(state, goal, buffer_action, next_state, achieved, goal_reached)
                stop_all = (
                    last.episode_done
                    or not last.keep_training
                    or result.newly_reached[end_goal_index]
                    or (stop_on_new_goal and bool(last.newly_reached.any()))
                )
            else:
                subgoal, buffer_action = level.act(
                    state,
                    goal,
                    explore=not testing,
                    rng=rng,
                    achieved_subgoal=self.projections[index - 1](state),
                    allowed=self.reachable_cells(index, state),
                )
                child_testing = testing or (self.subgoal_testing and rng.random() < self.subgoal_test_rate)
                stop_all = self._run_level(
                    index - 1,
                    np.asarray(subgoal),
                    child_testing,
                    goal_stack,
                    step,
                    rng,
                    stop_on_new_goal,
                    end_goal_index,
                    result,
                )
                next_state = result.last_step.next_state
                achieved = self.projections[index](next_state)
                goal_reached = bool(self.tests[index](achieved, goal))
                child_achieved = self.projections[index - 1](next_state)
                child_hit = bool(self.tests[index - 1](child_achieved, subgoal))
                result.child_attempts[index - 1] += 1
                result.child_hits[index - 1] += int(child_hit)
                stored_action = buffer_action
                if self.hindsight_action and not child_hit:
                    stored_action = level.subgoal_action(child_achieved)
                level.store(state, goal, stored_action, next_state, achieved, goal_reached)
                if child_testing and not child_hit:
                    level.store(state, goal, buffer_action, next_state, achieved, False, penalty=self.subgoal_penalty)
            if stop_all:
                break
            if goal_reached or self._higher_goal_reached(index, next_state, goal_stack):
                break
        if index != self.n_levels - 1:
            level.buffer.end_sequence()
        return stop_all

    def _higher_goal_reached(self, index: int, state: np.ndarray, goal_stack: list[np.ndarray]) -> bool:
        return any(self.reached(j, state, goal_stack[j]) for j in range(index + 1, self.n_levels))

    # ------------------------------------------------- step-wise training
    def training_rows(self, n_envs: int, state_dim: int, n_goals: int) -> TrainingRows:
        """A fresh training state for ``n_envs`` environments: no pursuit begun."""
        return TrainingRows(
            goals=[np.zeros((n_envs, test.goal_dim)) for test in self.tests],
            active=np.zeros((self.n_levels, n_envs), dtype=bool),
            taken=np.zeros((self.n_levels, n_envs), dtype=np.int64),
            testing=np.zeros((self.n_levels, n_envs), dtype=bool),
            proposal_state=np.zeros((self.n_levels, n_envs, state_dim)),
            proposal_action=[np.zeros((n_envs, int(np.prod(level.buffer.actions.shape[2:])))) for level in self.levels],
            end_goal_index=np.full(n_envs, -1, dtype=np.int64),
            newly_reached=np.zeros((n_envs, n_goals), dtype=bool),
            first_reached=np.full(n_envs, -1, dtype=np.int64),
            child_attempts=np.zeros((self.n_levels - 1, n_envs), dtype=np.int64),
            child_hits=np.zeros((self.n_levels - 1, n_envs), dtype=np.int64),
        )

    def begin(self, rows: TrainingRows, row: int, end_goal: np.ndarray, end_goal_index: int) -> None:
        """Begin the pursuit of ``end_goal`` (index ``end_goal_index``) on ``row`` (as :meth:`pursue` does)."""
        top = self.n_levels - 1
        rows.goals[top][row] = end_goal
        rows.active[:, row] = False
        rows.active[top, row] = True
        rows.taken[:, row] = 0
        rows.testing[:, row] = False
        rows.end_goal_index[row] = end_goal_index
        rows.newly_reached[row] = False
        rows.first_reached[row] = -1
        rows.child_attempts[:, row] = 0
        rows.child_hits[:, row] = 0
        rows.subgoals_needed = True

    def training_actions(self, rows: TrainingRows, states: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """The primitive actions of every row (all must pursue a goal), ``states`` ``(n_envs, state_dim)``.

        From the top level down, every level whose child has no goal proposes one (and draws whether
        it is tested); then the bottom level acts. The random draws follow :meth:`_run_level`'s order
        within a row (a level's action, its subgoal-test draw, the level below's action, ...), so one
        row consumes ``rng`` exactly as :meth:`pursue`. Returns ``(n_envs, action_dim)`` (``(n_envs,)``
        for discrete primitive actions).
        """
        # on most steps every row's bottom level still pursues its subgoal: no level proposes
        if rows.subgoals_needed and not rows.active[-1].all():
            raise ValueError(f"rows {rows.idle_rows().tolist()} pursue no goal: call begin() first")
        for index in range(self.n_levels - 1, 0, -1) if rows.subgoals_needed else ():
            needs_goal = rows.active[index] & ~rows.active[index - 1]
            if not np.count_nonzero(needs_goal):
                continue
            proposing = np.flatnonzero(needs_goal)  # (m,)
            level = self.levels[index]
            at = states[proposing]  # (m, state_dim)
            allowed = None
            if self.reachable_subgoals and level.subgoal_cells is not None:
                allowed = np.stack([self.reachable_cells(index, state) for state in at])  # type: ignore[misc]
            subgoals, buffer_actions = level.act_rows(
                at,
                rows.goals[index][proposing],
                ~rows.testing[index, proposing],
                rng,
                achieved_subgoals=self.projections[index - 1](at),
                allowed=allowed,
            )
            testing = rows.testing[index, proposing]  # (m,), a copy: a tested level tests all below it
            if self.subgoal_testing:
                for k in range(proposing.size):
                    if not testing[k]:
                        testing[k] = rng.random() < self.subgoal_test_rate
            rows.taken[index, proposing] += 1
            rows.proposal_state[index, proposing] = at
            rows.proposal_action[index][proposing] = buffer_actions
            rows.goals[index - 1][proposing] = subgoals
            rows.active[index - 1, proposing] = True
            rows.taken[index - 1, proposing] = 0
            rows.testing[index - 1, proposing] = testing
        rows.subgoals_needed = False
        actions, buffer_actions = self.levels[0].act_rows(states, rows.goals[0], ~rows.testing[0], rng)
        rows.taken[0] += 1
        rows.proposal_state[0] = states
        rows.proposal_action[0] = np.asarray(buffer_actions, dtype=np.float64)
        return actions

    def observe(
        self,
        rows: TrainingRows,
        next_states: np.ndarray,
        newly_reached: np.ndarray,
        episode_done: np.ndarray,
        keep_training: bool,
        desired_goals: np.ndarray,
        stop_on_new_goal: bool,
        relabel_on_new_goal: bool,
    ) -> list[PursuitEnd]:
        """Store what the step of every row produced and end the attempts it ended; return the ended pursuits.

        :param next_states: ``(n_envs, state_dim)``: the states the step reached (terminal ones at an
            episode end).
        :param newly_reached: ``(n_envs, n_goals)`` bool: end goals reached on the step.
        :param episode_done: ``(n_envs,)`` bool: the episode ended.
        :param keep_training: False ends every pursuit (the budget or a callback stopped training).
        :param desired_goals: ``(n_envs, n_goals, goal_dim)``: the episodes' end goals (the dynamic
            goal test relabels to one of them).
        :param stop_on_new_goal: reaching any unreached end goal ends the pursuit.
        :param relabel_on_new_goal: then relabel its top-level transitions to the first goal reached.

        The bottom level stores its transition on every row; where a level's attempt ends (its goal
        or a goal above reached, its actions used up, the pursuit stopped) its sequence is closed and
        the level above stores its transition with the hindsight action, and the penalty transition
        when the attempt was a missed subgoal test, as :meth:`_run_level` does after a child returns.
        """
        top = self.n_levels - 1
        n_envs = len(next_states)
        stop_all = np.asarray(episode_done, dtype=bool) if keep_training else np.ones(n_envs, dtype=bool)  # (n_envs,)
        # (np.count_nonzero for `.any()` in the per-step checks: several times cheaper on the one-row
        # arrays of one environment, where such checks are a good part of a step's bookkeeping)
        if np.count_nonzero(newly_reached):
            any_new = newly_reached.any(axis=1)  # (n_envs,)
            first = np.argmax(newly_reached, axis=1)
            rows.first_reached = np.where((rows.first_reached < 0) & any_new, first, rows.first_reached)
            rows.newly_reached |= newly_reached
            # only a step that reaches new goals can reach a row's end goal: a pursuit whose end goal
            # is reached stops on that step
            stop_all = stop_all | rows.newly_reached[np.arange(n_envs), rows.end_goal_index]
            if stop_on_new_goal:
                stop_all = stop_all | any_new
        achieved, reached = self._goal_tests(rows, next_states)
        # per level (n_envs,) bool: whether its attempt ends whatever its actions left (the pursuit
        # stopped, or its goal or a goal above is reached)
        released = list(reached)
        released[top] = stop_all | reached[top]
        for i in range(top - 1, -1, -1):
            released[i] = released[i + 1] | reached[i]

        bottom = self.levels[0]
        for row in range(n_envs):
            bottom.store(
                rows.proposal_state[0, row],
                rows.goals[0][row],
                rows.proposal_action[0][row],
                next_states[row],
                achieved[0][row],
                bool(reached[0][row]),
                row=row,
            )
        ended = self._attempt_over(0, rows, released)  # (n_envs,) bool
        ends: list[PursuitEnd] = []
        for index in range(self.n_levels):
            if not np.count_nonzero(ended):
                break  # a level acts, and so may end, only when its child's attempt ended
            level = self.levels[index]
            if index > 0:
                self._store_after_child(index, rows, np.flatnonzero(ended), next_states, reached, achieved)
                ended = ended & self._attempt_over(index, rows, released)
            rows.subgoals_needed = True
            for row in map(int, np.flatnonzero(ended)):
                rows.active[index, row] = False
                if index < top:
                    level.buffer.end_sequence(row=row)
                    continue
                goal_index = int(rows.end_goal_index[row])
                first_reached = int(rows.first_reached[row])
                relabelled = 0
                if relabel_on_new_goal and not rows.newly_reached[row, goal_index] and first_reached >= 0:
                    # the dynamic goal test: this pursuit's top-level transitions become transitions
                    # towards the goal actually reached, with rewards recomputed by the goal test
                    relabelled = level.buffer.relabel_open_sequence(desired_goals[row, first_reached], row=row)
                level.buffer.end_sequence(row=row)
                ends.append(
                    PursuitEnd(
                        int(row),
                        goal_index,
                        rows.newly_reached[row].copy(),
                        first_reached,
                        relabelled,
                        tuple(int(n) for n in rows.child_attempts[:, row]),
                        tuple(int(n) for n in rows.child_hits[:, row]),
                    )
                )
        return ends

    def _goal_tests(self, rows: TrainingRows, states: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Every level's achieved goals in ``states`` ``(n_envs, state_dim)`` and its goal test on them.

        Returns, per level, ``(n_envs, goal_dim_i)`` and ``(n_envs,)`` bool. Levels with equal
        projections and goal tests (the point task's subgoals and end goals: its position, tested
        alike) are projected and tested in one call, their goals stacked: on one environment these
        calls cost more than the rest of a step's bookkeeping. The arrays are only read.
        """
        achieved: list[Any] = [None] * self.n_levels
        reached: list[Any] = [None] * self.n_levels
        for group in self._test_groups:
            projected = self.projections[group[0]](states)
            # (len(group), n_envs, goal_dim); concatenate: np.stack costs several times more
            goals = np.concatenate([rows.goals[i] for i in group]).reshape(len(group), len(states), -1)
            tested = self.tests[group[0]](projected, goals)  # (len(group), n_envs)
            for k, i in enumerate(group):
                achieved[i], reached[i] = projected, tested[k]
        return achieved, reached

    @functools.cached_property
    def _test_groups(self) -> list[list[int]]:
        """The levels grouped by equal projection and goal test (equal ones give equal results)."""
        groups: list[list[int]] = []
        for i, (projection, test) in enumerate(zip(self.projections, self.tests, strict=True)):
            group = next((g for g in groups if self.projections[g[0]] == projection and self.tests[g[0]] == test), None)
            if group is None:
                groups.append([i])
            else:
                group.append(i)
        return groups

    def _attempt_over(self, index: int, rows: TrainingRows, released: list[np.ndarray]) -> np.ndarray:
        """Whether level ``index``'s attempt ends after its last action, ``(n_envs,)`` bool.

        Its actions used up, or ``released[index]``: the whole pursuit stopped, or its goal or a goal
        above is reached.
        """
        limit = self.limits[index]
        if limit is None:
            return released[index]
        return released[index] | (rows.taken[index] >= limit)

    def _store_after_child(
        self,
        index: int,
        rows: TrainingRows,
        child_ended: np.ndarray,
        next_states: np.ndarray,
        reached: list[np.ndarray],
        achieved: list[np.ndarray],
    ) -> None:
        """Level ``index`` stores its pending transition on the rows ``child_ended`` ``(m,)``.

        ``reached`` and ``achieved`` hold every level's goal test ``(n_envs,)`` and achieved goal
        ``(n_envs, goal_dim_i)`` on ``next_states``.
        """
        level = self.levels[index]
        # the child's goal is still the subgoal level `index` proposed
        child_hit = reached[index - 1][child_ended]  # (m,)
        rows.child_attempts[index - 1, child_ended] += 1
        rows.child_hits[index - 1, child_ended] += child_hit
        for row, hit in zip(child_ended, child_hit, strict=True):
            buffer_action = rows.proposal_action[index][row]
            stored_action = buffer_action
            if self.hindsight_action and not hit:
                stored_action = level.subgoal_action(achieved[index - 1][row])
            state, goal = rows.proposal_state[index, row], rows.goals[index][row]
            goal_reached = bool(reached[index][row])
            level.store(state, goal, stored_action, next_states[row], achieved[index][row], goal_reached, row=int(row))
            if rows.testing[index - 1, row] and not hit:
                level.store(
                    state,
                    goal,
                    buffer_action,
                    next_states[row],
                    achieved[index][row],
                    False,
                    penalty=self.subgoal_penalty,
                    row=int(row),
                )

    # ----------------------------------------------------------- prediction
    def state_size(self) -> int:
        """Length of one row of the prediction state (see :meth:`act`)."""
        return 2 + self.n_levels + (self.n_levels - 1) * self.goal_spec.subgoal_dim

    def initial_state(self, n_envs: int) -> np.ndarray:
        """A fresh prediction state for ``n_envs`` environments: no end goal chosen yet."""
        state = np.zeros((n_envs, self.state_size()), dtype=np.float64)
        state[:, 0] = -1
        return state

    def _subgoal_slice(self, level: int) -> slice:
        start = 2 + self.n_levels + level * self.goal_spec.subgoal_dim
        return slice(start, start + self.goal_spec.subgoal_dim)

    def act(
        self,
        obs: dict[str, np.ndarray],
        row: np.ndarray,
        choose_end_goal: Callable[[dict[str, np.ndarray]], int],
        deterministic: bool,
        rng: np.random.Generator,
        stop_on_new_goal: bool,
    ) -> Any:
        """One primitive action from the stack, updating the prediction state ``row`` in place.

        ``row`` holds ``[end goal index (-1: none), goals reached when it was chosen, actions taken
        by each level under its current goal (bottom first), the current goal of each level below
        the top (bottom first)...]``. The rules are the ones of :meth:`pursue`.
        """
        robot_state = obs["observation"]
        reached = obs["reached"]
        n_reached = float(np.sum(reached))
        top = self.n_levels - 1
        goal_index = int(row[0])
        counts = row[2 : 2 + self.n_levels]  # view: updated in place

        def level_goal(i: int) -> np.ndarray:
            return obs["desired_goals"][goal_index] if i == top else row[self._subgoal_slice(i)]

        # which levels' attempts are over, from the top down
        ended = [False] * self.n_levels
        option_over = goal_index < 0 or bool(reached[goal_index] > 0)
        option_over = option_over or (stop_on_new_goal and n_reached != row[1])
        ended[top] = option_over
        for i in range(top - 1, -1, -1):
            ended[i] = ended[i + 1] or counts[i] >= self.limits[i] or self.reached(i, robot_state, level_goal(i))  # type: ignore[operator]
        # a level whose child needs a new goal must act; if it has no action left its attempt ends too
        for i in range(1, self.n_levels):
            limit = self.limits[i]
            if ended[i - 1] and limit is not None and counts[i] >= limit:
                ended[i] = True
        if ended[top]:
            goal_index = choose_end_goal(obs)
            row[0] = goal_index
            row[1] = n_reached
            counts[top] = 0
        for i in range(top - 1, -1, -1):
            if ended[i]:
                subgoal, _ = self.levels[i + 1].act(
                    robot_state,
                    level_goal(i + 1),
                    explore=not deterministic,
                    rng=rng,
                    achieved_subgoal=self.projections[i](robot_state),
                    allowed=self.reachable_cells(i + 1, robot_state),
                )
                row[self._subgoal_slice(i)] = subgoal
                counts[i + 1] += 1
                counts[i] = 0
        action, _ = self.levels[0].act(robot_state, level_goal(0), explore=not deterministic, rng=rng)
        counts[0] += 1
        return action
