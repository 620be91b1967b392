"""Gymnasium-Robotics' PointMaze and AntMaze with n goals (``sb3_hrlmg/PointMaze_Medium-v3``, ...).

Needs the optional extra ``pip install "sb3_hrlmg[robotics]"`` (gymnasium-robotics); without it the
registered ids raise an error that says so. ``n_goals=1`` is the maze's own task: a start cell and a
goal cell drawn from the maze's cells (distinct), both with the maze's position noise, the maze's
success radius of 0.45 and its registered step limit.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_hrlmg.envs.core import FreeSpace
from sb3_hrlmg.envs.goal_adapter import MultiGoalAdapter

#: How to get the mazes.
INSTALL_HINT = 'pip install "sb3_hrlmg[robotics]"  (or: pip install "gymnasium-robotics>=1.4,<2")'

#: The mazes' success radius: ``compute_reward`` and ``info["success"]`` of every Gymnasium-Robotics maze
#: test ``||achieved - desired|| <= 0.45``.
MAZE_SUCCESS_RADIUS = 0.45

# The ant's state (the maze's achieved goal (x, y), then its observation: qpos[2:] and qvel, and the
# contact forces where kept): torso z at entry 2, its quaternion (w, x, y, z) at 3-6, its world-frame
# linear velocity (vx, vy) at 15-16, as in the package's own ant.
_ANT_SUBGOAL_INDICES = (0, 1, 2, 15, 16)
_ANT_QUATERNION_X, _ANT_QUATERNION_Y = 4, 5
#: HAC's subgoal test of the ant beyond the position: torso height within 0.2, speeds within 0.5 (its
#: reacher's design; its four rooms' takes 0.8, the ``subgoal_speed_threshold`` argument)
_ANT_HEIGHT_THRESHOLD = 0.2
_ANT_SPEED_THRESHOLD = 0.5
_ANT_Z_RANGE = (0.0, 1.0)
_ANT_SPEED_BOUND = 3.0
#: how far the free space of a subgoal stays from a wall, in cells: an eighth (0.125 on the point maze's
#: cells of 1, 0.5 on the ant maze's of 4, about the ant's torso and legs)
FREE_SPACE_MARGIN = 0.125


def maze_free_space(maze: Any, margin: float = FREE_SPACE_MARGIN) -> FreeSpace:
    """The free cells of a Gymnasium-Robotics ``maze`` (its ``maze_map``: 1 a wall, anything else free) as
    boxes in (x, y), each shrunk by ``margin`` cells on the sides where a wall adjoins it (so that
    neighbouring free cells' boxes touch and a corridor's free space has no seams)."""
    scaling = float(maze.maze_size_scaling)
    cells = [[entry != 1 for entry in row] for row in maze.maze_map]  # True where free
    n_rows, n_columns = len(cells), len(cells[0])

    def free(row: int, column: int) -> bool:
        return 0 <= row < n_rows and 0 <= column < n_columns and cells[row][column]

    half, inset = scaling / 2.0, margin * scaling
    lows, highs = [], []
    for row in range(n_rows):
        for column in range(n_columns):
            if not cells[row][column]:
                continue
            x, y = (float(v) for v in maze.cell_rowcol_to_xy(np.array([row, column])))
            # x grows with the column, y shrinks with the row: walls left, below, right and above
            left, below = inset * (not free(row, column - 1)), inset * (not free(row + 1, column))
            right, above = inset * (not free(row, column + 1)), inset * (not free(row - 1, column))
            lows.append((x - half + left, y - half + below))
            highs.append((x + half - right, y + half - above))
    return FreeSpace((0, 1), np.array(lows), np.array(highs))


def make_goal_maze(maze_id: str, **kwargs: Any) -> gym.Env:
    """A Gymnasium-Robotics maze as a simulator for the adapter: episodic, its goal never moved by itself.

    :param maze_id: a Gymnasium-Robotics id, e.g. ``"AntMaze_UMaze-v5"``.
    :param kwargs: passed to ``gym.make`` (``maze_map``, ``render_mode``, the ant's arguments, ...).
    """
    try:
        import gymnasium_robotics
    except ImportError as error:
        raise gym.error.DependencyNotInstalled(f"{maze_id} needs gymnasium-robotics: {INSTALL_HINT}") from error
    gym.register_envs(gymnasium_robotics)
    return gym.make(maze_id, continuing_task=True, reset_target=False, disable_env_checker=True, **kwargs)


class MazeMultiGoalEnv(MultiGoalAdapter):
    """A Gymnasium-Robotics maze with ``n_goals`` goals: the registered ``sb3_hrlmg/PointMaze_*-v3`` ids.

    * Start and goals: the start in one of the maze's reset cells, the goals in ``n_goals`` distinct goal
      cells other than the start's (the maze's ``"r"`` / ``"g"`` / ``"c"`` cells, every free cell where
      it marks none), each at the cell's centre plus the maze's uniform position noise (a quarter of a
      cell per axis).
    * Goal test: Euclidean, radius 0.45 (the maze's own); the goal space is the maze's interior.
    * Step limit: the maze's registered limit (PointMaze: UMaze 300, Medium 600, Large 800; AntMaze:
      UMaze 700, Medium and Large 1,000) per goal.
    * State (``observation``): the maze's achieved goal (x, y) followed by its observation.
    * Subgoals: positions with the goal test (the point's), or see :class:`AntMazeMultiGoalEnv`; their free
      space (``goal_spec.subgoal_free_space``, for ``free_space_subgoals=True``) is the maze's free cells,
      an eighth of a cell away from the walls (:func:`maze_free_space`).
    * ``reset(options=...)``: ``"goals"`` ``(n_goals, 2)`` and ``"start_cell"`` ``(row, column)`` pin
      the episode.

    :param maze_id: the Gymnasium-Robotics maze, e.g. ``"PointMaze_Medium-v3"``.
    :param n_goals: desired goals per episode, 1 to the maze's goal cells less one.
    :param max_steps_per_goal: the step limit per goal; ``None``: the maze's registered limit.
    :param max_episode_steps: the episode's step limit; ``None``: ``max_steps_per_goal`` x ``n_goals``.
    :param render_mode: ``None``, ``"human"`` or ``"rgb_array"`` (the maze's renderer).
    :param maze_kwargs: passed to the maze (``maze_map``, the robot's arguments).
    """

    reset_option_keys: tuple[str, ...] = ("goals", "start_cell")
    #: what ``gym.make(..., render_mode=...)`` checks before building (an instance has the maze's frame rate)
    metadata: dict[str, Any] = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(
        self,
        maze_id: str,
        n_goals: int = 1,
        max_steps_per_goal: int | None = None,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        **maze_kwargs: Any,
    ) -> None:
        made = make_goal_maze(maze_id, render_mode=render_mode, **maze_kwargs)
        self.maze_id = maze_id
        self.maze = made.unwrapped.maze  # type: ignore[attr-defined]
        scaling = float(self.maze.maze_size_scaling)
        # the outer ring of cells is wall: the interior spans the map less one cell on every side
        half = np.array([self.maze.x_map_center, self.maze.y_map_center]) - scaling
        goal_space = spaces.Box(-half, half, dtype=np.float64)
        self.goal_cells = self._cells(self.maze.unique_goal_locations)
        self.reset_cells = self._cells(self.maze.unique_reset_locations)
        self.position_noise = float(made.unwrapped.position_noise_range) * scaling  # type: ignore[attr-defined]
        most_goals = min(len(self._goal_cells_without(cell)) for cell in self.reset_cells)
        if isinstance(n_goals, bool) or not isinstance(n_goals, int | np.integer) or not 1 <= n_goals <= most_goals:
            raise ValueError(
                f"n_goals must be an integer in [1, {most_goals}] for {maze_id} (its goal cells other than a "
                f"start cell, one goal per cell), got {n_goals!r}"
            )
        if max_steps_per_goal is None:
            max_steps_per_goal = gym.spec(maze_id).max_episode_steps
        super().__init__(
            made,
            n_goals=int(n_goals),
            goal_threshold=MAZE_SUCCESS_RADIUS,
            goal_test="euclidean",
            goal_space=goal_space,
            max_steps_per_goal=max_steps_per_goal,
            max_episode_steps=max_episode_steps,
            subgoal_free_space=maze_free_space(self.maze),
            **self._subgoal_arguments(goal_space),
        )
        self.metadata = {**self.metadata, "render_fps": made.metadata.get("render_fps", 50)}

    def _subgoal_arguments(self, goal_space: spaces.Box) -> dict[str, Any]:
        """The subgoal declaration of :class:`MultiGoalAdapter` (none: subgoals are positions)."""
        return {}

    def _cells(self, locations: list[np.ndarray]) -> np.ndarray:
        """The ``(row, column)`` cells ``(n, 2)`` of cell centres ``(x, y)``, without repeats, in map order."""
        cells = {tuple(int(v) for v in self.maze.cell_xy_to_rowcol(np.asarray(xy))) for xy in locations}
        return np.array(sorted(cells), dtype=np.int64).reshape(-1, 2)

    def _goal_cells_without(self, cell: np.ndarray) -> np.ndarray:
        return self.goal_cells[np.any(self.goal_cells != cell, axis=1)]

    def _check_start_cell(self, cell: Any) -> np.ndarray:
        given = np.asarray(cell)
        if given.shape != (2,) or given.dtype.kind not in "iu" or not np.any(np.all(self.reset_cells == given, axis=1)):
            raise ValueError(
                f"options['start_cell'] must be one of {self.maze_id}'s start cells (row, column) "
                f"{self.reset_cells.tolist()}, got {cell!r}"
            )
        return given.astype(np.int64)

    def _start_episode(self, seed: int | None, options: Any) -> tuple[dict[str, np.ndarray], np.ndarray]:
        if "start_cell" in options:
            start = self._check_start_cell(options["start_cell"])
        else:
            start = self.reset_cells[self.np_random.integers(len(self.reset_cells))]
        if "goals" in options:
            goals = np.asarray(options["goals"], dtype=np.float64)
        else:
            candidates = self._goal_cells_without(start)
            picked = candidates[self.np_random.choice(len(candidates), size=self.n_goals, replace=False)]
            centres = np.stack([self.maze.cell_rowcol_to_xy(cell) for cell in picked])
            noise = self.np_random.uniform(-self.position_noise, self.position_noise, size=centres.shape)
            goals = centres + noise
        # the maze places the robot in the start cell with its own position noise; its goal is unused
        first, _ = self.goal_env.reset(seed=seed, options={"reset_cell": start, "goal_cell": start})
        return first, goals

    def _show_next_goal(self) -> None:
        """Move the maze's one target marker to the first goal not yet reached (what a render shows)."""
        pending = np.flatnonzero(self.tracker.reached == 0)
        if pending.size:
            maze_env = self.goal_env.unwrapped
            maze_env.goal = self.tracker.goals[pending[0]].copy()  # type: ignore[attr-defined]
            maze_env.update_target_site_pos()  # type: ignore[attr-defined]

    def _on_reset(self) -> None:
        self._show_next_goal()

    def _on_step(self, newly_reached: np.ndarray) -> None:
        if newly_reached.any():
            self._show_next_goal()


class AntMazeMultiGoalEnv(MazeMultiGoalEnv):
    """A Gymnasium-Robotics AntMaze with ``n_goals`` goals: the registered ``sb3_hrlmg/AntMaze_*-v5`` ids.

    Everything of :class:`MazeMultiGoalEnv`, with the ant's additions:

    * Subgoals as HAC's ant has them: torso (x, y, min(z, 1), vx, vy) clipped to the maze's interior and
      speeds of +-3, tested per entry within (0.45, 0.45, 0.2, 0.5, 0.5) (the speeds' 0.5 is
      ``subgoal_speed_threshold``); with ``subgoal_speeds=False`` the torso's (x, y, min(z, 1)) alone,
      within (0.45, 0.45, 0.2): a subgoal reached at any speed.
    * Falls: ``info["fell_over"]`` when the torso's up axis points downwards; with ``terminate_on_fall``
      the episode ends there (terminated, not successful), which the hierarchies use in training.
    * The maze's ant is Gymnasium's (gear 150, 5 frames of 0.01 s per action); its observation here
      leaves out the 78 contact forces by default (``include_cfrc_ext_in_observation=False``), so the state
      is the 29 numbers of the package's ant: (x, y), qpos[2:] and qvel. Pass True for the maze's own
      105-D observation. The ant's own arguments pass through ``maze_kwargs``: ``frame_skip=15`` holds each
      action for 0.15 s; give ``max_steps_per_goal`` with it (for the maze's 35 s per goal of UMaze,
      ``ceil(700 * 5 / frame_skip)``), else the registered limit of 700 actions means three times the time.

    :param maze_id: the Gymnasium-Robotics maze, e.g. ``"AntMaze_UMaze-v5"``.
    :param n_goals: desired goals per episode.
    :param max_steps_per_goal: the step limit per goal; ``None``: the maze's registered limit.
    :param max_episode_steps: the episode's step limit; ``None``: ``max_steps_per_goal`` x ``n_goals``.
    :param render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
    :param terminate_on_fall: end an episode on the step the ant falls over.
    :param include_cfrc_ext_in_observation: keep the ant's contact forces in the state.
    :param subgoal_speeds: whether subgoals hold the torso's speeds (vx, vy) beside its position and height.
    :param subgoal_speed_threshold: how far (per entry) the torso's speeds may be from a subgoal's and it
        still count as reached; HAC's reacher 0.5, its four rooms 0.8. Only with ``subgoal_speeds``.
    :param maze_kwargs: passed to the maze.
    """

    def __init__(
        self,
        maze_id: str,
        n_goals: int = 1,
        max_steps_per_goal: int | None = None,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        terminate_on_fall: bool = False,
        include_cfrc_ext_in_observation: bool = False,
        subgoal_speeds: bool = True,
        subgoal_speed_threshold: float = _ANT_SPEED_THRESHOLD,
        **maze_kwargs: Any,
    ) -> None:
        self.set_terminate_on_fall(terminate_on_fall)
        if not isinstance(subgoal_speeds, bool | np.bool_):
            raise ValueError(f"subgoal_speeds must be True or False, got {subgoal_speeds!r}")
        if not 0 < subgoal_speed_threshold <= 2 * _ANT_SPEED_BOUND:
            raise ValueError(
                f"subgoal_speed_threshold must be in (0, {2 * _ANT_SPEED_BOUND:g}] (the subgoals' speeds span "
                f"+-{_ANT_SPEED_BOUND:g}), got {subgoal_speed_threshold!r}"
            )
        self.subgoal_speeds = bool(subgoal_speeds)
        self.subgoal_speed_threshold = float(subgoal_speed_threshold)
        super().__init__(
            maze_id,
            n_goals=n_goals,
            max_steps_per_goal=max_steps_per_goal,
            max_episode_steps=max_episode_steps,
            render_mode=render_mode,
            include_cfrc_ext_in_observation=include_cfrc_ext_in_observation,
            **maze_kwargs,
        )

    def set_terminate_on_fall(self, terminate_on_fall: bool) -> None:
        """Whether later episodes end on the step the ant falls over (what ``terminate_on_fall=True`` of the
        hierarchies calls on their training environments)."""
        if not isinstance(terminate_on_fall, bool | np.bool_):
            raise ValueError(f"terminate_on_fall must be True or False, got {terminate_on_fall!r}")
        self.terminate_on_fall = bool(terminate_on_fall)

    def _subgoal_arguments(self, goal_space: spaces.Box) -> dict[str, Any]:
        v = _ANT_SPEED_BOUND
        low = np.concatenate([goal_space.low, [_ANT_Z_RANGE[0], -v, -v]])
        high = np.concatenate([goal_space.high, [_ANT_Z_RANGE[1], v, v]])
        speed = self.subgoal_speed_threshold
        threshold = (MAZE_SUCCESS_RADIUS, MAZE_SUCCESS_RADIUS, _ANT_HEIGHT_THRESHOLD, speed, speed)
        kept = len(threshold) if self.subgoal_speeds else 3  # (x, y, z) without (vx, vy)
        return {
            "subgoal_indices": _ANT_SUBGOAL_INDICES[:kept],
            "subgoal_space": spaces.Box(low[:kept], high[:kept], dtype=np.float64),
            "subgoal_threshold": threshold[:kept],
        }

    def _add_info(self, info: dict[str, Any]) -> None:
        qx, qy = self._state[_ANT_QUATERNION_X], self._state[_ANT_QUATERNION_Y]
        # z-component of the torso's up axis, from its quaternion (w, x, y, z): 1 - 2 (x^2 + y^2)
        info["fell_over"] = bool(1.0 - 2.0 * (qx * qx + qy * qy) < 0.0)

    def _terminated(self, terminated: bool, info: dict[str, Any]) -> bool:
        # a fallen ant cannot get up: the rest of the episode could only fail
        return terminated or (self.terminate_on_fall and info["fell_over"])
