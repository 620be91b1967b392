"""The hierarchy's networks, gathered in one module for saving and inspection."""

from __future__ import annotations

from stable_baselines3.common.policies import BasePolicy
from torch import nn


class HierarchyPolicy(nn.Module):
    """Container of the three learners' SB3 policies: ``selector``, ``upper`` and ``bottom``.

    It holds no parameters of its own; ``state_dict()`` of it is the whole hierarchy's weights.

    :param selector: the selector's DQN policy.
    :param upper: the actuator's upper level policy (subgoals).
    :param bottom: the actuator's bottom level policy (primitive actions).
    """

    def __init__(self, selector: BasePolicy, upper: BasePolicy, bottom: BasePolicy) -> None:
        super().__init__()
        self.selector = selector
        self.upper = upper
        self.bottom = bottom


#: The one policy of HRLMG; the name is what SB3 and the RL Zoo pass as ``policy``.
MultiInputPolicy = HierarchyPolicy
