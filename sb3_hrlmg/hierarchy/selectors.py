"""Non-learning rules that choose which desired goal to pursue next.

HAC's multi-goal use takes the goals in the environment's listed order; the nearest unreached goal is
the greedy reference. Both read one unbatched multi-goal observation and never pick a reached goal
(while one is left). :func:`first_unreached_goal` is the package's one "first unreached goal in
listed order" rule, also used by the flat goal-env view and tabular Q-learning.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: a rule over one unbatched multi-goal observation: the index of the goal to pursue next
GoalRule = Callable[[dict[str, np.ndarray]], int]


def first_unreached_goal(reached: np.ndarray) -> np.ndarray:
    """The first unreached goal in the environment's listed order, over the last axis of ``reached``.

    When every goal is reached the answer is the **last** goal (index ``n_goals - 1``). Every goal
    reached means the episode has terminated, so nothing acts on this answer; it only fills the
    bookkeeping of a terminal step: the flat goal-env view's target in its terminal observation and
    Q-learning's tabular state of a terminal observation. The last goal is chosen because it is a
    valid index (``desired_goals[i]`` never fails, no sentinel to check) and because a pursuit in
    listed order usually ends on it: then it is the goal just reached, and the target does not move
    on the terminal step.

    :param reached: the reached mask, 0/1 of shape ``(..., n_goals)`` with ``n_goals >= 1``: one
        observation's ``"reached"`` or a batch of them.
    :return: int64 goal indices of shape ``reached.shape[:-1]`` (0-d for one mask: ``int()`` it).
    """
    unreached = np.asarray(reached) == 0  # (..., n_goals)
    last = unreached.shape[-1] - 1
    return np.where(unreached.any(axis=-1), unreached.argmax(axis=-1), last).astype(np.int64)


def first_unreached(obs: dict[str, np.ndarray]) -> int:
    """The first unreached goal in listed order (:func:`first_unreached_goal`: the last goal when all are reached)."""
    return int(first_unreached_goal(obs["reached"]))


def nearest_unreached(obs: dict[str, np.ndarray]) -> int:
    """The unreached goal closest (Euclidean, in goal space) to the achieved goal; the last goal when
    all are reached (the answer of :func:`first_unreached_goal`)."""
    unreached = np.asarray(obs["reached"]) == 0  # (n_goals,)
    if not unreached.any():
        return int(unreached.shape[-1] - 1)
    distances = np.linalg.norm(np.asarray(obs["desired_goals"]) - np.asarray(obs["achieved_goal"]), axis=-1)
    return int(np.argmin(np.where(unreached, distances, np.inf)))


#: the rules by name, as HRLMG's ``selector`` argument takes them
REFERENCE_SELECTORS: dict[str, GoalRule] = {
    "listed": first_unreached,
    "nearest": nearest_unreached,
}


class RuleChoice:
    """A hierarchy's end goal choice by a fixed rule, as its policy calls it: ``choice(obs, deterministic)``.

    A rule does not explore, so ``deterministic`` changes nothing.

    :param rule: the rule (:func:`first_unreached`, :func:`nearest_unreached`, ...).
    """

    def __init__(self, rule: GoalRule) -> None:
        self.rule = rule

    def __call__(self, obs: dict[str, np.ndarray], deterministic: bool) -> int:
        return self.rule(obs)

    def __repr__(self) -> str:
        return f"RuleChoice({self.rule.__name__})"
