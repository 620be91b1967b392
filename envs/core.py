"""What every multi-goal environment of the package shares.

The observation layout (the same for all five environments) is a ``Dict`` space:

* ``"observation"``: the robot state, shape ``(state_dim,)``;
* ``"achieved_goal"``: the goal projection phi(state), shape ``(goal_dim,)``;
* ``"desired_goals"``: all n desired goals, shape ``(n_goals, goal_dim)``, fixed for the episode;
* ``"reached"``: which desired goals are already reached, ``MultiBinary(n_goals)``.

:data:`MULTI_GOAL_KEYS` names these keys and :func:`check_multi_goal_space` checks a space for them;
:func:`goal_reward` is the sparse goal-conditioned reward every learner stores and relabels with.

Each environment declares what a goal-conditioned learner needs in one place, its
:class:`GoalSpec` (``env.unwrapped.goal_spec``): the goal projection and goal test, and the subgoal
space, projection and test for the level that proposes subgoals. Learners read them from there.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from gymnasium import spaces

#: the keys of the package's multi-goal observation layout (see the module docstring)
MULTI_GOAL_KEYS = ("observation", "achieved_goal", "desired_goals", "reached")


def check_multi_goal_space(space: spaces.Space, user: str, hint: str = "") -> spaces.Dict:
    """``space`` itself when it has the multi-goal layout (every key of :data:`MULTI_GOAL_KEYS`), else a ValueError.

    :param space: an observation space.
    :param user: who needs the layout, for the message (e.g. "HRLMG").
    :param hint: appended to the message.
    """
    if not isinstance(space, spaces.Dict) or any(key not in space.spaces for key in MULTI_GOAL_KEYS):
        raise ValueError(
            f"{user} needs the multi-goal observation layout (a Dict with keys {MULTI_GOAL_KEYS}); got {space}{hint}"
        )
    return space


def goal_reward(reached: np.ndarray | bool) -> np.ndarray:
    """The sparse goal-conditioned reward (paper Eqs. 6-7, HER's convention): 0 where reached, -1 elsewhere.

    :param reached: whether the goal is reached, a bool or an array of any shape.
    :return: float32 rewards of the same shape.
    """
    return np.asarray(reached, dtype=np.float32) - 1.0


class GoalTestMode(str, Enum):
    """How a goal test compares an achieved goal with a desired one."""

    #: ``|achieved_j - desired_j| <= threshold_j`` for every dimension j (the HAC tasks).
    BOX = "box"
    #: ``||achieved - desired||_2 <= threshold[0]`` (the paper's epsilon test).
    EUCLIDEAN = "euclidean"


@dataclass(frozen=True, eq=False)
class GoalTest:
    """A vectorised goal test.

    :param threshold: per-dimension thresholds, shape ``(goal_dim,)``. In Euclidean mode only the
        first entry (the radius epsilon) is used.
    :param mode: box or Euclidean comparison.
    """

    threshold: np.ndarray
    mode: GoalTestMode = GoalTestMode.BOX

    def __post_init__(self) -> None:
        threshold = np.asarray(self.threshold, dtype=np.float64).reshape(-1)
        if threshold.size == 0 or np.any(threshold <= 0) or not np.all(np.isfinite(threshold)):
            raise ValueError(f"goal threshold must be positive and finite in every dimension, got {threshold}")
        threshold.setflags(write=False)
        object.__setattr__(self, "threshold", threshold)
        object.__setattr__(self, "mode", GoalTestMode(self.mode))

    @property
    def goal_dim(self) -> int:
        return int(self.threshold.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, GoalTest):
            return NotImplemented
        return self.mode is other.mode and np.array_equal(self.threshold, other.threshold)

    def __hash__(self) -> int:
        return hash((self.mode, self.threshold.tobytes()))

    def __call__(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """Test achieved goals against desired goals.

        Broadcasts over leading dimensions: ``achieved`` of shape ``(..., goal_dim)`` against
        ``desired`` of shape ``(..., goal_dim)`` gives a boolean array of shape ``(...)``.
        """
        diff = np.abs(np.asarray(achieved) - np.asarray(desired))
        if self.mode is GoalTestMode.BOX:
            return np.all(diff <= self.threshold, axis=-1)
        return np.sqrt(np.sum(diff * diff, axis=-1)) <= self.threshold[0]

    def reward(self, achieved: np.ndarray, desired: np.ndarray) -> np.ndarray:
        """:func:`goal_reward` of this test: 0 where ``achieved`` reaches ``desired``, else -1 (float32)."""
        return goal_reward(self(achieved, desired))

    def distinct(self, goal_a: np.ndarray, goal_b: np.ndarray) -> np.ndarray:
        """Whether no achieved goal can satisfy both goals at once (goals kept apart).

        Two goals are distinct when they are more than twice the threshold apart: in at least one
        dimension for the box test, in Euclidean distance for the epsilon test. Broadcasts like
        :meth:`__call__`.
        """
        diff = np.abs(np.asarray(goal_a) - np.asarray(goal_b))
        if self.mode is GoalTestMode.BOX:
            return np.any(diff > 2.0 * self.threshold, axis=-1)
        return np.sqrt(np.sum(diff * diff, axis=-1)) > 2.0 * self.threshold[0]


@dataclass(frozen=True, eq=False)
class Projection:
    """A map from the robot state to a goal space: selected state entries, clipped.

    ``project(state) = clip(state[..., indices], low, high)``; declarative so that it pickles and
    works on batches of any leading shape.

    :param indices: which state entries make up the goal, in order.
    :param low: lower clip per goal dimension (``-inf`` for none).
    :param high: upper clip per goal dimension (``+inf`` for none).
    """

    indices: tuple[int, ...]
    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        low = np.asarray(self.low, dtype=np.float64).reshape(-1)
        high = np.asarray(self.high, dtype=np.float64).reshape(-1)
        if not (len(self.indices) == low.size == high.size):
            raise ValueError("Projection indices, low and high must have the same length")
        low.setflags(write=False)
        high.setflags(write=False)
        object.__setattr__(self, "indices", tuple(int(i) for i in self.indices))
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Projection):
            return NotImplemented
        return (
            self.indices == other.indices
            and np.array_equal(self.low, other.low)
            and np.array_equal(self.high, other.high)
        )

    def __hash__(self) -> int:
        return hash((self.indices, self.low.tobytes(), self.high.tobytes()))

    @classmethod
    def select(cls, indices: tuple[int, ...]) -> Projection:
        """A projection that selects state entries without clipping."""
        n = len(indices)
        return cls(indices, np.full(n, -np.inf), np.full(n, np.inf))

    def __call__(self, state: np.ndarray) -> np.ndarray:
        """``state`` of shape ``(..., state_dim)`` to goals of shape ``(..., goal_dim)``."""
        return np.clip(np.asarray(state)[..., list(self.indices)], self.low, self.high)


@dataclass(frozen=True, eq=False)
class FreeSpace:
    """Where a subgoal may lie in a world with obstacles: a union of axis-aligned boxes over some of the
    subgoal's entries (a maze's free cells in (x, y)).

    :meth:`nearest` moves a subgoal whose entries lie outside every box to the nearest point of the
    nearest box (the other entries unchanged), what ``free_space_subgoals=True`` of the hierarchies does
    with each proposal before the level below pursues it. Declarative, so that it pickles and compares.

    :param indices: the subgoal entries the boxes bound, in order (e.g. ``(0, 1)``: x and y).
    :param low: ``(n_boxes, len(indices))``: each box's lower corner.
    :param high: ``(n_boxes, len(indices))``: each box's upper corner (at least ``low``).
    """

    indices: tuple[int, ...]
    low: np.ndarray
    high: np.ndarray

    def __post_init__(self) -> None:
        indices = tuple(int(i) for i in self.indices)
        low = np.array(self.low, dtype=np.float64, ndmin=2)
        high = np.array(self.high, dtype=np.float64, ndmin=2)
        if not indices or len(set(indices)) != len(indices) or min(indices) < 0:
            raise ValueError(f"FreeSpace indices must be distinct subgoal entries >= 0, got {self.indices!r}")
        if low.shape != high.shape or low.shape[0] < 1 or low.shape[1] != len(indices):
            raise ValueError(
                f"FreeSpace low and high must both be (n_boxes >= 1, {len(indices)}), got {low.shape} and {high.shape}"
            )
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low <= high)):
            raise ValueError("FreeSpace boxes must be finite with low <= high in every entry")
        low.setflags(write=False)
        high.setflags(write=False)
        object.__setattr__(self, "indices", indices)
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FreeSpace):
            return NotImplemented
        same_boxes = np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high)
        return self.indices == other.indices and same_boxes

    def __hash__(self) -> int:
        return hash((self.indices, self.low.tobytes(), self.high.tobytes()))

    def contains(self, subgoals: np.ndarray) -> np.ndarray:
        """Whether each of ``subgoals`` ``(..., subgoal_dim)`` lies in some box: ``(...)`` bool."""
        points = np.asarray(subgoals, dtype=np.float64)[..., list(self.indices)][..., None, :]  # (..., 1, k)
        return np.any(np.all((points >= self.low) & (points <= self.high), axis=-1), axis=-1)

    def nearest(self, subgoals: np.ndarray) -> np.ndarray:
        """``subgoals`` ``(..., subgoal_dim)`` with the bounded entries moved to the nearest point of the
        nearest box (Euclidean over those entries): a subgoal inside a box is returned unchanged."""
        subgoals = np.asarray(subgoals, dtype=np.float64)
        columns = list(self.indices)
        points = subgoals[..., columns]  # (..., k)
        candidates = np.clip(points[..., None, :], self.low, self.high)  # (..., n_boxes, k): each box's nearest point
        distances = np.sum((candidates - points[..., None, :]) ** 2, axis=-1)  # (..., n_boxes)
        best = np.argmin(distances, axis=-1)[..., None, None]  # (..., 1, 1)
        moved = subgoals.copy()
        moved[..., columns] = np.take_along_axis(candidates, best, axis=-2)[..., 0, :]
        return moved


@dataclass(frozen=True)
class GoalSpec:
    """Everything a goal-conditioned learner needs to know about an environment.

    :param goal_space: bounds of the end goals (what the selector chooses among).
    :param goal_projection: phi, state to achieved end goal.
    :param goal_test: the end-goal test, used by ``step`` and by relabelling.
    :param subgoal_space: bounds of the subgoals a higher level may propose.
    :param subgoal_projection: state to achieved subgoal.
    :param subgoal_test: the subgoal test.
    :param subgoal_cells: for a grid world, the subgoals a higher level may propose as a finite set,
        ``(n_cells, subgoal_dim)`` (the maze's free cells); ``None`` for a continuous subgoal space.
        Algorithms may then propose subgoals with a discrete (DQN) level over these cells.
    :param subgoal_free_space: for a continuous subgoal space with obstacles, where a subgoal may lie
        (:class:`FreeSpace`: the Gymnasium-Robotics mazes' free cells); ``None``: anywhere in
        ``subgoal_space``. The hierarchies' ``free_space_subgoals=True`` moves proposals into it.
    """

    goal_space: spaces.Box
    goal_projection: Projection
    goal_test: GoalTest
    subgoal_space: spaces.Box
    subgoal_projection: Projection
    subgoal_test: GoalTest
    subgoal_cells: np.ndarray | None = field(default=None, compare=False)
    subgoal_free_space: FreeSpace | None = field(default=None, compare=False)

    @property
    def goal_dim(self) -> int:
        return int(self.goal_space.shape[0])

    @property
    def subgoal_dim(self) -> int:
        return int(self.subgoal_space.shape[0])


def make_goal_test(
    default_threshold: np.ndarray, mode: str | GoalTestMode, threshold: float | np.ndarray | None
) -> GoalTest:
    """Build the goal test from an environment's keyword arguments, with a clear error.

    ``threshold=None`` keeps the environment's default; in Euclidean mode the default radius is the
    first (x) entry of the default box threshold.
    """
    try:
        mode = GoalTestMode(mode)
    except ValueError:
        accepted = [m.value for m in GoalTestMode]
        raise ValueError(f"goal_test must be one of {accepted}, got {mode!r}") from None
    default = np.asarray(default_threshold, dtype=np.float64)
    if threshold is None:
        values = default if mode is GoalTestMode.BOX else np.full_like(default, default[0])
    else:
        given = np.asarray(threshold)
        goal_dim = default.shape[0]
        if (
            given.dtype.kind not in "iuf"  # a bool is no distance, nor a string
            or given.shape not in ((), (goal_dim,))
            or np.any(given <= 0)
            or not np.all(np.isfinite(given))
        ):
            raise ValueError(
                f"goal_threshold must be one positive finite number or {goal_dim} of them (one per goal "
                f"dimension), got {threshold!r}"
            )
        values = np.broadcast_to(given.astype(np.float64), default.shape).copy()
    return GoalTest(values, mode)


def check_n_goals(n_goals: int, max_goals: int) -> int:
    """Validate ``n_goals`` against what an arena can hold apart."""
    if isinstance(n_goals, bool) or not isinstance(n_goals, int | np.integer):
        raise ValueError(f"n_goals must be an integer in [1, {max_goals}], got {n_goals!r}")
    if not 1 <= n_goals <= max_goals:
        raise ValueError(
            f"n_goals must be in [1, {max_goals}] for this arena (goals are kept more than twice the "
            f"goal threshold apart), got {n_goals}"
        )
    return int(n_goals)


def check_max_episode_steps(max_episode_steps: int | None, default: int) -> int:
    """Validate the step limit; ``None`` gives the default (the single-goal limit times n_goals)."""
    if max_episode_steps is None:
        return default
    if isinstance(max_episode_steps, bool) or not isinstance(max_episode_steps, int | np.integer):
        raise ValueError(f"max_episode_steps must be a positive integer or None, got {max_episode_steps!r}")
    if max_episode_steps < 1:
        raise ValueError(f"max_episode_steps must be >= 1 (or None for the default), got {max_episode_steps}")
    return int(max_episode_steps)


def multi_goal_observation_space(
    state_space: spaces.Box, goal_space: spaces.Box, n_goals: int, dtype: type = np.float64
) -> spaces.Dict:
    """The package's one observation layout (see the module docstring)."""
    goal_low: np.ndarray = np.broadcast_to(goal_space.low, (n_goals, goal_space.shape[0])).astype(dtype)
    goal_high: np.ndarray = np.broadcast_to(goal_space.high, (n_goals, goal_space.shape[0])).astype(dtype)
    return spaces.Dict(
        {
            "observation": state_space,
            "achieved_goal": spaces.Box(goal_space.low.astype(dtype), goal_space.high.astype(dtype), dtype=dtype),
            "desired_goals": spaces.Box(goal_low, goal_high, dtype=dtype),
            "reached": spaces.MultiBinary(n_goals),
        }
    )


class MultiGoalTracker:
    """Episode bookkeeping of the desired goals: which are reached, and when.

    Holds the goals of the current episode and their reached mask, applies the environment's goal
    test after every step and builds the ``info`` entries. Shared by every environment so that the
    transition rules are written once:

    * a goal is reached the first time the achieved goal passes its test, whichever goal the agent
      was heading for (several goals may be reached on one step);
    * the episode terminates on the step on which the last goal is reached.

    :param goal_test: the environment's end-goal test.
    :param n_goals: number of desired goals per episode.
    """

    def __init__(self, goal_test: GoalTest, n_goals: int) -> None:
        self.goal_test = goal_test
        self.n_goals = n_goals
        self.goals = np.zeros((n_goals, goal_test.goal_dim), dtype=np.float64)
        self.reached = np.zeros(n_goals, dtype=np.int8)
        self.n_reached = 0

    def reset(self, goals: np.ndarray) -> None:
        self.goals = np.array(goals, dtype=np.float64).reshape(self.n_goals, self.goal_test.goal_dim)
        self.reached = np.zeros(self.n_goals, dtype=np.int8)
        self.n_reached = 0

    def update(self, achieved_goal: np.ndarray) -> np.ndarray:
        """Mark the goals that ``achieved_goal`` reaches; return the newly reached mask ``(n_goals,)``."""
        newly = self.goal_test(achieved_goal, self.goals) & (self.reached == 0)
        if newly.any():
            self.reached[newly] = 1
            self.n_reached = int(self.reached.sum())
        return newly

    @property
    def all_reached(self) -> bool:
        return self.n_reached == self.n_goals

    def info(self, newly_reached: np.ndarray) -> dict[str, Any]:
        """The ``info`` entries every environment reports."""
        return {
            "is_success": self.all_reached,
            "goals_reached": self.n_reached,
            "newly_reached": newly_reached,
        }
