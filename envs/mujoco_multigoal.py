"""The base class of the MuJoCo multi-goal tasks (ant and point, reacher and four-rooms arenas).

A subclass names its model file, its arena and body data, its single-goal step limit and default
goal threshold, and builds its :class:`~sb3_hrlmg.envs.core.GoalSpec` in :meth:`_build_goal_spec`
(the one place where its goal and subgoal spaces, projections and tests are declared). Everything
else (sampling, pinning through ``reset(options=...)``, the goal bookkeeping, markers, rendering)
lives here, written once.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any, ClassVar

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco import MujocoEnv

from sb3_hrlmg.envs import core
from sb3_hrlmg.envs.arenas import Arena
from sb3_hrlmg.envs.mjcf import AntBody, PointBody, asset_path

#: Marker colours (RGBA): pending goal, reached goal, subgoal.
GOAL_RGBA = np.array([1.0, 0.85, 0.0, 0.7])
REACHED_RGBA = np.array([0.3, 0.45, 0.9, 0.7])
SUBGOAL_RGBA = np.array([0.1, 0.85, 0.2, 0.6])

#: Keys accepted by ``reset(options=...)``.
RESET_OPTIONS = ("start", "goals")


class MujocoMultiGoalEnv(MujocoEnv):
    """A body in an arena that must reach ``n_goals`` goals, in any order, with a sparse reward.

    Observation (see :mod:`sb3_hrlmg.envs.core`): ``Dict`` of ``observation`` (the body state),
    ``achieved_goal`` (phi(state)), ``desired_goals`` ``(n_goals, goal_dim)`` and ``reached``
    (``MultiBinary(n_goals)``). Reward 1.0 on a step where all goals are reached (then
    ``terminated``), else 0.0 (paper Eq. 1); ``truncated`` at ``max_episode_steps``. A goal is
    reached the first time the achieved goal passes the goal test, whichever goal the agent was
    heading for.

    ``reset(options=...)`` accepts ``"start"`` (x, y) and ``"goals"`` ``(n_goals, goal_dim)`` to pin
    the episode; what is not pinned is drawn by the arena's rules with ``np_random``. A pin whose
    start already reaches every goal is a ValueError (the episode would be over before it starts).

    As Gymnasium asks, ``reset`` must come before the first ``step`` and again once an episode has
    terminated or truncated; ``step`` raises a RuntimeError otherwise (Gymnasium leaves stepping a
    finished episode undefined; here it would keep reporting the last goal as reached).

    An action outside the action space is clipped to it; the first such action of an environment
    warns (a ``UserWarning`` naming the bounds), later ones pass silently.

    :param n_goals: number of desired goals per episode.
    :param max_episode_steps: step limit; ``None`` for the single-goal limit times ``n_goals``.
    :param goal_test: ``"box"`` (per-dimension thresholds, the default) or ``"euclidean"``.
    :param goal_threshold: override of the end-goal threshold (a scalar or one value per goal
        dimension; the radius in Euclidean mode); ``None`` keeps the task's default.
    :param n_subgoal_markers: number of (green) subgoal markers, see :meth:`set_subgoal_markers`.
    :param render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
    :param width: width of rendered images, in pixels (>= 1).
    :param height: height of rendered images, in pixels (>= 1).
    :param camera_name: camera used for rendering, one of the model's (``"top"``, the top-down
        camera and the default).
    :param camera_id: camera id used for rendering (instead of ``camera_name``): -1 (the free
        camera) to the model's last camera.
    """

    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 0}

    #: Declared by each task.
    model_file: ClassVar[str]
    arena: ClassVar[Arena]
    body: ClassVar[AntBody | PointBody]
    single_goal_max_steps: ClassVar[int]
    default_goal_threshold: ClassVar[tuple[float, ...]]

    def __init__(
        self,
        n_goals: int = 2,
        max_episode_steps: int | None = None,
        goal_test: str = "box",
        goal_threshold: float | np.ndarray | None = None,
        n_subgoal_markers: int = 2,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        camera_name: str | None = None,
        camera_id: int | None = None,
    ) -> None:
        test = core.make_goal_test(np.asarray(self.default_goal_threshold), goal_test, goal_threshold)
        self._goal_spec = self._build_goal_spec(test)
        self._n_goals = core.check_n_goals(n_goals, self.arena.max_goals(test))
        self._max_episode_steps = core.check_max_episode_steps(
            max_episode_steps, self.single_goal_max_steps * self._n_goals
        )
        if isinstance(n_subgoal_markers, bool) or not isinstance(n_subgoal_markers, int) or n_subgoal_markers < 0:
            raise ValueError(f"n_subgoal_markers must be an integer >= 0, got {n_subgoal_markers!r}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        for name, pixels in (("width", width), ("height", height)):
            if isinstance(pixels, bool) or not isinstance(pixels, int | np.integer) or pixels < 1:
                raise ValueError(f"{name} (of rendered images, in pixels) must be an integer >= 1, got {pixels!r}")
        self._n_subgoal_markers = n_subgoal_markers
        self.tracker = core.MultiGoalTracker(test, self._n_goals)
        goal_space = self._goal_spec.goal_space
        state_dim = self._state_dim()
        state_space = spaces.Box(-np.inf, np.inf, shape=(state_dim,), dtype=np.float64)
        observation_space = core.multi_goal_observation_space(state_space, goal_space, self._n_goals)
        if camera_name is None and camera_id is None:
            camera_name = "top"
        super().__init__(
            str(asset_path(self.model_file)),
            self.body.frame_skip,
            observation_space=observation_space,
            render_mode=render_mode,
            width=width,
            height=height,
            camera_id=camera_id,
            camera_name=camera_name,
        )
        self._check_camera(camera_name, camera_id)
        self._goal_sites = np.array(
            [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"goal_{i}") for i in range(self._n_goals)]
        )
        self._subgoal_sites = np.array(
            [mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, f"subgoal_{i}") for i in range(n_subgoal_markers)],
            dtype=np.int64,
        )
        self._action_shape = (self.model.nu,)
        self._action_low = self.model.actuator_ctrlrange[:, 0].copy()
        self._action_high = self.model.actuator_ctrlrange[:, 1].copy()
        self._ctrl = np.zeros(self.model.nu, dtype=np.float64)
        #: whether this environment has warned that it clipped an action (it warns once)
        self._warned_clipping = False
        # phi(state) = clip(state[indices], low, high) of the goal projection, precomputed: the
        # same map as goal_spec.goal_projection without its per-call conversions.
        phi = self._goal_spec.goal_projection
        self._phi_indices = np.array(phi.indices, dtype=np.intp)
        self._phi_low, self._phi_high = phi.low, phi.high
        self._start_xy = np.zeros(2)
        self._elapsed_steps = 0
        # True until reset() and again once an episode has ended: the goals are placeholders before
        # the first reset, and a finished episode has nothing left to reach
        self._needs_reset = True

    def _check_camera(self, camera_name: str | None, camera_id: int | None) -> None:
        """Refuse a camera the model does not have (MuJoCo would render from the free camera, or abort)."""
        names = [self.model.camera(i).name for i in range(self.model.ncam)]
        if camera_name is not None and (not isinstance(camera_name, str) or camera_name not in names):
            raise ValueError(f"camera_name must be one of this model's cameras {names}, got {camera_name!r}")
        if camera_id is not None and (
            isinstance(camera_id, bool)
            or not isinstance(camera_id, int | np.integer)
            or not -1 <= camera_id < len(names)
        ):
            raise ValueError(
                f"camera_id must be an integer in [-1, {len(names) - 1}] (-1: the free camera; cameras {names}), "
                f"got {camera_id!r}"
            )

    # --------------------------------------------------------------- task hooks
    def _build_goal_spec(self, goal_test: core.GoalTest) -> core.GoalSpec:
        """The task's goal and subgoal spaces, projections and tests (one place per task)."""
        raise NotImplementedError

    def _state_dim(self) -> int:
        raise NotImplementedError

    def _initial_state(self, start_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(qpos, qvel)`` of an episode that starts at ``start_xy``."""
        raise NotImplementedError

    def _goal_extra_range(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """Sampling range of the goal dimensions after (x, y)."""
        return (), ()

    def _marker_height(self) -> float:
        """Height at which markers of 2-D goals and subgoals are drawn."""
        return 0.0

    def _add_info(self, info: dict[str, Any]) -> None:
        """Add task-specific entries to a step's ``info``."""

    # --------------------------------------------------------------- properties
    @property
    def goal_spec(self) -> core.GoalSpec:
        """Goal and subgoal spaces, projections and tests of this task."""
        return self._goal_spec

    @property
    def n_goals(self) -> int:
        return self._n_goals

    @property
    def max_episode_steps(self) -> int:
        return self._max_episode_steps

    @property
    def elapsed_steps(self) -> int:
        """Steps taken in the current episode."""
        return self._elapsed_steps

    @property
    def goals(self) -> np.ndarray:
        """The current episode's desired goals, ``(n_goals, goal_dim)`` (a copy)."""
        return self.tracker.goals.copy()

    @property
    def reached(self) -> np.ndarray:
        """Which goals are reached so far, ``(n_goals,)`` int8 (a copy)."""
        return self.tracker.reached.copy()

    @property
    def start_xy(self) -> np.ndarray:
        """The current episode's start (x, y) (a copy)."""
        return self._start_xy.copy()

    # --------------------------------------------------------------- simulation
    def _initialize_simulation(self) -> tuple[mujoco.MjModel, mujoco.MjData]:
        spec = mujoco.MjSpec.from_file(self.fullpath)
        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        z = self._marker_height()
        goal_radius = float(self._goal_spec.goal_test.threshold[0])
        subgoal_radius = float(self._goal_spec.subgoal_test.threshold[0])
        # Sites never collide and have no mass: the markers cannot affect the physics.
        for i in range(self._n_goals):
            spec.worldbody.add_site(
                name=f"goal_{i}", type=sphere, size=[goal_radius, 0, 0], pos=[0, 0, z], rgba=GOAL_RGBA
            )
        hidden = SUBGOAL_RGBA.copy()
        hidden[3] = 0.0
        for i in range(self._n_subgoal_markers):
            spec.worldbody.add_site(
                name=f"subgoal_{i}", type=sphere, size=[subgoal_radius, 0, 0], pos=[0, 0, z], rgba=hidden
            )
        model = spec.compile()
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        return model, mujoco.MjData(model)

    def _step_mujoco_simulation(self, ctrl: np.ndarray, n_frames: int) -> None:
        self.data.ctrl[:] = ctrl
        mujoco.mj_step(self.model, self.data, nstep=n_frames)
        # No mj_rnePostConstraint (Gymnasium's default calls it): it only fills cacc, cfrc_int and
        # cfrc_ext (contact forces), which no observation, reward or info of these tasks reads,
        # and it costs a full extra pass over the model on every step.

    def set_subgoal_markers(self, subgoals: np.ndarray | None) -> None:
        """Show subgoals as green markers (for rendering only).

        :param subgoals: ``(k, d)`` with ``k <= n_subgoal_markers`` and ``d >= 2`` (x, y and, when
            ``d >= 3``, z), or one subgoal of shape ``(d,)``; ``None`` hides every marker.
        """
        n = self._n_subgoal_markers
        rows = np.zeros((0, 3)) if subgoals is None else np.atleast_2d(np.asarray(subgoals, dtype=np.float64))
        if rows.ndim != 2 or rows.shape[1] < 2 or rows.shape[0] > n:
            raise ValueError(
                f"subgoals must have shape (k, d) with k <= n_subgoal_markers = {n} and d >= 2, got shape {rows.shape}"
            )
        for i, site in enumerate(self._subgoal_sites):
            if i < rows.shape[0]:
                z = rows[i, 2] if rows.shape[1] >= 3 else self._marker_height()
                pos = (rows[i, 0], rows[i, 1], z)
                self.model.site_pos[site] = pos
                self.data.site_xpos[site] = pos  # valid at once, without recomputing kinematics
                self.model.site_rgba[site] = SUBGOAL_RGBA
            else:
                self.model.site_rgba[site, 3] = 0.0

    # --------------------------------------------------------------- episode
    def _check_start(self, start: Any) -> np.ndarray:
        xy = np.asarray(start, dtype=np.float64)
        margin = self.body.footprint_radius
        (lx, ly), (hx, hy) = self.arena.interior_low, self.arena.interior_high
        accepted = (
            f"(x, y) in the interior [{lx}, {hx}] x [{ly}, {hy}], at least {margin} from every wall "
            f"(wall rectangles: env.unwrapped.arena.wall_rectangles())"
        )
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise ValueError(f"options['start'] must be {accepted}; got shape {xy.shape}")
        if not self.arena.contains(xy, margin) or self.arena.in_wall(xy, margin):
            raise ValueError(f"options['start'] must be {accepted}; got {xy.tolist()}")
        return xy

    def _check_goals(self, goals: Any) -> np.ndarray:
        g = np.asarray(goals, dtype=np.float64)
        space = self._goal_spec.goal_space
        shape = (self._n_goals, space.shape[0])
        accepted = (
            f"an array of shape {shape} inside the goal space [{space.low.tolist()}, {space.high.tolist()}], "
            f"outside the walls, and pairwise distinct under the goal test"
        )
        if g.shape != shape or not np.all(np.isfinite(g)):
            raise ValueError(f"options['goals'] must be {accepted}; got shape {g.shape}")
        for i, goal in enumerate(g):
            if (
                not np.all((space.low <= goal) & (goal <= space.high))
                or not self.arena.contains(goal)
                or self.arena.in_wall(goal)
            ):
                raise ValueError(f"options['goals'] must be {accepted}; goal {i} = {goal.tolist()} is not")
        test = self._goal_spec.goal_test
        for i in range(1, len(g)):
            if not np.all(test.distinct(g[i], g[:i])):
                raise ValueError(f"options['goals'] must be {accepted}; goal {i} is too close to an earlier goal")
        return g

    def _draw_episode(self, options: dict[str, Any] | None) -> tuple[np.ndarray, np.ndarray]:
        options = {} if options is None else options
        if not isinstance(options, Mapping):
            raise ValueError(
                f"options must be None or a dict with keys among {list(RESET_OPTIONS)}, got {options!r} "
                f"({type(options).__name__})"
            )
        unknown = set(options) - set(RESET_OPTIONS)
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; accepted: {list(RESET_OPTIONS)}")
        if options.get("start") is not None:
            start = self._check_start(options["start"])
        else:
            start = self.arena.sample_start(self.np_random)
        if options.get("goals") is not None:
            goals = self._check_goals(options["goals"])
        else:
            low, high = self._goal_extra_range()
            goals = self.arena.sample_goals(self.np_random, start, self._n_goals, self._goal_spec.goal_test, low, high)
        return start, goals

    def _warn_clipped(self, action: np.ndarray) -> None:
        self._warned_clipping = True
        warnings.warn(
            f"{type(self).__name__}: the action {action.tolist()} is outside the action space (low "
            f"{self._action_low.tolist()}, high {self._action_high.tolist()}) and was clipped to it "
            "(warned once per environment; later clipped actions pass silently)",
            stacklevel=3,
        )

    def _get_obs(self, state: np.ndarray, achieved: np.ndarray) -> dict[str, np.ndarray]:
        return {
            "observation": state,
            "achieved_goal": achieved,
            "desired_goals": self.tracker.goals.copy(),
            "reached": self.tracker.reached.copy(),
        }

    def _state(self) -> np.ndarray:
        return np.concatenate((self.data.qpos, self.data.qvel))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        gym.Env.reset(self, seed=seed)
        start, goals = self._draw_episode(options)
        mujoco.mj_resetData(self.model, self.data)
        self._start_xy = start
        self.tracker.reset(goals)
        self._place_goal_markers()
        qpos, qvel = self._initial_state(start)
        self.set_state(qpos, qvel)
        self._elapsed_steps = 0
        state = self._state()
        achieved = state[self._phi_indices].clip(self._phi_low, self._phi_high)
        newly = self.tracker.update(achieved)  # a goal at the start counts as reached
        self._needs_reset = self.tracker.all_reached
        if self._needs_reset:
            # only a pin can do this (sampled goals keep away from the start): the episode would be
            # over before its first step, as the maze refuses too
            raise ValueError(
                f"the start {start.tolist()} already reaches every goal {goals.tolist()} under the goal test; pin "
                "(reset(options={'start': ..., 'goals': ...})) a start that leaves at least one goal unreached"
            )
        if newly.any():
            self._color_reached(newly)
        info = self.tracker.info(newly)
        self._add_info(info)
        if self.render_mode == "human":
            self.render()
        return self._get_obs(state, achieved), info

    def _place_goal_markers(self) -> None:
        goals = self.tracker.goals
        pos = np.full((self._n_goals, 3), self._marker_height())
        pos[:, : min(3, goals.shape[1])] = goals[:, :3]
        self.model.site_pos[self._goal_sites] = pos
        self.model.site_rgba[self._goal_sites] = GOAL_RGBA

    def _color_reached(self, newly: np.ndarray) -> None:
        self.model.site_rgba[self._goal_sites[newly]] = REACHED_RGBA

    def step(  # type: ignore[override]
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError(
                "call reset() before step(): "
                + ("the episode has ended (terminated or truncated)" if self._elapsed_steps else "no episode started")
            )
        if not isinstance(action, np.ndarray):
            action = np.asarray(action, dtype=np.float64)
        if action.shape != self._action_shape:
            raise ValueError(f"action must have shape {self._action_shape}, got {action.shape}")
        ctrl = action.clip(self._action_low, self._action_high, out=self._ctrl)
        norm = ctrl @ ctrl
        if norm != norm:  # a NaN entry (clipping maps +-inf into range); cheaper than np.isnan().any()
            raise ValueError(f"action must not contain NaN, got {action}")
        # list comparison: exact, and about 5x cheaper than numpy's on vectors of 2 to 8 entries
        if not self._warned_clipping and ctrl.tolist() != action.tolist():
            self._warn_clipped(action)
        self.do_simulation(ctrl, self.frame_skip)
        self._elapsed_steps += 1
        state = self._state()
        achieved = state[self._phi_indices].clip(self._phi_low, self._phi_high)
        newly = self.tracker.update(achieved)
        if newly.any():
            self._color_reached(newly)
        terminated = self.tracker.all_reached
        truncated = self._elapsed_steps >= self._max_episode_steps
        self._needs_reset = terminated or truncated
        info = self.tracker.info(newly)
        self._add_info(info)
        if self.render_mode == "human":
            self.render()
        return self._get_obs(state, achieved), 1.0 if terminated else 0.0, terminated, truncated, info


__all__ = ["GOAL_RGBA", "REACHED_RGBA", "SUBGOAL_RGBA", "MujocoMultiGoalEnv"]
