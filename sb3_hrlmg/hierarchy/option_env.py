"""Option-level views of a multi-goal environment, one per learner of the hierarchy.

Each learner of the hierarchy is an SB3 algorithm, which is built on an environment that defines its
observation and action spaces. These views define them:

* :class:`SelectorOptionEnv`: the selector's view: observation = the multi-goal observation, action =
  ``Discrete(n_goals)``, one step = one option;
* :class:`GoalLevelEnv`: a goal-conditioned level's view: observation =
  ``{"observation": state, "desired_goal": goal}``, action = a subgoal (upper level) or a primitive
  action (bottom level), one step = one attempt or one primitive action.

Their ``step`` is the hierarchy's option loop (owned by the algorithm, which also stores the
transitions), so calling it directly is an error; ``compute_reward`` is the level's vectorised goal
test, so the views can also be used for relabelling outside the algorithm.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_hrlmg.envs.core import GoalTest

_DRIVEN_BY_HIERARCHY = (
    "{name} is the space definition of one level of the hierarchy: its steps are taken by the "
    "algorithm's option loop (HRLMG.learn), not by calling step()/reset() directly"
)


class _OptionView(gym.Env):
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        raise RuntimeError(_DRIVEN_BY_HIERARCHY.format(name=type(self).__name__))

    def step(self, action: Any) -> Any:
        raise RuntimeError(_DRIVEN_BY_HIERARCHY.format(name=type(self).__name__))


class SelectorOptionEnv(_OptionView):
    """The selector's view: choose which of the ``n_goals`` desired goals the next option pursues.

    :param observation_space: the multi-goal environment's ``Dict`` observation space.
    """

    def __init__(self, observation_space: spaces.Dict) -> None:
        self.observation_space = observation_space
        self.action_space = spaces.Discrete(int(observation_space["reached"].n))  # type: ignore[attr-defined]


class GoalLevelEnv(_OptionView):
    """A goal-conditioned level's view.

    :param state_space: the robot state space (the multi-goal observation's ``"observation"``).
    :param goal_space: the space of the goals this level is conditioned on.
    :param action_space: what this level outputs.
    :param goal_test: the goal test of ``goal_space``.
    """

    def __init__(
        self, state_space: spaces.Box, goal_space: spaces.Box, action_space: spaces.Space, goal_test: GoalTest
    ) -> None:
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(
                    state_space.low.astype(np.float32), state_space.high.astype(np.float32), dtype=np.float32
                ),
                "desired_goal": spaces.Box(
                    goal_space.low.astype(np.float32), goal_space.high.astype(np.float32), dtype=np.float32
                ),
            }
        )
        self.action_space = action_space
        self.goal_test = goal_test

    def compute_reward(self, achieved_goal: np.ndarray, desired_goal: np.ndarray, info: Any) -> np.ndarray:
        """Sparse level reward (paper Eqs. 6-7), vectorised: 0 where reached, else -1."""
        return self.goal_test.reward(achieved_goal, desired_goal)


def episode_step_limit(venv: VecEnv) -> int:
    """The step limit the episodes of ``venv``'s (first) environment really have.

    The environment's own ``max_episode_steps`` or, when smaller, the limit of a Gymnasium
    ``TimeLimit`` around it: ``gym.make(id, max_episode_steps=50)`` adds such a wrapper and leaves
    the environment's own limit as it was, so reading only the latter would size the hierarchy for
    episodes longer than the ones it gets.

    :param venv: the algorithm's (one-environment) VecEnv.
    """
    limits = [int(venv.get_attr("max_episode_steps")[0])]
    if isinstance(venv, DummyVecEnv):
        wrapper = venv.envs[0]
        while isinstance(wrapper, gym.Wrapper):
            if isinstance(wrapper, TimeLimit):
                limits.append(int(wrapper._max_episode_steps))
            wrapper = wrapper.env
    else:  # the wrappers live in other processes: their spec records gym.make's limit
        spec = venv.get_attr("spec")[0]
        if spec is not None and spec.max_episode_steps is not None:
            limits.append(int(spec.max_episode_steps))
    return min(limits)
