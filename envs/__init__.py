"""Multi-goal navigation environments (installed as ``sb3_hrlmg.envs``).

Importing :mod:`sb3_hrlmg` registers every id below with Gymnasium.
"""

from __future__ import annotations

import gymnasium as gym

from sb3_hrlmg.envs.core import GoalSpec, GoalTest, GoalTestMode, MultiGoalTracker, Projection

#: Environment id -> entry point. Every id is versioned.
ENV_ENTRY_POINTS: dict[str, str] = {
    "AntMultiGoal-v0": "sb3_hrlmg.envs.ant:AntMultiGoalEnv",
    "AntFourRoomsMultiGoal-v0": "sb3_hrlmg.envs.ant:AntFourRoomsMultiGoalEnv",
    "PointMultiGoal-v0": "sb3_hrlmg.envs.point:PointMultiGoalEnv",
    "PointFourRoomsMultiGoal-v0": "sb3_hrlmg.envs.point:PointFourRoomsMultiGoalEnv",
    "Maze2DMultiGoal-v0": "sb3_hrlmg.envs.maze:Maze2DMultiGoalEnv",
}


def register_envs() -> None:
    """Register every environment id with Gymnasium (idempotent).

    The step limit is applied by each environment itself (it grows with ``n_goals``), so no
    ``TimeLimit`` wrapper is registered.
    """
    for env_id, entry_point in ENV_ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, disable_env_checker=False)


__all__ = [
    "ENV_ENTRY_POINTS",
    "GoalSpec",
    "GoalTest",
    "GoalTestMode",
    "MultiGoalTracker",
    "Projection",
    "register_envs",
]
