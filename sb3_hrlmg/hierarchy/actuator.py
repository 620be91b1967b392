"""A stack of goal-conditioned levels that pursues a goal: HRL-MG's actuator and the HAC hierarchy.

:class:`GoalHierarchy` holds ``n_levels`` :class:`~sb3_hrlmg.hierarchy.levels.GoalLevel` components,
``levels[0]`` at the bottom (primitive actions) and ``levels[-1]`` at the top (conditioned on an end
goal). It runs step-wise and batched over environments, for training and prediction alike:
:class:`HierarchyRows` holds every level's state with one row per environment, :meth:`~GoalHierarchy.begin`
gives a row its end goal, :meth:`~GoalHierarchy.actions` gives every row's primitive action (the
levels whose child has no goal propose one first) and :meth:`~GoalHierarchy.end_attempts` ends the
attempts a step ended. Training (``learn``, once per VecEnv step) calls :meth:`~GoalHierarchy.observe`,
which ends the attempts and stores the transitions they produced; prediction (``predict``) ends them
only, and carries the rows between calls packed in SB3's state array (:meth:`~GoalHierarchy.pack_state`).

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

Transitions are stored in each level's :class:`~sb3_hrlmg.hierarchy.buffers.GoalSequenceBuffer`, one
sequence per attempt, relabelled in hindsight when sampled.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from sb3_hrlmg.envs.core import FreeSpace, GoalSpec, GoalTest, Projection
from sb3_hrlmg.hierarchy.levels import GoalLevel

#: when a missed tested subgoal is penalised (``GoalHierarchy(subgoal_penalty_rule=...)``): "missed", whatever
#: ended the attempt below; "exhausted", only when the level below used all its actions (HAC's rule)
PENALTY_RULES = ("missed", "exhausted")


class PursuitEnd(NamedTuple):
    """A pursuit (one option) that ended on one row in training.

    :param row: the environment row.
    :param end_goal_index: the end goal it pursued.
    :param newly_reached: end goals reached during the pursuit, ``(n_goals,)`` bool.
    :param first_reached: the first end goal reached during the pursuit (-1 if none).
    :param relabelled_transitions: top-level transitions rewritten by the dynamic goal test.
    :param child_attempts: subgoals proposed by each level ``i >= 1`` (index ``i - 1``).
    :param child_hits: how many of them the level below reached.
    :param steps: the primitive steps the pursuit took.
    """

    row: int
    end_goal_index: int
    newly_reached: np.ndarray
    first_reached: int
    relabelled_transitions: int
    child_attempts: tuple[int, ...]
    child_hits: tuple[int, ...]
    steps: int = 0


class AttemptEnds(NamedTuple):
    """The attempts one step ended (:meth:`GoalHierarchy.end_attempts`).

    :param achieved: per level, the goals achieved in the step's states, ``(n_envs, goal_dim_i)``.
    :param reached: per level, its goal test on them, ``(n_envs,)`` bool.
    :param ended: per level from the bottom up, the rows whose attempt ended, ``(n_envs,)`` bool; a
        level's attempt ends only after its child's, so the levels above the last one listed ended
        on no row.
    """

    achieved: list[np.ndarray]
    reached: list[np.ndarray]
    ended: list[np.ndarray]


@dataclass
class HierarchyRows:
    """The per-environment state of every level, one row per environment.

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
    :param testing: ``(n_levels, n_envs)`` bool: the level acts without exploration (in training: its
        goal, or a goal above it, is under a subgoal test; in prediction: ``deterministic``).
    :param proposal_state: ``(n_levels, n_envs, state_dim)``: the state the level last acted in
        (training's pending transitions).
    :param proposal_action: per level, the buffer action it last took, ``(n_envs, buffer_action_dim_i)``.
    :param end_goal_index: ``(n_envs,)``: the end goal each row pursues (-1: none yet).
    :param newly_reached: ``(n_envs, n_goals)`` bool: end goals reached during the current pursuit.
    :param first_reached: ``(n_envs,)``: the first end goal reached during it (-1: none).
    :param child_attempts: ``(n_levels - 1, n_envs)``: subgoals proposed by level ``i + 1`` in it.
    :param child_hits: ``(n_levels - 1, n_envs)``: how many of them level ``i`` reached (training's
        statistics, as the three above).
    :param pursuit_steps: ``(n_envs,)``: primitive steps taken in the current pursuit (training's, as above).
    :param anchors: per level ``i >= 1`` (entry ``i - 1``), the goal its child had achieved when level
        ``i`` last proposed in the current pursuit, ``(n_envs, subgoal_dim)`` (NaN: no proposal yet):
        a child that is still there when level ``i`` proposes again made no progress in the attempt.
    :param subgoals_needed: some row's bottom level has no goal (its attempt ended, or the pursuit
        just began): a level above must propose before the next primitive action.
    :param proposed_cells: per level (bottom first), for a level over subgoal cells under
        ``GoalHierarchy(avoid_repeated_subgoals=True)``, the cells it proposed, or stood on when it
        proposed, in its current attempt, ``(n_envs, n_cells)`` bool; ``None`` for the other levels.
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
    pursuit_steps: np.ndarray
    anchors: list[np.ndarray]
    subgoals_needed: bool = True
    proposed_cells: list[np.ndarray | None] = field(default_factory=list)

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
    :param subgoal_penalty_rule: ``"missed"``: every missed tested subgoal is penalised; ``"exhausted"``: only
        one the level below missed after using all its ``limits`` actions (HAC's rule), not one whose
        attempt a higher goal reached or the episode's end cut short.
    :param hindsight_action: store the achieved subgoal as the action when the child missed.
    :param reachable_subgoals: restrict the greedy proposals of levels over discrete subgoal cells
        to the cells the level below can reach by its own Q-values (it must be a discrete level).
    :param propose_reachable_goal: with ``reachable_subgoals``, a level over discrete subgoal cells
        whose own goal is one of those cells and reachable by the level below (by the same test)
        proposes that goal in every greedy choice, instead of its network's argmax: the subgoal that
        ends its pursuit on the child's attempt, the best action there is, whose value the level need
        not learn to rank above the hundreds of other cells (its exploratory draws are unchanged).
    :param redraw_without_progress: a level whose child is still where it was (within the child's
        goal test) when the level last proposed draws its next proposal again, as a null proposal is
        (``LevelConfig.null_subgoal_redraws`` times at most, the first one always): from an unchanged
        state a deterministic hierarchy would propose the same subgoal, and a child that stood still
        under it would stand still again.
    :param deterministic_action_scale: in prediction, a continuous bottom level that acts without
        exploration (``deterministic``) scales its actions about the action box's centre by this
        factor, in (0, 1]; training is unchanged.
    :param hindsight_across_subgoals: a level below the top keeps one hindsight sequence per attempt
        of the top level (an option's pursuit of its end goal), not one per goal it was given, and
        draws its "future" hindsight goals from its next ``limits[level]`` transitions whatever goals
        they pursued: goals it achieved within its H actions across a change of subgoal. With a
        sequence per subgoal a level that is given near subgoals only ever sees near hindsight goals,
        and its values call the rest of its reach unreachable (beyond the paper; off by default).
    :param training_top_limit: in training, the top level takes at most this many actions per end goal
        (prediction keeps ``limits[-1]``): HAC's published rule, under which a training episode ends once
        the top level's attempts run out. :meth:`top_attempts_run_out` tells the training loop where they
        do, so that it ends those episodes; ``None``: ``limits[-1]`` in training too.
    :param avoid_repeated_subgoals: with ``reachable_subgoals``, in prediction a level over subgoal
        cells never proposes a cell it already proposed, or stood on when it proposed, in its current
        attempt, while a reachable cell it has not is left (the goal proposed by
        ``propose_reachable_goal`` excepted): a deterministic upper level whose values are flat far from
        its goal otherwise cycles between two or three cells to the step limit. Training is unchanged.
    :param free_space_subgoals: a level over a continuous subgoal space gives the level below, as its goal,
        the point of ``goal_spec.subgoal_free_space`` nearest to its proposal (a proposal already there is
        kept): a subgoal inside a wall can never be reached, and only a tested one is penalised. The
        level's own transition keeps the proposed action (hindsight's achieved subgoal where the child
        missed), as from an environment that moves its subgoals; in training and prediction alike.
    :param subgoal_search: in prediction, a level over a continuous subgoal space above a continuous level
        weighs its proposal against this many candidates (a fixed set of offsets around the subgoal the
        level below has achieved and around the proposal, moved to the free space with
        ``free_space_subgoals``) and proposes, of those the level below values as reachable within its
        limit and has not achieved already, the one its own critic values highest; its proposal where
        none is. The continuous counterpart of ``reachable_subgoals``: a deterministic upper level
        whose actor proposes through a wall, or round a loop, keeps doing so, while its critic, trained
        on the achieved subgoals of hindsight actions, ranks the reachable ones. Deterministic (the
        offsets are drawn once, from a fixed seed); training is unchanged. 0: off (the paper's).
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
        subgoal_penalty_rule: str = "missed",
        redraw_without_progress: bool = False,
        deterministic_action_scale: float = 1.0,
        propose_reachable_goal: bool = False,
        hindsight_across_subgoals: bool = False,
        avoid_repeated_subgoals: bool = False,
        training_top_limit: int | None = None,
        free_space_subgoals: bool = False,
        subgoal_search: int = 0,
    ) -> None:
        if len(levels) < 2:
            raise ValueError(f"a goal hierarchy needs at least 2 levels, got {len(levels)}")
        if len(limits) != len(levels) or any(limit is None for limit in limits[:-1]):
            raise ValueError("limits needs one entry per level, and only the top one may be None")
        self.levels = list(levels)
        self.goal_spec = goal_spec
        self.limits = list(limits)
        if training_top_limit is not None and (isinstance(training_top_limit, bool) or training_top_limit < 1):
            raise ValueError(f"training_top_limit must be an integer >= 1 or None, got {training_top_limit!r}")
        self.training_top_limit = training_top_limit
        self.subgoal_testing = subgoal_testing
        self.subgoal_test_rate = subgoal_test_rate
        self.subgoal_penalty = subgoal_penalty
        if subgoal_penalty_rule not in PENALTY_RULES:
            raise ValueError(f"subgoal_penalty_rule must be one of {PENALTY_RULES}, got {subgoal_penalty_rule!r}")
        self.subgoal_penalty_rule = subgoal_penalty_rule
        self.hindsight_action = hindsight_action
        if propose_reachable_goal and not reachable_subgoals:
            raise ValueError(
                "propose_reachable_goal=True needs reachable_subgoals=True: it proposes a goal that test passes"
            )
        self.reachable_subgoals = reachable_subgoals
        self.propose_reachable_goal = propose_reachable_goal
        self.redraw_without_progress = redraw_without_progress
        self.deterministic_action_scale = deterministic_action_scale
        self.hindsight_across_subgoals = hindsight_across_subgoals
        if avoid_repeated_subgoals and not reachable_subgoals:
            raise ValueError(
                "avoid_repeated_subgoals=True needs reachable_subgoals=True: it narrows the cells that test passes"
            )
        self.avoid_repeated_subgoals = avoid_repeated_subgoals
        if free_space_subgoals and goal_spec.subgoal_free_space is None:
            raise ValueError(
                "free_space_subgoals=True needs an environment whose goal_spec has a subgoal_free_space (the "
                "Gymnasium-Robotics mazes' sb3_hrlmg/PointMaze_* and sb3_hrlmg/AntMaze_* ids)"
            )
        #: where proposals of continuous levels are moved to (``free_space_subgoals``), or None
        self.free_space: FreeSpace | None = goal_spec.subgoal_free_space if free_space_subgoals else None
        if isinstance(subgoal_search, bool) or not isinstance(subgoal_search, int | np.integer) or subgoal_search < 0:
            raise ValueError(f"subgoal_search must be an integer >= 0 (0: off), got {subgoal_search!r}")
        self.subgoal_search = int(subgoal_search)
        #: per level index, the fixed offsets of the search's candidates in the level's [-1, 1] action units
        self._search_offsets: dict[int, np.ndarray] = {}
        for level, limit in zip(self.levels[:-1], self.limits[:-1], strict=True):
            level.set_hindsight_window(limit if hindsight_across_subgoals else None)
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

    def reachable_cells(self, index: int, states: np.ndarray) -> np.ndarray | None:
        """Which subgoal cells level ``index`` may propose greedily from each of ``states``
        ``(..., state_dim)``: ``(..., n_cells)`` bool.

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
        return child.goal_values(states, cells) >= child.value_of_reaching_in(limit)

    def _searched_subgoals(
        self, index: int, states: np.ndarray, goals: np.ndarray, achieved: np.ndarray, proposals: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """``subgoal_search`` for ``m`` rows of continuous level ``index``: ``states`` ``(m, state_dim)``,
        its goals ``(m, goal_dim)``, the child's achieved subgoals ``(m, subgoal_dim)`` and the level's
        proposals in its ``[-1, 1]`` units ``(m, a)``. Returns the chosen subgoals ``(m, subgoal_dim)`` and
        their actions in the level's units ``(m, a)``."""
        level, child = self.levels[index], self.levels[index - 1]
        limit = self.limits[index - 1]
        assert limit is not None
        m, width = proposals.shape
        count = self.subgoal_search
        offsets = self._search_offsets.get(index)
        if offsets is None:
            # half the candidates near the child, half near the proposal, at three radii of the box
            draws = np.random.default_rng(index).standard_normal((count, width))
            radii = np.resize(np.array([0.1, 0.25, 0.5]), count)[:, None]
            offsets = self._search_offsets[index] = draws * radii  # (count, a)
        near_child = count // 2
        centres = np.concatenate(
            [
                np.repeat(level.scale(achieved)[:, None, :], near_child, axis=1),  # (m, near_child, a)
                np.repeat(proposals[:, None, :], count - near_child, axis=1),  # (m, count - near_child, a)
            ],
            axis=1,
        )
        scaled = np.concatenate([proposals[:, None, :], np.clip(centres + offsets, -1.0, 1.0)], axis=1)  # (m, k, a)
        points = level.unscale(scaled)  # (m, k, subgoal_dim), k = count + 1
        if self.free_space is not None:
            points = self.free_space.nearest(points)
            scaled = level.scale(points)
        k = count + 1
        flat_points = points.reshape(m * k, -1)
        flat_states = np.repeat(states, k, axis=0)  # (m * k, state_dim)
        reachable = child.policy_values(flat_states, flat_points) >= child.value_of_reaching_in(limit)
        # a candidate the child already achieves would end its attempt at once, without progress
        reachable &= ~np.asarray(self.tests[index - 1](np.repeat(achieved, k, axis=0), flat_points), dtype=bool)
        values = level.critic_values(flat_states, np.repeat(goals, k, axis=0), scaled.reshape(m * k, width))
        values = np.where(reachable, values, -np.inf).reshape(m, k)
        choice = np.where(np.isfinite(values).any(axis=1), np.argmax(values, axis=1), 0)  # (m,): 0, the proposal
        rows = np.arange(m)
        return points[rows, choice], scaled[rows, choice]  # fancy indexing: new arrays

    @staticmethod
    def _unrepeated_cells(allowed: np.ndarray, proposed: np.ndarray) -> np.ndarray:
        """``allowed`` ``(m, n_cells)`` less the cells ``proposed`` ``(m, n_cells)`` in the attempt, on the
        rows where some allowed cell is left; the other rows keep ``allowed``."""
        fresh = allowed & ~proposed  # (m, n_cells)
        return np.where(fresh.any(axis=1, keepdims=True), fresh, allowed)

    @staticmethod
    def _reachable_goal_cells(level: GoalLevel, goals: np.ndarray, allowed: np.ndarray) -> np.ndarray:
        """For ``m`` rows of ``level`` (over subgoal cells) with goals ``(m, goal_dim)`` and reachable cells
        ``allowed`` ``(m, n_cells)``: the index of the cell each goal is, where that cell is reachable,
        else -1; ``(m,)`` int64. A goal that is no cell (another goal space) gives -1."""
        cells = level.subgoal_cells
        assert cells is not None
        goals = np.asarray(goals, dtype=np.float64)
        if goals.shape[-1] != cells.shape[-1]:
            return np.full(goals.shape[0], -1, dtype=np.int64)
        nearest = level.subgoal_actions(goals)  # (m,)
        is_cell = np.all(cells[nearest] == goals, axis=1)  # (m,)
        reachable = allowed[np.arange(goals.shape[0]), nearest]  # (m,)
        return np.where(is_cell & reachable, nearest, -1).astype(np.int64)

    # ----------------------------------------------------------- the rows
    def new_rows(self, n_envs: int, state_dim: int, n_goals: int) -> HierarchyRows:
        """A fresh state for ``n_envs`` environments: no pursuit begun."""
        return HierarchyRows(
            goals=[np.zeros((n_envs, test.goal_dim)) for test in self.tests],
            active=np.zeros((self.n_levels, n_envs), dtype=bool),
            taken=np.zeros((self.n_levels, n_envs), dtype=np.int64),
            testing=np.zeros((self.n_levels, n_envs), dtype=bool),
            proposal_state=np.zeros((self.n_levels, n_envs, state_dim)),
            proposal_action=[np.zeros((n_envs, level.buffer_action_dim)) for level in self.levels],
            end_goal_index=np.full(n_envs, -1, dtype=np.int64),
            newly_reached=np.zeros((n_envs, n_goals), dtype=bool),
            first_reached=np.full(n_envs, -1, dtype=np.int64),
            child_attempts=np.zeros((self.n_levels - 1, n_envs), dtype=np.int64),
            child_hits=np.zeros((self.n_levels - 1, n_envs), dtype=np.int64),
            pursuit_steps=np.zeros(n_envs, dtype=np.int64),
            anchors=[np.full((n_envs, self.goal_spec.subgoal_dim), np.nan) for _ in range(self.n_levels - 1)],
            proposed_cells=[
                np.zeros((n_envs, width), dtype=bool) if width else None for width in self._proposed_widths
            ],
        )

    def begin(self, rows: HierarchyRows, row: int, end_goal: np.ndarray, end_goal_index: int) -> None:
        """Begin the pursuit of ``end_goal`` (index ``end_goal_index``) on ``row``: only the top level has a goal."""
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
        rows.pursuit_steps[row] = 0
        for anchor in rows.anchors:
            anchor[row] = np.nan
        for proposed in rows.proposed_cells:
            if proposed is not None:
                proposed[row] = False
        rows.subgoals_needed = True

    def actions(
        self, rows: HierarchyRows, states: np.ndarray, rng: np.random.Generator, training: bool = True
    ) -> np.ndarray:
        """The primitive actions of every row (all must pursue a goal), ``states`` ``(n_envs, state_dim)``.

        From the top level down, every level whose child has no goal proposes one, then the bottom
        level acts; a level explores unless ``rows.testing`` says otherwise. In ``training`` each
        proposal draws whether it is tested (prediction tests nothing). Within a row the random
        draws come in HAC's nested order (a level's action, its subgoal-test draw, the level below's
        action, ...); across rows level by level, in row order. Returns ``(n_envs, action_dim)``
        (``(n_envs,)`` for discrete primitive actions).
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
                allowed = self.reachable_cells(index, at)  # (m, n_cells)
            achieved = self.projections[index - 1](at)  # (m, subgoal_dim): where the child is
            stuck = None
            if self.redraw_without_progress:
                # NaN anchors (no proposal yet in the pursuit) never pass a goal test
                stuck = self.tests[index - 1](achieved, rows.anchors[index - 1][proposing])  # (m,)
            rows.anchors[index - 1][proposing] = achieved
            greedy_cells = None
            if self.propose_reachable_goal and allowed is not None:
                greedy_cells = self._reachable_goal_cells(level, rows.goals[index][proposing], allowed)
            # only prediction reads the cells proposed: training neither keeps nor uses them
            tracked = rows.proposed_cells if rows.proposed_cells and not training else None
            proposed = tracked[index] if tracked else None  # (n_envs, n_cells) or None
            choosable = allowed
            if proposed is not None and allowed is not None:
                choosable = self._unrepeated_cells(allowed, proposed[proposing])
            subgoals, buffer_actions = level.act_rows(
                at,
                rows.goals[index][proposing],
                ~rows.testing[index, proposing],
                rng,
                achieved_subgoals=achieved,
                allowed=choosable,
                stuck=stuck,
                greedy_cells=greedy_cells,
            )
            if self.subgoal_search and not training and level.subgoal_cells is None:
                steady = rows.testing[index, proposing]  # (m,): the rows proposing without exploration
                if np.count_nonzero(steady) and not self.levels[index - 1].discrete:
                    searched = self._searched_subgoals(
                        index,
                        at[steady],
                        rows.goals[index][proposing][steady],
                        achieved[steady],
                        buffer_actions[steady],
                    )
                    subgoals[steady], buffer_actions[steady] = searched
            if self.free_space is not None and level.subgoal_cells is None:
                subgoals = self.free_space.nearest(subgoals)  # (m, subgoal_dim): the child's goals
            if proposed is not None:
                here = level.subgoal_actions(achieved)  # (m,): the cell the child stands on
                proposed[proposing, here] = True
                proposed[proposing, buffer_actions[:, 0].astype(np.int64)] = True
            child_proposed = tracked[index - 1] if tracked else None
            if child_proposed is not None:
                child_proposed[proposing] = False  # the child's attempt under a new goal begins
            testing = rows.testing[index, proposing]  # (m,), a copy: a tested level tests all below it
            if training and self.subgoal_testing:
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
        bottom = self.levels[0]
        actions, buffer_actions = bottom.act_rows(states, rows.goals[0], ~rows.testing[0], rng)
        if not training and self.deterministic_action_scale != 1.0 and not bottom.discrete:
            steady = rows.testing[0]  # (n_envs,) bool: the rows acting without exploration
            actions[steady] = bottom.unscale(buffer_actions[steady] * self.deterministic_action_scale)
        rows.taken[0] += 1
        rows.pursuit_steps += 1
        rows.proposal_state[0] = states
        rows.proposal_action[0] = np.asarray(buffer_actions, dtype=np.float64)
        return actions

    def end_attempts(
        self,
        rows: HierarchyRows,
        next_states: np.ndarray,
        newly_reached: np.ndarray,
        stop: np.ndarray,
        stop_on_new_goal: bool,
        training: bool = False,
    ) -> AttemptEnds:
        """End the attempts a step ended on every row (training and prediction); return them.

        :param next_states: ``(n_envs, state_dim)``: the states the step reached (terminal ones at an
            episode end).
        :param newly_reached: ``(n_envs, n_goals)`` bool: end goals reached on the step.
        :param stop: ``(n_envs,)`` bool: rows whose pursuit ends whatever happened (their episode
            ended, or training stopped).
        :param stop_on_new_goal: reaching any unreached end goal ends the pursuit.
        :param training: the top level's limit is ``training_top_limit`` where that is set.

        A level's attempt ends when its goal or a goal above is reached, when the pursuit stops (its
        end goal reached, ``stop``, or a new goal with ``stop_on_new_goal``), or when it has used up
        its actions, but only once its child's attempt has ended (a level acts only then). An ended
        level has no goal any more (:meth:`actions` then has the level above propose), an ended top
        level ends the row's pursuit (:meth:`begin` gives it the next end goal).
        """
        top = self.n_levels - 1
        n_envs = len(next_states)
        stop_all = stop  # (n_envs,) bool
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
        # rows without a pursuit (prediction's fresh rows) have no attempt to end
        ended = [self._attempt_over(0, rows, released, training) & rows.active[0]]
        while np.count_nonzero(ended[-1]):
            rows.active[len(ended) - 1, ended[-1]] = False
            rows.subgoals_needed = True
            if len(ended) == self.n_levels:
                break
            ended.append(ended[-1] & self._attempt_over(len(ended), rows, released, training))
        return AttemptEnds(achieved, reached, ended)

    def top_attempts_run_out(
        self,
        rows: HierarchyRows,
        next_states: np.ndarray,
        newly_reached: np.ndarray,
        stop: np.ndarray,
        stop_on_new_goal: bool,
    ) -> np.ndarray:
        """Training with ``training_top_limit``: the rows whose top level's last allowed attempt ends on this
        step while its end goal is not reached and nothing else stops the pursuit, ``(n_envs,)`` bool (all
        False without the limit). What :meth:`end_attempts` would end there, computed without changing
        ``rows``, so that the training loop can end those episodes before it stores the step.

        :param next_states: ``(n_envs, state_dim)``: the states the step reached (terminal ones at an episode end).
        :param newly_reached: ``(n_envs, n_goals)`` bool: end goals reached on the step.
        :param stop: ``(n_envs,)`` bool: rows whose pursuit stops anyway (their episode ended).
        :param stop_on_new_goal: reaching any unreached end goal ends the pursuit.
        """
        n_envs = len(next_states)
        top = self.n_levels - 1
        limit = self.training_top_limit
        if limit is None:
            return np.zeros(n_envs, dtype=bool)
        candidates = rows.active[top] & (rows.taken[top] >= limit) & ~np.asarray(stop, dtype=bool)  # (n_envs,)
        if not np.count_nonzero(candidates):
            return candidates
        reached_goals = rows.newly_reached | newly_reached  # (n_envs, n_goals)
        candidates &= ~reached_goals[np.arange(n_envs), rows.end_goal_index]
        if stop_on_new_goal:
            candidates &= ~np.asarray(newly_reached, dtype=bool).any(axis=1)
        _, reached = self._goal_tests(rows, next_states)
        released = list(reached)
        for i in range(top - 1, -1, -1):
            released[i] = released[i + 1] | reached[i]
        ended = self._attempt_over(0, rows, released, True) & rows.active[0]
        for index in range(1, self.n_levels):
            ended = ended & self._attempt_over(index, rows, released, True)
        return candidates & ended

    def observe(
        self,
        rows: HierarchyRows,
        next_states: np.ndarray,
        newly_reached: np.ndarray,
        episode_done: np.ndarray,
        keep_training: bool,
        desired_goals: np.ndarray,
        stop_on_new_goal: bool,
        relabel_on_new_goal: bool,
        failed: np.ndarray | None = None,
    ) -> list[PursuitEnd]:
        """Training: end the attempts the step of every row ended and store what it produced; return
        the ended pursuits.

        :param next_states: ``(n_envs, state_dim)``: the states the step reached (terminal ones at an
            episode end).
        :param newly_reached: ``(n_envs, n_goals)`` bool: end goals reached on the step.
        :param episode_done: ``(n_envs,)`` bool: the episode ended.
        :param keep_training: False ends every pursuit (the budget or a callback stopped training).
        :param desired_goals: ``(n_envs, n_goals, goal_dim)``: the episodes' end goals (the dynamic
            goal test relabels to one of them).
        :param stop_on_new_goal: reaching any unreached end goal ends the pursuit.
        :param relabel_on_new_goal: then relabel its top-level transitions to the first goal reached.
        :param failed: ``(n_envs,)`` bool: the episode terminated without success on the step (an
            Ant made with ``terminate_on_fall`` fell over); ``None``: none did.

        The attempts end by :meth:`end_attempts`; then, level by level from the bottom up, the level
        stores its transitions and closes the attempts that ended (:meth:`GoalLevel.close_attempt`;
        below the top, with ``hindsight_across_subgoals``, only where the top level's attempt ended).
        The bottom level stores its transition on every row; a level above stores, where its child's
        attempt ended, its transition with the hindsight action, and the penalty transition when the
        attempt was a missed subgoal test. An ended top-level attempt that reached another end goal is
        first relabelled to it (:meth:`GoalLevel.relabel_attempt`, with ``relabel_on_new_goal``). On a
        ``failed`` row every level's transition of the step is a penalty transition instead (reward
        ``subgoal_penalty``, the critics' lower bound, no bootstrap, never relabelled): without it the
        failure would look like an ordinary step from a state whose value hindsight goals make look
        good. The ended pursuits are reported from the rows once every level has stored.
        """
        top = self.n_levels - 1
        n_envs = len(next_states)
        stop = np.asarray(episode_done, dtype=bool) if keep_training else np.ones(n_envs, dtype=bool)  # (n_envs,)
        achieved, reached, ended = self.end_attempts(
            rows, next_states, newly_reached, stop, stop_on_new_goal, training=True
        )
        failed = np.zeros(n_envs, dtype=bool) if failed is None else np.asarray(failed, dtype=bool)
        # (n_envs,) bool: rows whose top-level attempt ended (``ended`` stops at the highest level that ended)
        top_ended = ended[top] if len(ended) == self.n_levels else np.zeros(n_envs, dtype=bool)
        relabelled = np.zeros(n_envs, dtype=np.int64)  # (n_envs,): top-level transitions the dynamic goal test rewrote
        # level by level from the bottom up (``ended`` lists the bottom level at least): the level stores
        # the step's transitions, then closes the attempts that ended
        for index, level_ended in enumerate(ended):
            if index == 0:
                self._store_primitive_step(rows, next_states, reached, achieved, failed)
            else:
                # a level acts, and so stores, only when its child's attempt ended
                self._store_after_child(
                    index, rows, np.flatnonzero(ended[index - 1]), next_states, reached, achieved, failed
                )
            level = self.levels[index]
            for row in map(int, np.flatnonzero(level_ended)):
                if index == top:
                    goal = self._goal_reached_instead(rows, row, desired_goals) if relabel_on_new_goal else None
                    if goal is not None:
                        # the dynamic goal test: this pursuit's top-level transitions become transitions
                        # towards the goal actually reached
                        relabelled[row] = level.relabel_attempt(goal, row)
                    level.close_attempt(row)
                elif not self.hindsight_across_subgoals or top_ended[row]:
                    level.close_attempt(row)
        return [
            PursuitEnd(
                row,
                int(rows.end_goal_index[row]),
                rows.newly_reached[row].copy(),
                int(rows.first_reached[row]),
                int(relabelled[row]),
                tuple(int(n) for n in rows.child_attempts[:, row]),
                tuple(int(n) for n in rows.child_hits[:, row]),
                int(rows.pursuit_steps[row]),
            )
            for row in map(int, np.flatnonzero(top_ended))
        ]

    @staticmethod
    def _goal_reached_instead(rows: HierarchyRows, row: int, desired_goals: np.ndarray) -> np.ndarray | None:
        """The end goal ``row``'s pursuit reached first when it did not reach its own, else ``None``;
        ``desired_goals`` ``(n_envs, n_goals, goal_dim)``."""
        first_reached = int(rows.first_reached[row])
        if rows.newly_reached[row, rows.end_goal_index[row]] or first_reached < 0:
            return None
        return desired_goals[row, first_reached]

    def _goal_tests(self, rows: HierarchyRows, states: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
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

    def _attempt_over(
        self, index: int, rows: HierarchyRows, released: list[np.ndarray], training: bool = False
    ) -> np.ndarray:
        """Whether level ``index``'s attempt ends after its last action, ``(n_envs,)`` bool.

        Its actions used up (the top level's ``training_top_limit`` in ``training``, where set), or
        ``released[index]``: the whole pursuit stopped, or its goal or a goal above is reached.
        """
        limit = self.limits[index]
        if training and index == self.n_levels - 1 and self.training_top_limit is not None:
            limit = self.training_top_limit
        if limit is None:
            return released[index]
        return released[index] | (rows.taken[index] >= limit)

    def _store_primitive_step(
        self,
        rows: HierarchyRows,
        next_states: np.ndarray,
        reached: list[np.ndarray],
        achieved: list[np.ndarray],
        failed: np.ndarray,
    ) -> None:
        """The bottom level stores the step's primitive transition on every row (a penalty transition on
        the rows that ``failed``, see :meth:`observe`); the arguments are :meth:`_store_after_child`'s."""
        bottom = self.levels[0]
        for row in range(len(next_states)):
            bottom.store(
                rows.proposal_state[0, row],
                rows.goals[0][row],
                rows.proposal_action[0][row],
                next_states[row],
                achieved[0][row],
                bool(reached[0][row]),
                penalty=self.subgoal_penalty if failed[row] else None,
                row=row,
            )

    def _store_after_child(
        self,
        index: int,
        rows: HierarchyRows,
        child_ended: np.ndarray,
        next_states: np.ndarray,
        reached: list[np.ndarray],
        achieved: list[np.ndarray],
        failed: np.ndarray,
    ) -> None:
        """Level ``index`` stores its pending transition on the rows ``child_ended`` ``(m,)``.

        ``reached`` and ``achieved`` hold every level's goal test ``(n_envs,)`` and achieved goal
        ``(n_envs, goal_dim_i)`` on ``next_states``; ``failed`` ``(n_envs,)`` the rows whose episode
        failed on the step (penalty transitions only, see :meth:`observe`).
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
            if failed[row]:
                # both the proposal and the subgoal it came to (the hindsight action) led there
                actions = [buffer_action] if stored_action is buffer_action else [buffer_action, stored_action]
                for action in actions:
                    level.store(
                        state,
                        goal,
                        action,
                        next_states[row],
                        achieved[index][row],
                        False,
                        penalty=self.subgoal_penalty,
                        row=int(row),
                    )
                continue
            goal_reached = bool(reached[index][row])
            level.store(state, goal, stored_action, next_states[row], achieved[index][row], goal_reached, row=int(row))
            if rows.testing[index - 1, row] and not hit and self._penalised(index - 1, rows, row):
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

    def _penalised(self, child: int, rows: HierarchyRows, row: int) -> bool:
        """Whether level ``child``'s missed tested subgoal on ``row`` is penalised (``subgoal_penalty_rule``):
        always under "missed"; under "exhausted" only when its attempt used all its actions (``rows.taken``
        still counts them: it is reset when the level above proposes again)."""
        if self.subgoal_penalty_rule == "missed":
            return True
        limit = self.limits[child]
        return limit is not None and bool(rows.taken[child, row] >= limit)

    # ----------------------------------------------------------- prediction
    def state_size(self, n_goals: int) -> int:
        """Length of one row of the prediction state over ``n_goals`` end goals (see :meth:`pack_state`)."""
        return self._reached_slice().start + n_goals

    def initial_state(self, n_envs: int, n_goals: int) -> np.ndarray:
        """A fresh prediction state for ``n_envs`` environments: no end goal chosen yet."""
        state = np.zeros((n_envs, self.state_size(n_goals)), dtype=np.float64)
        state[:, 0] = -1
        state[:, self._anchor_slice()] = np.nan
        return state

    def subgoal_slice(self, level: int) -> slice:
        """The prediction state's columns of the goal of level ``level`` (below the top)."""
        return self._state_columns[level]

    def _anchor_slice(self) -> slice:
        """The prediction state's columns of the anchors (``HierarchyRows.anchors``, bottom first)."""
        return self._state_columns[-3]

    def _proposed_slice(self) -> slice:
        """The prediction state's columns of the cells proposed in the current attempts
        (``HierarchyRows.proposed_cells``, the levels that keep them, bottom first; empty without
        ``avoid_repeated_subgoals``)."""
        return self._state_columns[-2]

    @functools.cached_property
    def _proposed_widths(self) -> list[int]:
        """Per level (bottom first), how many cells its ``proposed_cells`` keeps (0: none)."""
        return [
            len(level.subgoal_cells) if self.avoid_repeated_subgoals and level.subgoal_cells is not None else 0
            for level in self.levels
        ]

    def _reached_slice(self) -> slice:
        """The prediction state's columns of the end goals reached (the last ones)."""
        return self._state_columns[-1]

    @functools.cached_property
    def _state_columns(self) -> list[slice]:
        """The prediction state's columns of each subgoal (bottom first), then of all anchors, then of
        the cells proposed, then of the goals reached (computed once: :meth:`predict` reads them on
        every call)."""
        dim, start = self.goal_spec.subgoal_dim, 1 + self.n_levels
        below_top = self.n_levels - 1
        columns = [slice(start + level * dim, start + (level + 1) * dim) for level in range(below_top)]
        anchors = slice(start + below_top * dim, start + 2 * below_top * dim)
        proposed = slice(anchors.stop, anchors.stop + sum(self._proposed_widths))
        return [*columns, anchors, proposed, slice(proposed.stop, None)]

    def pack_state(self, rows: HierarchyRows, reached: np.ndarray) -> np.ndarray:
        """The prediction state of ``rows``, ``(n_envs, state_size)``, with the end goals ``reached``
        ``(n_envs, n_goals)`` at the observation acted on.

        A row holds ``[end goal index (-1: none), actions taken by each level under its current goal
        (bottom first), the goal of each level below the top (bottom first)..., the anchor of each
        level above the bottom (NaN: none)..., the cells proposed by each level that keeps them
        (0 / 1)..., reached...]``: what
        :meth:`unpack_state` needs to go on (between two predictions every level of a row with an end
        goal has a goal; testing and the pending transitions are training's).
        """
        n_levels = self.n_levels
        state = np.empty((rows.n_envs, self.state_size(reached.shape[1])), dtype=np.float64)
        state[:, 0] = rows.end_goal_index
        state[:, 1 : 1 + n_levels] = rows.taken.T
        for level in range(n_levels - 1):
            state[:, self.subgoal_slice(level)] = rows.goals[level]
        state[:, self._anchor_slice()] = np.concatenate(rows.anchors, axis=1)
        kept = [proposed for proposed in rows.proposed_cells if proposed is not None]
        if kept:
            state[:, self._proposed_slice()] = np.concatenate(kept, axis=1)
        state[:, self._reached_slice()] = reached
        return state

    def unpack_state(self, state: np.ndarray, obs: dict[str, np.ndarray]) -> tuple[HierarchyRows, np.ndarray]:
        """The rows packed in ``state`` (:meth:`pack_state`) and the end goals reached since then,
        ``(n_envs, n_goals)`` bool, at the batched observation ``obs``."""
        n_envs, n_goals = obs["reached"].shape
        top = self.n_levels - 1
        rows = self.new_rows(n_envs, obs["observation"].shape[1], n_goals)
        goal_index = state[:, 0].astype(np.int64)  # (n_envs,)
        pursuing = np.flatnonzero(goal_index >= 0)
        rows.end_goal_index = goal_index
        rows.active[:, pursuing] = True
        rows.subgoals_needed = pursuing.size < n_envs
        rows.taken = state[:, 1 : 1 + self.n_levels].T.astype(np.int64)
        for level in range(top):
            rows.goals[level] = state[:, self.subgoal_slice(level)].copy()
        anchors = state[:, self._anchor_slice()]  # (n_envs, top * subgoal_dim)
        rows.anchors = [a.copy() for a in np.split(anchors, top, axis=1)]
        if any(self._proposed_widths):
            proposed = state[:, self._proposed_slice()] > 0  # (n_envs, total cells kept)
            bounds = np.cumsum([0, *self._proposed_widths])
            rows.proposed_cells = [
                proposed[:, bounds[level] : bounds[level + 1]].copy() if width else None
                for level, width in enumerate(self._proposed_widths)
            ]
        rows.goals[top][pursuing] = obs["desired_goals"][pursuing, goal_index[pursuing]]
        reached = np.asarray(obs["reached"], dtype=bool)
        previous = state[:, self._reached_slice()] > 0
        return rows, reached & ~previous
