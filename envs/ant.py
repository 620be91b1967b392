"""The ant tasks of the paper (the HAC Ant Reacher and Ant Four Rooms), with n goals."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from sb3_hrlmg.envs import core
from sb3_hrlmg.envs.arenas import Arena
from sb3_hrlmg.envs.mjcf import MODELS, AntBody
from sb3_hrlmg.envs.mujoco_multigoal import MujocoMultiGoalEnv

#: Initial ankle angles (rad) of legs 1..4; hips start at 0.
_ANKLES = np.array([1.0, -1.0, -1.0, 1.0])
_TORSO_Z = 0.55
#: Upper bound of the goal space's z (phi is clipped there; goals are drawn in [0.45, 0.55]).
_GOAL_Z_HIGH = 2.0
_SPEED_BOUND = 3.0


class _AntEnvBase(MujocoMultiGoalEnv):
    body: ClassVar[AntBody]
    default_subgoal_threshold: ClassVar[tuple[float, ...]]

    def __init__(self, *args: Any, terminate_on_fall: bool = False, **kwargs: Any) -> None:
        self.set_terminate_on_fall(terminate_on_fall)
        super().__init__(*args, **kwargs)

    def set_terminate_on_fall(self, terminate_on_fall: bool) -> None:
        """Whether later episodes end on the step the ant falls over (the constructor's argument).

        What ``HRLMG(..., terminate_on_fall=True)`` calls on its training environments through
        ``VecEnv.env_method``, so that a model can train so on an environment made without it.
        """
        if not isinstance(terminate_on_fall, bool | np.bool_):
            raise ValueError(f"terminate_on_fall must be True or False, got {terminate_on_fall!r}")
        self.terminate_on_fall = bool(terminate_on_fall)

    def step(  # type: ignore[override]
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = super().step(action)
        if self.terminate_on_fall and info["fell_over"] and not terminated:
            # a fallen ant cannot get up: the rest of the episode could only fail
            terminated = True
            self._needs_reset = True
        return obs, reward, terminated, truncated, info

    def _build_goal_spec(self, goal_test: core.GoalTest) -> core.GoalSpec:
        (lx, ly), (hx, hy) = self.arena.interior_low, self.arena.interior_high
        goal_space = spaces.Box(np.array([lx, ly, 0.0]), np.array([hx, hy, _GOAL_Z_HIGH]), dtype=np.float64)
        v = _SPEED_BOUND
        subgoal_space = spaces.Box(np.array([lx, ly, 0.0, -v, -v]), np.array([hx, hy, 1.0, v, v]), dtype=np.float64)
        # State = qpos (15) + qvel (14): torso x, y, z are entries 0-2, its world-frame linear
        # velocity vx, vy entries 15-16. Both projections clip to their space: for the subgoal
        # this is min(z, 1) and the +-3 velocity clip; every other clip bound lies beyond what the
        # torso reaches inside the walls, so no goal-test outcome changes.
        return core.GoalSpec(
            goal_space=goal_space,
            goal_projection=core.Projection((0, 1, 2), goal_space.low, goal_space.high),
            goal_test=goal_test,
            subgoal_space=subgoal_space,
            subgoal_projection=core.Projection((0, 1, 2, 15, 16), subgoal_space.low, subgoal_space.high),
            subgoal_test=core.GoalTest(np.array(self.default_subgoal_threshold)),
        )

    def _state_dim(self) -> int:
        return 29

    def _initial_state(self, start_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        qpos = np.zeros(15)
        qpos[:2] = start_xy
        qpos[2] = _TORSO_Z
        qpos[3] = 1.0  # identity quaternion (w, x, y, z)
        qpos[8::2] = _ANKLES  # legs 1..4: (hip, ankle) pairs from entry 7
        return qpos, np.zeros(14)

    def _goal_extra_range(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        return (0.45,), (0.55,)

    def _marker_height(self) -> float:
        return 0.5

    def _add_info(self, info: dict[str, Any]) -> None:
        # z-component of the torso's up axis from its quaternion (w, x, y, z): 1 - 2 (x^2 + y^2).
        qx, qy = self.data.qpos[4], self.data.qpos[5]
        info["fell_over"] = bool(1.0 - 2.0 * (qx * qx + qy * qy) < 0.0)


class AntMultiGoalEnv(_AntEnvBase):
    """Ant Reacher, multi-goal (``AntMultiGoal-v0``): the HAC Ant Reacher task with n goals.

    Paper: Yan, Luo & Xu, "Hierarchical reinforcement learning for handling sparse rewards in
    multi-goal navigation", Artificial Intelligence Review 57:156 (2024); task from HAC
    (Levy et al., ICLR 2019, https://arxiv.org/abs/1712.00948).

    * Arena: interior [-11.75, 11.75]^2, walls 0.8 high; start and goals (x, y) ~ U[-9.5, 9.5]^2,
      every goal at least 8 from the start and more than twice the threshold from the other goals.
    * Goal test: box, end-goal threshold (0.5, 0.5, 0.2) (or Euclidean, radius 0.5); subgoal
      threshold (0.5, 0.5, 0.2, 0.5, 0.5); subgoal bounds x, y in [-11.75, 11.75], z in [0, 1],
      vx, vy in [-3, 3]. Motor gear 16. Step limit 500 per goal.
    * Dynamics (HAC ant, Gymnasium ant geometry): RK4, timestep 0.02 s, 15 substeps per action
      (0.3 s); 8 motors (legs 1..4, hip then ankle) with actions in [-1, 1]^8. The episode starts
      at torso (x, y, 0.55), identity orientation, hips 0, ankles (1, -1, -1, 1) rad, at rest.
    * Observation ``Dict``: ``observation`` qpos (15) + qvel (14) = 29 numbers; ``achieved_goal``
      torso (x, y, z); ``desired_goals`` ``(n_goals, 3)``, goal z ~ U[0.45, 0.55];
      ``reached`` ``MultiBinary(n_goals)``.
    * Subgoal space (``goal_spec``): torso (x, y, min(z, 1), clip(vx, -3, 3), clip(vy, -3, 3)),
      with a box subgoal test whatever ``goal_test`` says (the HAC subgoal test).
    * Reward 1.0 when all goals are reached (terminated), else 0.0. No termination for falling
      over (the paper's task) unless ``terminate_on_fall``; ``info["fell_over"]`` tells when the
      torso's up axis points downwards.
    * ``info``: ``is_success``, ``goals_reached``, ``newly_reached`` (mask), ``fell_over``.

    :param n_goals: number of desired goals per episode (paper: 2, 5, 10).
    :param max_episode_steps: step limit; ``None`` gives 500 x ``n_goals``.
    :param goal_test: ``"box"`` or ``"euclidean"``.
    :param goal_threshold: override of the end-goal threshold (scalar or per dimension).
    :param n_subgoal_markers: number of green subgoal markers (``set_subgoal_markers``).
    :param render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
    :param width: width of rendered images.
    :param height: height of rendered images.
    :param camera_name: rendering camera, ``"top"`` (top-down) by default.
    :param camera_id: rendering camera id (instead of ``camera_name``).
    :param terminate_on_fall: end the episode (terminated, not successful) on the step the ant falls
        over; beyond the paper, for training (the goal hierarchies then store the fall as a failure,
        see ``GoalHierarchy.observe``). Default False: the paper's task.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 3}
    model_file: ClassVar[str] = "ant_reacher.xml"
    arena: ClassVar[Arena] = MODELS["ant_reacher.xml"][1]
    body: ClassVar[AntBody] = MODELS["ant_reacher.xml"][0]  # type: ignore[assignment]
    single_goal_max_steps: ClassVar[int] = 500
    default_goal_threshold: ClassVar[tuple[float, ...]] = (0.5, 0.5, 0.2)
    default_subgoal_threshold: ClassVar[tuple[float, ...]] = (0.5, 0.5, 0.2, 0.5, 0.5)


class AntFourRoomsMultiGoalEnv(_AntEnvBase):
    """Ant Four Rooms, multi-goal (``AntFourRoomsMultiGoal-v0``): the HAC Ant Four Rooms task with n goals.

    Paper: Yan, Luo & Xu (2024), see :class:`AntMultiGoalEnv`; task from HAC (Levy et al., ICLR
    2019, https://arxiv.org/abs/1712.00948).

    * Arena: interior [-8, 8]^2 (16.5 x 16.5 with the outer walls), walls 2 high, four rooms
      (quadrants 0 = (+, +), 1 = (-, +), 2 = (-, -), 3 = (+, -)) joined by 3-wide doorways. The
      start is in a uniform room, each goal in one of the three other rooms, (x, y) ~ U[3, 6.5]^2
      with the room's signs; goals pairwise distinct.
    * Goal test: box, end-goal threshold (0.4, 0.4, 0.2) (or Euclidean, radius 0.4); subgoal
      threshold (0.4, 0.4, 0.2, 0.8, 0.8); subgoal bounds x, y in [-8, 8], z in [0, 1], vx, vy in
      [-3, 3]. Motor gear 15. Step limit 700 per goal.
    * Dynamics (HAC ant, Gymnasium ant geometry): RK4, timestep 0.02 s, 15 substeps per action
      (0.3 s); 8 motors (legs 1..4, hip then ankle) with actions in [-1, 1]^8. The episode starts
      at torso (x, y, 0.55), identity orientation, hips 0, ankles (1, -1, -1, 1) rad, at rest.
    * Observation ``Dict``: ``observation`` qpos (15) + qvel (14) = 29 numbers; ``achieved_goal``
      torso (x, y, z); ``desired_goals`` ``(n_goals, 3)``, goal z ~ U[0.45, 0.55];
      ``reached`` ``MultiBinary(n_goals)``.
    * Subgoal space (``goal_spec``): torso (x, y, min(z, 1), clip(vx, -3, 3), clip(vy, -3, 3)),
      with a box subgoal test whatever ``goal_test`` says (the HAC subgoal test).
    * Reward 1.0 when all goals are reached (terminated), else 0.0. No termination for falling
      over (the paper's task) unless ``terminate_on_fall``; ``info["fell_over"]`` tells when the
      torso's up axis points downwards.
    * ``info``: ``is_success``, ``goals_reached``, ``newly_reached`` (mask), ``fell_over``.

    :param n_goals: number of desired goals per episode (paper: 2, 5, 8).
    :param max_episode_steps: step limit; ``None`` gives 700 x ``n_goals``.
    :param goal_test: ``"box"`` or ``"euclidean"``.
    :param goal_threshold: override of the end-goal threshold (scalar or per dimension).
    :param n_subgoal_markers: number of green subgoal markers (``set_subgoal_markers``).
    :param render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
    :param width: width of rendered images.
    :param height: height of rendered images.
    :param camera_name: rendering camera, ``"top"`` (top-down) by default.
    :param camera_id: rendering camera id (instead of ``camera_name``).
    :param terminate_on_fall: end the episode (terminated, not successful) on the step the ant falls
        over; beyond the paper, for training (the goal hierarchies then store the fall as a failure,
        see ``GoalHierarchy.observe``). Default False: the paper's task.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 3}
    model_file: ClassVar[str] = "ant_four_rooms.xml"
    arena: ClassVar[Arena] = MODELS["ant_four_rooms.xml"][1]
    body: ClassVar[AntBody] = MODELS["ant_four_rooms.xml"][0]  # type: ignore[assignment]
    single_goal_max_steps: ClassVar[int] = 700
    default_goal_threshold: ClassVar[tuple[float, ...]] = (0.4, 0.4, 0.2)
    default_subgoal_threshold: ClassVar[tuple[float, ...]] = (0.4, 0.4, 0.2, 0.8, 0.8)


__all__ = ["AntFourRoomsMultiGoalEnv", "AntMultiGoalEnv"]
