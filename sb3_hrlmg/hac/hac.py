"""Hierarchical Actor-Critic (HAC), the baseline HRL-MG is compared with."""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.type_aliases import GymEnv

from sb3_hrlmg.hierarchy.algorithm import HierarchicalAlgorithm
from sb3_hrlmg.hierarchy.levels import GoalLevel
from sb3_hrlmg.hierarchy.selectors import first_unreached


class HAC(HierarchicalAlgorithm):
    """Hierarchical Actor-Critic (HAC), 2 or 3 levels, on the package's multi-goal tasks.

    Levy, Konidaris, Platt & Saenko, "Learning Multi-Level Hierarchies with Hindsight", ICLR 2019
    (https://arxiv.org/abs/1712.00948). Every level is a goal-conditioned DDPG learner with
    hindsight goal and action transitions and subgoal testing; the top level is conditioned on the
    end goal and runs until it is reached or the episode ends, each level below takes at most
    ``horizon`` actions per goal. It composes the same level components as HRL-MG's actuator
    (:class:`~sb3_hrlmg.hierarchy.actuator.GoalHierarchy`). On a multi-goal task the end goal is the
    first unreached goal in the environment's listed order; there is no learned goal selection.

    Defaults follow the HAC ant tasks: 3 x 64 networks, Adam 1e-3, gamma 0.98, critics bounded to
    ``[-horizon, 0]``, 30% random actions else 0.2 Gaussian noise, subgoal testing rate 0.3 with
    penalty ``-horizon``, 40 updates of batch 1024 per level after every episode. The reference code
    used HAC's sigmoid-bounded critic and no target networks: ``critic_bound_mode="sigmoid"`` and
    ``tau=1.0`` reproduce that; the defaults here are this package's (target clipping, tau 0.05).

    :param env: the multi-goal environment (an id or an instance); ``None`` only when loading.
    :param policy: "MultiInputPolicy" (the container of the levels' SB3 policies; ``HAC("MultiInputPolicy",
        env)`` works too).
    :param n_levels: 2 or 3 goal levels; the root of the default ``horizon`` (8 on the Ant reacher
        with 3 levels, where the reference used 10).
    :param kwargs: the arguments every hierarchy shares: the levels' settings, by keyword (``tau=1.0``)
        or as ``actuator_settings=`` (:class:`~sb3_hrlmg.hierarchy.settings.ActuatorSettings`), and SB3's
        (:class:`~sb3_hrlmg.hierarchy.algorithm.HierarchicalAlgorithm`).
    """

    def __init__(
        self,
        env: GymEnv | str | None = None,
        policy: str | type = "MultiInputPolicy",
        n_levels: int = 2,
        **kwargs: Any,
    ) -> None:
        if n_levels not in (2, 3):
            raise ValueError(f"n_levels must be 2 or 3, got {n_levels}")
        self.n_levels = n_levels
        super().__init__(env, policy, **kwargs)

    def _setup_model(self) -> None:
        self._prepare_setup()
        names = [f"level{index}" for index in range(self.n_levels)]
        self._build_actuator(names, seed_offsets=[index + 1 for index in range(self.n_levels)], top_limit=None)

    # ------------------------------------------------------------- hooks
    def _goal_levels(self) -> dict[str, GoalLevel]:
        return {f"level{i}": getattr(self, f"level{i}") for i in range(self.n_levels)}

    def _choose_end_goal(self, obs: dict[str, np.ndarray], deterministic: bool) -> int:
        return first_unreached(obs)

    def _train_learners(self) -> None:
        self._train_levels(self._goal_levels().values())

    @property
    def _actuator_depth(self) -> int:
        return self.n_levels
