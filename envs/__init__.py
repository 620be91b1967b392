"""Multi-goal navigation environments (installed as ``sb3_hrlmg.envs``).

Importing :mod:`sb3_hrlmg` registers every id below with Gymnasium: the package's five tasks, and
Gymnasium-Robotics' mazes with n goals (``sb3_hrlmg/PointMaze_Medium-v3``, ``sb3_hrlmg/AntMaze_UMaze-v5``,
..., :mod:`sb3_hrlmg.envs.robotics`), which need the ``robotics`` extra only when made.
"""

from __future__ import annotations

import gymnasium as gym

from sb3_hrlmg.defaults import ANT_MAZE_IDS, POINT_MAZE_IDS
from sb3_hrlmg.envs.core import FreeSpace, GoalSpec, GoalTest, GoalTestMode, MultiGoalTracker, Projection

#: Environment id -> entry point. Every id is versioned.
ENV_ENTRY_POINTS: dict[str, str] = {
    "AntMultiGoal-v0": "sb3_hrlmg.envs.ant:AntMultiGoalEnv",
    "AntFourRoomsMultiGoal-v0": "sb3_hrlmg.envs.ant:AntFourRoomsMultiGoalEnv",
    "PointMultiGoal-v0": "sb3_hrlmg.envs.point:PointMultiGoalEnv",
    "PointFourRoomsMultiGoal-v0": "sb3_hrlmg.envs.point:PointFourRoomsMultiGoalEnv",
    "Maze2DMultiGoal-v0": "sb3_hrlmg.envs.maze:Maze2DMultiGoalEnv",
}

#: Gymnasium-Robotics maze ids with n goals -> the maze each wraps (``n_goals=1``: the maze's own task).
#: The ids are listed once, in ``sb3_hrlmg.defaults``, beside HRL-MG's defaults for them.
ROBOTICS_ENV_IDS: dict[str, str] = {
    env_id: env_id.removeprefix("sb3_hrlmg/") for env_id in (*POINT_MAZE_IDS, *ANT_MAZE_IDS)
}


def register_envs() -> None:
    """Register every environment id with Gymnasium (idempotent).

    The step limit is applied by each environment itself (it grows with ``n_goals``), so no
    ``TimeLimit`` wrapper is registered.
    """
    for env_id, entry_point in ENV_ENTRY_POINTS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, disable_env_checker=False)
    for env_id, maze_id in ROBOTICS_ENV_IDS.items():
        if env_id not in gym.registry:
            family = "AntMazeMultiGoalEnv" if maze_id.startswith("AntMaze") else "MazeMultiGoalEnv"
            gym.register(id=env_id, entry_point=f"sb3_hrlmg.envs.robotics:{family}", kwargs={"maze_id": maze_id})


__all__ = [
    "ENV_ENTRY_POINTS",
    "ROBOTICS_ENV_IDS",
    "FreeSpace",
    "GoalSpec",
    "GoalTest",
    "GoalTestMode",
    "MultiGoalTracker",
    "Projection",
    "register_envs",
]
