"""Point-mass twins of the ant tasks: the same arenas, goal sampling and goal test, cheap physics."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from sb3_hrlmg.envs import core
from sb3_hrlmg.envs.arenas import Arena
from sb3_hrlmg.envs.mjcf import MODELS, PointBody
from sb3_hrlmg.envs.mujoco_multigoal import MujocoMultiGoalEnv


class _PointEnvBase(MujocoMultiGoalEnv):
    body: ClassVar[PointBody]

    def _build_goal_spec(self, goal_test: core.GoalTest) -> core.GoalSpec:
        low = np.array(self.arena.interior_low, dtype=np.float64)
        high = np.array(self.arena.interior_high, dtype=np.float64)
        space = spaces.Box(low, high, dtype=np.float64)
        # The clip keeps phi(s) inside the goal space; the point's centre never leaves the interior
        # (walls), so it changes no goal-test outcome.
        projection = core.Projection((0, 1), low, high)
        return core.GoalSpec(
            goal_space=space,
            goal_projection=projection,
            goal_test=goal_test,
            subgoal_space=space,
            subgoal_projection=projection,
            subgoal_test=goal_test,
        )

    def _state_dim(self) -> int:
        return 4

    def _initial_state(self, start_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return np.array(start_xy, dtype=np.float64), np.zeros(2)

    def _marker_height(self) -> float:
        return self.body.radius


class PointMultiGoalEnv(_PointEnvBase):
    """Point Reacher, multi-goal (``PointMultiGoal-v0``): a point mass in the open Ant Reacher arena.

    Not in the paper: a fast twin of ``AntMultiGoal-v0`` with the same arena, goal sampling and
    goal test, so that every learner can be shown to learn in minutes on a CPU.

    * Dynamics: a sphere (radius 0.25, mass 0.25) on damped slide joints x and y, 2-D force action
      in [-1, 1]^2 (gear 2), 2 substeps of 0.05 s per action; top speed 0.2 per action, so that it
      crosses the 20-unit arena in about 100 actions (103 measured). It collides with the walls.
    * Observation ``Dict``: ``observation`` (x, y, vx, vy); ``achieved_goal`` (x, y);
      ``desired_goals`` ``(n_goals, 2)``; ``reached`` ``MultiBinary(n_goals)``.
    * Arena: interior [-11.75, 11.75]^2; start and goals (x, y) ~ U[-9.5, 9.5]^2, every goal at
      least 8 from the start and more than twice the threshold from the other goals.
    * Goal test: box, threshold (0.5, 0.5) (or Euclidean, radius 0.5).
    * Subgoal space: (x, y) over the interior with the end-goal test, since the point's state has
      no other quantity worth proposing (its velocity settles within a few actions).
    * Reward 1.0 when all goals are reached (terminated), else 0.0; step limit 200 per goal (twice
      the crossing time, room for a detour between goals).

    :param n_goals: number of desired goals per episode (1 to the arena's capacity, 80 by default).
    :param max_episode_steps: step limit; ``None`` gives 200 x ``n_goals``.
    :param goal_test: ``"box"`` or ``"euclidean"``.
    :param goal_threshold: override of the goal threshold (scalar or per dimension).
    :param n_subgoal_markers: number of green subgoal markers (``set_subgoal_markers``).
    :param render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
    :param width: width of rendered images.
    :param height: height of rendered images.
    :param camera_name: rendering camera, ``"top"`` (top-down) by default.
    :param camera_id: rendering camera id (instead of ``camera_name``).
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}
    model_file: ClassVar[str] = "point_reacher.xml"
    arena: ClassVar[Arena] = MODELS["point_reacher.xml"][1]
    body: ClassVar[PointBody] = MODELS["point_reacher.xml"][0]  # type: ignore[assignment]
    single_goal_max_steps: ClassVar[int] = 200
    default_goal_threshold: ClassVar[tuple[float, ...]] = (0.5, 0.5)


class PointFourRoomsMultiGoalEnv(_PointEnvBase):
    """Point Four Rooms, multi-goal (``PointFourRoomsMultiGoal-v0``): a point mass in the four rooms.

    Not in the paper: a fast twin of ``AntFourRoomsMultiGoal-v0`` (same arena, sampling and goal
    test), with the dynamics of :class:`PointMultiGoalEnv`.

    * Observation ``Dict``: ``observation`` (x, y, vx, vy); ``achieved_goal`` (x, y);
      ``desired_goals`` ``(n_goals, 2)``; ``reached`` ``MultiBinary(n_goals)``.
    * Arena: interior [-8, 8]^2, four rooms (quadrants 0 = (+, +), 1 = (-, +), 2 = (-, -),
      3 = (+, -)) joined by 3-wide doorways. The start is in a uniform room, each goal in one of the
      three other rooms, (x, y) ~ U[3, 6.5]^2 with the room's signs; goals pairwise distinct.
    * Goal test: box, threshold (0.4, 0.4) (or Euclidean, radius 0.4). Subgoal space: (x, y) over
      the interior with the end-goal test.
    * Reward 1.0 when all goals are reached (terminated), else 0.0; step limit 300 per goal (a trip
      between opposite rooms through two doorways is about 25 units, 125 actions).

    :param n_goals: number of desired goals per episode (1 to the arena's capacity, 37 by default).
    :param max_episode_steps: step limit; ``None`` gives 300 x ``n_goals``.
    :param goal_test: ``"box"`` or ``"euclidean"``.
    :param goal_threshold: override of the goal threshold (scalar or per dimension).
    :param n_subgoal_markers: number of green subgoal markers (``set_subgoal_markers``).
    :param render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
    :param width: width of rendered images.
    :param height: height of rendered images.
    :param camera_name: rendering camera, ``"top"`` (top-down) by default.
    :param camera_id: rendering camera id (instead of ``camera_name``).
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 10}
    model_file: ClassVar[str] = "point_four_rooms.xml"
    arena: ClassVar[Arena] = MODELS["point_four_rooms.xml"][1]
    body: ClassVar[PointBody] = MODELS["point_four_rooms.xml"][0]  # type: ignore[assignment]
    single_goal_max_steps: ClassVar[int] = 300
    default_goal_threshold: ClassVar[tuple[float, ...]] = (0.4, 0.4)


__all__ = ["PointFourRoomsMultiGoalEnv", "PointMultiGoalEnv"]
