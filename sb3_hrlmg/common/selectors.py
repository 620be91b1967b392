"""Non-learning rules that choose which desired goal to pursue next.

HAC's multi-goal use takes the goals in the environment's listed order; the nearest unreached goal is
the greedy reference. Both read one unbatched multi-goal observation and never pick a reached goal
(while one is left).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np


def first_unreached(obs: dict[str, np.ndarray]) -> int:
    """The first unreached goal in the environment's listed order (0 when all are reached)."""
    unreached = np.flatnonzero(np.asarray(obs["reached"]) == 0)
    return int(unreached[0]) if unreached.size else 0


def nearest_unreached(obs: dict[str, np.ndarray]) -> int:
    """The unreached goal closest (Euclidean, in goal space) to the achieved goal."""
    distances = np.linalg.norm(np.asarray(obs["desired_goals"]) - np.asarray(obs["achieved_goal"]), axis=-1)
    distances = np.where(np.asarray(obs["reached"]) == 0, distances, np.inf)
    return int(np.argmin(distances))


#: the rules by name, as HRLMG's ``selector`` argument takes them
REFERENCE_SELECTORS: dict[str, Callable[[dict[str, np.ndarray]], int]] = {
    "listed": first_unreached,
    "nearest": nearest_unreached,
}
