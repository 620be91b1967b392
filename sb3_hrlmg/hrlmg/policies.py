"""HRL-MG's policy: the container of its learners' SB3 policies, and the selector's end goal choice."""

from __future__ import annotations

import numpy as np

from sb3_hrlmg.hierarchy.policies import HierarchyPolicy, MaskedDQN

#: The one policy of HRLMG; the name is what SB3 and the RL Zoo pass as ``policy``.
MultiInputPolicy = HierarchyPolicy


class SelectorChoice:
    """HRL-MG's end goal choice by its learned selector, as the hierarchy's policy calls it.

    Greedy over the selector's masked Q-values when ``deterministic``, else epsilon-greedy with the
    selector's current exploration rate (never a reached goal either way).

    :param selector: the selector, a :class:`~sb3_hrlmg.hierarchy.policies.MaskedDQN`.
    """

    def __init__(self, selector: MaskedDQN) -> None:
        self.selector = selector

    def __call__(self, obs: dict[str, np.ndarray], deterministic: bool) -> int:
        batch = {key: value[None] for key, value in obs.items()}  # (1, ...) per key
        return int(self.selector.predict(batch, deterministic=deterministic)[0][0])


__all__ = ["HierarchyPolicy", "MultiInputPolicy", "SelectorChoice"]
