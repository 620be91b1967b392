"""Discrete two-dimensional multi-goal maze (paper Section 5.1, Fig. 3): ``Maze2DMultiGoal-v0``.

Conventions
-----------
* The grid has ``n x n`` cells, ``n = 11 + 2 m`` with ``m`` in ``[0, 19]`` (``n`` from 11 to 49).
* A cell is ``(x, y) = (column, row)`` with integer coordinates; ``y`` grows downwards, as in the
  rendered image. Arrays over the grid (``walls``, ``local_view``) are indexed ``[y, x]``.
* The border is wall. The interior depends on ``layout`` and only on ``maze_seed`` otherwise:

  - ``"maze"`` (default): a perfect maze (one path between any two free cells) carved by an
    iterative randomised depth-first search over the cells with two odd coordinates;
    ``loop_fraction`` then knocks out that share of the remaining walls between two such cells,
    which adds loops (the maze stays connected).
  - ``"obstacles"``: an open grid with single-cell obstacles on ``obstacle_density`` of the interior
    cells, placed so that the free cells stay connected (see :func:`generate_obstacles`).
  - ``"room"``: the open grid with no obstacles at all (``"obstacles"`` at density 0, the same walls
    and free cells). The layout on which tabular Q-learning follows the paper's Fig. 4 curve
    (results/maze_calibration.md): the calibrated maze; ``"maze"`` is the harder task.
* Actions, ``Discrete(4)``: 0 up (``y - 1``), 1 down (``y + 1``), 2 left (``x - 1``), 3 right
  (``x + 1``), given as an integer (a Python or numpy integer, or a 0-d integer array; floats,
  strings and booleans are refused). A move into a wall leaves the agent where it is.
* Goals are cells (``goal_dim = 2``). The start and the goals are drawn every episode with the
  environment's ``np_random`` on distinct free cells, and the start reaches no goal.
* Reward: -1 on every step after which some goal is still unreached, 0 on the step that reaches the
  last one (the paper's maze convention), and the episode terminates there. It truncates after
  ``max_episode_steps`` steps, counted by the environment itself.
* As Gymnasium asks, ``reset`` must come before the first ``step`` and again once an episode has
  terminated or truncated; ``step`` raises a RuntimeError otherwise (Gymnasium leaves stepping a
  finished episode undefined; here it would keep terminating with reward 0, or run past the step
  limit), as the MuJoCo tasks do.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sb3_hrlmg.envs.core import (
    GoalSpec,
    GoalTest,
    GoalTestMode,
    MultiGoalTracker,
    Projection,
    check_max_episode_steps,
    make_goal_test,
    multi_goal_observation_space,
)

#: Smallest and largest difficulty ``m`` of the paper (``n = 11 + 2 m``).
M_RANGE = (0, 19)
#: Cell offsets ``(dx, dy)`` of the four actions: up, down, left, right.
ACTION_OFFSETS: tuple[tuple[int, int], ...] = ((0, -1), (0, 1), (-1, 0), (1, 0))
#: Interior layouts of the maze (the ``layout`` keyword).
LAYOUTS = ("maze", "obstacles", "room")
#: Share of the interior cells that are obstacles with ``layout="obstacles"`` unless given.
DEFAULT_OBSTACLE_DENSITY = 0.2
#: Box threshold of the goal and subgoal tests: on integer cells, an exact match; a continuous
#: subgoal counts as reached in the cell it rounds to.
CELL_THRESHOLD = np.array([0.5, 0.5])

_WALL_RGB = np.array([40, 40, 48], dtype=np.uint8)
_FREE_RGB = np.array([232, 232, 228], dtype=np.uint8)
_GOAL_RGB = np.array([245, 200, 30], dtype=np.uint8)
_REACHED_RGB = np.array([70, 130, 230], dtype=np.uint8)
_SUBGOAL_RGB = np.array([40, 180, 70], dtype=np.uint8)
_AGENT_RGB = np.array([220, 40, 40], dtype=np.uint8)


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _action_index(action: Any) -> int:
    """The integer of an action given as a numpy integer or a 0-d integer array (what ``predict`` gives).

    Floats, strings and booleans are refused rather than truncated: ``int(1.7)`` would move down.
    """
    if isinstance(action, np.ndarray) and action.shape == () and np.issubdtype(action.dtype, np.integer):
        return int(action)
    if not _is_int(action):
        raise ValueError(
            f"action must be an integer in {{0, 1, 2, 3}} (up, down, left, right): a Python int, a numpy integer "
            f"or a 0-d integer array; got {action!r} ({type(action).__name__})"
        )
    return int(action)


def generate_maze(size: int, rng: np.random.Generator, loop_fraction: float = 0.0) -> np.ndarray:
    """Walls of a maze of ``size x size`` cells (odd ``size``), a bool array indexed ``[y, x]``.

    Iterative randomised depth-first search over the "rooms" (cells with two odd coordinates),
    carving the wall between a room and a random unvisited neighbour; then ``loop_fraction`` of the
    walls still standing between two rooms are removed.
    """
    walls = np.ones((size, size), dtype=bool)
    rooms = (size - 1) // 2
    visited = np.zeros((rooms, rooms), dtype=bool)
    start = (int(rng.integers(rooms)), int(rng.integers(rooms)))
    visited[start[1], start[0]] = True
    walls[2 * start[1] + 1, 2 * start[0] + 1] = False
    stack = [start]
    while stack:
        i, j = stack[-1]
        options = [
            (i + di, j + dj)
            for di, dj in ACTION_OFFSETS
            if 0 <= i + di < rooms and 0 <= j + dj < rooms and not visited[j + dj, i + di]
        ]
        if not options:
            stack.pop()
            continue
        ni, nj = options[int(rng.integers(len(options)))]
        visited[nj, ni] = True
        walls[2 * nj + 1, 2 * ni + 1] = False
        walls[j + nj + 1, i + ni + 1] = False  # the wall cell between the two rooms
        stack.append((ni, nj))
    if loop_fraction > 0.0:
        ys, xs = np.nonzero(walls)
        between_rooms = ((xs % 2) != (ys % 2)) & (xs > 0) & (ys > 0) & (xs < size - 1) & (ys < size - 1)
        candidates = np.flatnonzero(between_rooms)
        n_remove = round(loop_fraction * candidates.size)
        removed = rng.choice(candidates, size=n_remove, replace=False)
        walls[ys[removed], xs[removed]] = False
    return walls


def _removal_keeps_connected(free: np.ndarray, x: int, y: int) -> bool:
    """Whether the free cells of ``free`` (bool ``[y, x]``, False on the border) stay 4-connected
    once the free cell ``(x, y)`` becomes a wall, given that they are 4-connected now.

    Local test first: if the free 4-neighbours of the cell are joined to each other through the free
    corners of its 3 x 3 neighbourhood, every path through the cell has a detour around it, so the
    answer is yes without a search. Only otherwise (the cell may be a bottleneck) a breadth-first
    search from one neighbour must find the others.
    """
    # the 8 cells around (x, y) in cyclic order; the 4-neighbours sit at the even positions
    ring = [(0, -1), (1, -1), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1)]
    open_ring = [bool(free[y + dy, x + dx]) for dx, dy in ring]
    neighbours = [i for i in range(0, 8, 2) if open_ring[i]]
    if len(neighbours) <= 1:
        return True
    # groups of free 4-neighbours linked through a free corner (ring position between them)
    groups = 0
    for i in neighbours:
        previous = (i - 2) % 8
        if not (open_ring[previous] and open_ring[(i - 1) % 8]):
            groups += 1
    if groups == 0:  # all four neighbours and all four corners free: one ring
        groups = 1
    if groups == 1:
        return True
    free[y, x] = False  # search without the cell, then restore it
    try:
        targets = {(x + ring[i][0], y + ring[i][1]) for i in neighbours}
        source = targets.pop()
        seen = {source}
        queue = deque([source])
        while queue and targets:
            cx, cy = queue.popleft()
            for dx, dy in ACTION_OFFSETS:
                nxt = (cx + dx, cy + dy)
                if free[nxt[1], nxt[0]] and nxt not in seen:
                    seen.add(nxt)
                    targets.discard(nxt)
                    queue.append(nxt)
        return not targets
    finally:
        free[y, x] = True


def generate_obstacles(size: int, rng: np.random.Generator, density: float = DEFAULT_OBSTACLE_DENSITY) -> np.ndarray:
    """Walls of an open ``size x size`` grid with scattered single-cell obstacles, bool ``[y, x]``.

    The border is wall; ``round(density * (size - 2) ** 2)`` interior cells become obstacles (at
    most all but one). The interior cells are visited in the order of one random permutation
    (``rng.permutation``); a cell becomes an obstacle unless that would cut the free cells in two,
    in which case it is skipped for now. Skipped cells are retried, in the same order, while the
    count is not reached (a cell that was a bottleneck may no longer be one); since every connected
    set of two or more cells has a cell whose removal keeps it connected, the count is always
    reached exactly. The free cells
    are thus always 4-connected, and the obstacle count is exact rather than trimmed afterwards.

    :param size: grid side ``n`` (at least 3).
    :param rng: the random generator the obstacles are drawn with.
    :param density: share of the interior cells that are obstacles, in ``[0, 1)``.
    :return: the walls, True on the border and on the obstacles.
    """
    free = np.zeros((size, size), dtype=bool)
    free[1:-1, 1:-1] = True
    inner = size - 2
    # at least one free cell is left (density just below 1 would round to the whole interior)
    target = min(round(density * inner * inner), inner * inner - 1)
    order = [int(i) for i in rng.permutation(inner * inner)]
    placed = 0
    while placed < target:
        skipped = []
        for index in order:
            if placed == target:
                break
            x, y = index % inner + 1, index // inner + 1
            if _removal_keeps_connected(free, x, y):
                free[y, x] = False
                placed += 1
            else:
                skipped.append(index)
        if len(skipped) == len(order):  # cannot happen (see above); guards against an endless loop
            raise RuntimeError(f"could not place {target} obstacles on a {size} x {size} grid")
        order = skipped
    return ~free


class Maze2DMultiGoalEnv(gym.Env):
    """Discrete multi-goal maze of the HRL-MG paper (Yan, Luo & Xu 2024, Section 5.1).

    The agent walks on the free cells of an ``n x n`` maze and must visit all ``n_goals`` goal cells,
    in any order; a goal counts as reached the first time the agent stands on it (whichever goal it
    was heading for). Conventions (coordinates, actions, reward) are in the module docstring.

    Observation (the package's ``Dict`` layout, all ``float64`` except ``"reached"``):

    * ``"observation"``: ``(x, y)`` followed by the ``(2k+1) x (2k+1)`` local wall view around the
      agent, flattened row-major (1 = wall, 0 = free; cells outside the grid count as wall), length
      ``2 + (2k+1)**2``. :meth:`local_view` gives the view as a 2-D array.
    * ``"achieved_goal"``: ``(x, y)``;
    * ``"desired_goals"``: the goal cells, shape ``(n_goals, 2)``;
    * ``"reached"``: ``MultiBinary(n_goals)``, which goals are already reached.

    ``info`` holds ``is_success`` (all goals reached), ``goals_reached`` (how many) and
    ``newly_reached`` (bool mask of the goals reached on this step).

    ``observation_table`` (read-only, ``(n, n, 2 + (2k+1)**2)`` indexed ``[y, x]``) holds the
    ``"observation"`` vector of every cell; ``step`` only looks it up.

    ``reset(options=...)`` accepts ``"start"``, a cell ``(x, y)``, and ``"goals"``, an array
    ``(n_goals, 2)`` of cells, to pin them (both must be free cells, the goals distinct and the start
    reaching none of them).

    :param m: difficulty, an integer in ``[0, 19]``; the grid side is ``n = 11 + 2 m``. Default 0.
    :param size: alternative to ``m``: the grid side ``n`` itself, an odd integer in ``[11, 49]``.
    :param n_goals: number of goals per episode, at least 1 and at most the free cells minus one.
    :param view_grid: radius ``k`` of the local view, an integer in ``[0, n - 2]`` (``k = 1``: a 3 x 3
        view; ``n - 2`` already shows the whole grid from every free cell).
    :param maze_seed: seed of the wall layout (``np.random.default_rng(maze_seed)``), an integer
        ``>= 0``; the layout does not change with ``reset(seed=...)``.
    :param layout: the interior, ``"maze"`` (default: the perfect maze of the paper's figure, with
        ``loop_fraction``), ``"obstacles"`` (an open grid with scattered single-cell obstacles at
        ``obstacle_density``, the free cells kept connected by skipping any obstacle that would cut
        them in two; see :func:`generate_obstacles`) or ``"room"`` (the open grid without obstacles,
        the calibrated layout of the paper's Fig. 4: ``"obstacles"`` at density 0). They are drawn
        from ``np.random.default_rng(maze_seed)``; the ``"maze"`` walls are those of earlier versions.
    :param loop_fraction: share in ``[0, 1]`` of the walls left between two maze rooms that are
        removed to add loops; 0 keeps a perfect maze. Only for ``layout="maze"``: an open grid has
        no rooms, so a non-zero value with ``"obstacles"`` or ``"room"`` is an error.
    :param obstacle_density: share in ``[0, 1)`` of the interior cells that are obstacles, only for
        ``layout="obstacles"``; ``None`` gives 0.2 there (and 0 with ``"room"``). Given with ``"maze"``
        or ``"room"`` it is an error (neither has obstacles to scale).
    :param max_episode_steps: step limit; ``None`` gives ``(n * n // 2) * n_goals``, i.e. a
        per-goal budget of half the number of grid cells.
    :param goal_test: ``"box"`` (per-dimension threshold) or ``"euclidean"`` (radius).
    :param goal_threshold: threshold of the goal test; ``None`` keeps 0.5, an exact cell match.
    :param render_mode: ``None``, ``"rgb_array"`` (a numpy image, :attr:`cell_pixels` pixels per
        cell: walls dark, free cells light, agent red, unreached goals yellow, reached goals blue,
        subgoal markers as green frames) or ``"human"`` (the same image in a matplotlib window).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    #: Side of a cell in the rendered image, in pixels.
    cell_pixels = 16

    def __init__(
        self,
        m: int | None = None,
        size: int | None = None,
        n_goals: int = 2,
        view_grid: int = 1,
        maze_seed: int = 0,
        loop_fraction: float = 0.0,
        max_episode_steps: int | None = None,
        goal_test: str | GoalTestMode = "box",
        goal_threshold: float | np.ndarray | None = None,
        render_mode: str | None = None,
        layout: str = "maze",
        obstacle_density: float | None = None,
    ) -> None:
        super().__init__()
        self._n = self._check_size(m, size)
        self.m = (self._n - 11) // 2
        # from any free cell a radius of n - 2 already shows the whole grid; more would only add
        # wall padding (and allocate an (n, n, (2k+1)**2) observation table)
        if not _is_int(view_grid) or not 0 <= view_grid <= self._n - 2:
            raise ValueError(
                f"view_grid must be an integer in [0, {self._n - 2}] for this {self._n} x {self._n} grid (k of the "
                f"(2k+1)x(2k+1) view; k = n - 2 already shows the whole grid), got {view_grid!r}"
            )
        if not _is_int(maze_seed) or maze_seed < 0:
            raise ValueError(f"maze_seed must be an integer >= 0, got {maze_seed!r}")
        if isinstance(loop_fraction, bool) or not isinstance(loop_fraction, int | float | np.number):
            raise ValueError(f"loop_fraction must be a number in [0, 1], got {loop_fraction!r}")
        if not 0.0 <= float(loop_fraction) <= 1.0:
            raise ValueError(f"loop_fraction must be in [0, 1], got {loop_fraction}")
        self.layout = self._check_layout(layout, float(loop_fraction), obstacle_density)
        #: share of obstacles of the open layouts (0 for ``"room"``); None with ``"maze"``
        self.obstacle_density: float | None = {
            "maze": None,
            "room": 0.0,
            "obstacles": float(DEFAULT_OBSTACLE_DENSITY if obstacle_density is None else obstacle_density),
        }[self.layout]
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.view_grid = int(view_grid)
        self.maze_seed = int(maze_seed)
        self.loop_fraction = float(loop_fraction)
        self.render_mode = render_mode
        n = self._n

        rng = np.random.default_rng(self.maze_seed)
        if self.obstacle_density is None:
            self._walls = generate_maze(n, rng, self.loop_fraction)
        else:
            self._walls = generate_obstacles(n, rng, self.obstacle_density)
        self._walls.setflags(write=False)
        ys, xs = np.nonzero(~self._walls)  # row-major order: cell index y * n + x increases
        self._free_cells = np.stack([xs, ys], axis=1).astype(np.int64)
        self._free_cells.setflags(write=False)
        # the free cells' indices y * n + x, increasing (row-major order)
        self._free_flat = ys.astype(np.int64) * n + xs.astype(np.int64)

        if not _is_int(n_goals) or not 1 <= n_goals <= xs.size - 1:
            raise ValueError(
                f"n_goals must be an integer in [1, {xs.size - 1}] for this maze (its free cells minus one "
                f"for the start), got {n_goals!r}"
                + ("; a lower obstacle_density leaves more free cells" if self.layout == "obstacles" else "")
            )
        self._n_goals = int(n_goals)
        self._max_episode_steps = check_max_episode_steps(max_episode_steps, (n * n // 2) * self._n_goals)

        # One goal test for end goals, one for subgoals, both on the free interior [1, n-2]^2.
        test = make_goal_test(CELL_THRESHOLD, goal_test, goal_threshold)
        cell_space = spaces.Box(1.0, float(n - 2), shape=(2,), dtype=np.float64)
        projection = Projection((0, 1), np.full(2, 1.0), np.full(2, float(n - 2)))
        self._goal_spec = GoalSpec(
            goal_space=cell_space,
            goal_projection=projection,
            goal_test=test,
            subgoal_space=cell_space,
            subgoal_projection=projection,
            subgoal_test=GoalTest(CELL_THRESHOLD.copy(), GoalTestMode.BOX),
            # the cells a subgoal can name: the free ones (a wall cell can never be reached)
            subgoal_cells=self._free_cells.astype(np.float64),
        )

        side = 2 * self.view_grid + 1
        state_dim = 2 + side * side
        state_low = np.zeros(state_dim)
        state_high = np.ones(state_dim)
        state_low[:2], state_high[:2] = 1.0, float(n - 2)
        self.observation_space = multi_goal_observation_space(
            spaces.Box(state_low, state_high, dtype=np.float64), cell_space, self._n_goals
        )
        self.action_space = spaces.Discrete(4)

        # Tables computed once so that `step` is a lookup: the observation vector of every cell,
        # (n, n, state_dim) indexed [y, x], and the cell each action leads to.
        padded = np.pad(self._walls, self.view_grid, constant_values=True)
        views = np.lib.stride_tricks.sliding_window_view(padded, (side, side))  # (n, n, side, side)
        grid_y, grid_x = np.mgrid[0:n, 0:n]
        table = np.empty((n, n, state_dim), dtype=np.float64)
        table[..., 0], table[..., 1] = grid_x, grid_y
        table[..., 2:] = views.reshape(n, n, side * side)
        table.setflags(write=False)
        self.observation_table = table
        # Per-cell rows (views into the table), indexed by y * n + x; `step` copies one of them.
        self._obs_rows = list(table.reshape(n * n, state_dim))
        self._pos_rows = list(table.reshape(n * n, state_dim)[:, :2])
        moves = np.empty((n * n, 4), dtype=np.int64)
        for a, (dx, dy) in enumerate(ACTION_OFFSETS):
            tx, ty = np.clip(grid_x + dx, 0, n - 1), np.clip(grid_y + dy, 0, n - 1)
            target = np.where(self._walls[ty, tx], grid_y * n + grid_x, ty * n + tx)
            moves[:, a] = target.reshape(-1)
        self._moves: list[list[int]] = moves.tolist()

        self._tracker = MultiGoalTracker(test, self._n_goals)
        self._goals = np.zeros((self._n_goals, 2), dtype=np.int64)
        self._goals_f = np.zeros((self._n_goals, 2), dtype=np.float64)
        self._goals_at: list[tuple[int, ...]] = [()] * (n * n)
        self._start_cell = -1
        self._cell = -1
        self._elapsed = 0
        # True until reset() and again once an episode has ended (terminated or truncated)
        self._needs_reset = True
        self._subgoal_markers = np.zeros((0, 2), dtype=np.int64)
        self._distance_cache: dict[int, np.ndarray] = {}
        self._pair_test: np.ndarray | None = None
        self._figure: Any = None
        self._image: Any = None

    @staticmethod
    def _check_layout(layout: Any, loop_fraction: float, obstacle_density: Any) -> str:
        """Validate ``layout`` and the keywords that belong to one layout only; return the layout."""
        if not isinstance(layout, str) or layout not in LAYOUTS:
            raise ValueError(f"layout must be one of {list(LAYOUTS)}, got {layout!r}")
        if layout != "maze" and loop_fraction != 0.0:
            raise ValueError(
                f"loop_fraction must be 0 with layout={layout!r} (it removes walls between maze rooms, and an "
                f"open grid has none; use layout='obstacles' with obstacle_density), got {loop_fraction}"
            )
        if obstacle_density is None:
            return layout
        if layout == "maze":
            raise ValueError(
                f"obstacle_density is only for layout='obstacles' (the maze has no obstacles; use loop_fraction "
                f"to open it up), got obstacle_density={obstacle_density!r} with layout='maze'"
            )
        if layout == "room":
            raise ValueError(
                f"obstacle_density is only for layout='obstacles' (the room is the open grid without obstacles: "
                f"use layout='obstacles' to scatter some), got obstacle_density={obstacle_density!r} with "
                "layout='room'"
            )
        if isinstance(obstacle_density, bool) or not isinstance(obstacle_density, int | float | np.number):
            raise ValueError(f"obstacle_density must be a number in [0, 1), got {obstacle_density!r}")
        if not 0.0 <= float(obstacle_density) < 1.0:
            raise ValueError(f"obstacle_density must be in [0, 1), got {obstacle_density}")
        return layout

    @staticmethod
    def _check_size(m: int | None, size: int | None) -> int:
        lo, hi = M_RANGE
        if m is not None and (not _is_int(m) or not lo <= m <= hi):
            raise ValueError(f"m must be an integer in [{lo}, {hi}] (n = 11 + 2m), got {m!r}")
        if size is not None and (not _is_int(size) or not 11 + 2 * lo <= size <= 11 + 2 * hi or size % 2 == 0):
            raise ValueError(f"size must be an odd integer in [{11 + 2 * lo}, {11 + 2 * hi}], got {size!r}")
        if m is not None and size is not None and size != 11 + 2 * m:
            raise ValueError(f"m and size disagree: m={m} means size {11 + 2 * m}, got size={size}")
        if size is not None:
            return int(size)
        return 11 + 2 * int(m if m is not None else 0)

    # ------------------------------------------------------------------ properties

    @property
    def n_goals(self) -> int:
        return self._n_goals

    @property
    def size(self) -> int:
        """Grid side ``n``."""
        return self._n

    @property
    def max_episode_steps(self) -> int:
        return self._max_episode_steps

    @property
    def goal_spec(self) -> GoalSpec:
        return self._goal_spec

    @property
    def walls(self) -> np.ndarray:
        """Bool ``(n, n)`` array indexed ``[y, x]``, True on walls (a copy)."""
        return self._walls.copy()

    @property
    def goals(self) -> np.ndarray:
        """Goal cells of the episode, int ``(n_goals, 2)`` rows ``(x, y)`` (a copy)."""
        self._require_reset()
        return self._goals.copy()

    @property
    def reached(self) -> np.ndarray:
        """Which goals are reached, int8 ``(n_goals,)`` (a copy)."""
        return self._tracker.reached.copy()

    @property
    def start(self) -> np.ndarray:
        """Start cell ``(x, y)`` of the episode (a new array)."""
        self._require_reset()
        return self._cell_xy(self._start_cell)

    @property
    def position(self) -> np.ndarray:
        """Current cell ``(x, y)`` (a new array)."""
        self._require_reset()
        return self._cell_xy(self._cell)

    @property
    def elapsed_steps(self) -> int:
        return self._elapsed

    def free_cells(self) -> np.ndarray:
        """All free cells, int ``(k, 2)`` rows ``(x, y)``, in row-major order (a copy)."""
        return self._free_cells.copy()

    def wall_rectangles(self) -> np.ndarray:
        """The walls as rectangles ``[x_min, y_min, x_max, y_max]``, float ``(k, 4)``.

        Cells are unit squares centred on their integer coordinates; each maximal horizontal run of
        wall cells in a row is one rectangle. For plots shared with the MuJoCo environments.
        """
        rects = []
        for y in range(self._n):
            row = self._walls[y]
            x = 0
            while x < self._n:
                if row[x]:
                    x0 = x
                    while x < self._n and row[x]:
                        x += 1
                    rects.append((x0 - 0.5, y - 0.5, x - 0.5, y + 0.5))
                else:
                    x += 1
        return np.array(rects, dtype=np.float64).reshape(-1, 4)

    def local_view(self, cell: np.ndarray | None = None) -> np.ndarray:
        """The ``(2k+1, 2k+1)`` wall view (int8, 1 = wall) around ``cell`` (default: the agent).

        Indexed ``[dy + k, dx + k]``: row 0 is the row above the agent. The same numbers as
        ``observation[2:]`` reshaped.
        """
        if cell is None:
            self._require_reset()
            index = self._cell
        else:
            index = self._cell_index(cell, "cell", need_free=False)
        side = 2 * self.view_grid + 1
        return self._obs_rows[index][2:].reshape(side, side).astype(np.int8)

    def distances_from(self, cell: np.ndarray) -> np.ndarray:
        """Shortest-path step counts from the free ``cell`` to every cell, int ``(n, n)`` ``[y, x]``.

        Breadth-first search over the free cells; -1 on walls and unreachable cells. Cached per source.
        """
        source = self._cell_index(cell, "cell")
        if source not in self._distance_cache:
            dist = [-1] * (self._n * self._n)
            dist[source] = 0
            queue = deque([source])
            moves = self._moves
            while queue:
                here = queue.popleft()
                for there in moves[here]:
                    if dist[there] < 0:
                        dist[there] = dist[here] + 1
                        queue.append(there)
            table = np.array(dist, dtype=np.int64).reshape(self._n, self._n)
            table.setflags(write=False)
            self._distance_cache[source] = table
        return self._distance_cache[source].copy()

    def shortest_path_length(self, a: np.ndarray, b: np.ndarray) -> int:
        """Fewest steps from free cell ``a`` to free cell ``b`` (-1 if unreachable; BFS)."""
        self._cell_index(b, "b")
        x, y = (int(v) for v in np.asarray(b).reshape(2))
        return int(self.distances_from(a)[y, x])

    def set_subgoal_markers(self, subgoals: np.ndarray | None) -> None:
        """Cells to mark as subgoals in the rendering (rounded, clipped to the grid); ``None`` clears.

        ``subgoals`` has shape ``(2,)`` or ``(k, 2)``. Markers are cleared by ``reset``.
        """
        if subgoals is None:
            self._subgoal_markers = np.zeros((0, 2), dtype=np.int64)
            return
        points = np.asarray(subgoals, dtype=np.float64).reshape(-1, 2)
        if not np.all(np.isfinite(points)):
            raise ValueError("subgoal markers must be finite (x, y) points")
        self._subgoal_markers = np.clip(np.rint(points), 0, self._n - 1).astype(np.int64)

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        if options is not None and not isinstance(options, Mapping):
            raise ValueError(
                f"options must be None or a dict with keys among ['start', 'goals'], got {options!r} "
                f"({type(options).__name__})"
            )
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"start", "goals"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; accepted: 'start', 'goals'")
        start_cell = self._cell_index(options["start"], "options['start']") if "start" in options else None
        pinned_goals = self._check_goals(options["goals"]) if options.get("goals") is not None else None
        goals, hits, start_cell = self._draw_episode(self.np_random, start_cell, pinned_goals)

        # The goal test, applied once per episode: every free cell against every goal. The result is
        # a lookup cell index -> indices of the goals reached on that cell, so that `step` need not
        # call the test (this is the same test that relabelling uses, evaluated ahead of time).
        goals_at: list[tuple[int, ...]] = [()] * (self._n * self._n)
        for row in np.flatnonzero(hits.any(axis=1)):
            x, y = self._free_cells[row]
            goals_at[int(y) * self._n + int(x)] = tuple(int(i) for i in np.flatnonzero(hits[row]))

        self._goals = np.asarray(goals, dtype=np.int64).copy()
        self._goals_f = self._goals.astype(np.float64)
        self._goals_at = goals_at
        self._tracker.reset(self._goals_f)
        self._start_cell = self._cell = start_cell
        self._elapsed = 0
        self._needs_reset = False
        self._subgoal_markers = np.zeros((0, 2), dtype=np.int64)
        if self.render_mode == "human":
            self.render()
        return self._observation(), self._tracker.info(np.zeros(self._n_goals, dtype=bool))

    def _draw_episode(
        self, rng: np.random.Generator, start_cell: int | None = None, goals: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """One episode's goals and start, drawn with ``rng`` by the rules of :meth:`reset` (which calls it).

        Goals: ``n_goals`` distinct free cells (``rng.choice`` without replacement), leaving out the
        cells a pinned start would already reach; start: a free cell that reaches no goal
        (``rng.choice``). ``start_cell`` (a cell index ``y * n + x``) and ``goals`` (checked cells
        ``(n_goals, 2)``) pin them instead.

        :return: the goals, int ``(n_goals, 2)`` rows ``(x, y)``; the goal test of every free cell
            against every goal, bool ``(n_free, n_goals)`` (rows in :meth:`free_cells` order); the
            start's cell index ``y * n + x``.
        """
        test = self._goal_spec.goal_test
        free = self._free_cells.astype(np.float64)
        if goals is None:
            allowed = np.ones(free.shape[0], dtype=bool)
            if start_cell is not None:  # goals the pinned start would already reach are left out
                allowed &= ~test(free, self._cell_xy(start_cell).astype(np.float64))
            candidates = np.flatnonzero(allowed)
            if candidates.size < self._n_goals:
                raise ValueError(
                    f"only {candidates.size} free cells are outside the goal test of the start; "
                    f"lower goal_threshold or n_goals ({self._n_goals})"
                )
            goals = self._free_cells[rng.choice(candidates, size=self._n_goals, replace=False)]
        hits = np.asarray(test(free[:, None, :], goals[None, :, :].astype(np.float64)), dtype=bool)
        if start_cell is None:
            candidates = np.flatnonzero(~hits.any(axis=1))
            if candidates.size == 0:
                raise ValueError("every free cell reaches a goal under the goal test; lower goal_threshold")
            x, y = self._free_cells[rng.choice(candidates)]
            start_cell = int(y) * self._n + int(x)
        elif hits[np.searchsorted(self._free_flat, start_cell)].any():
            reached = np.flatnonzero(hits[np.searchsorted(self._free_flat, start_cell)]).tolist()
            raise ValueError(
                f"options['start'] {self._cell_xy(start_cell).tolist()} already reaches goal(s) "
                f"{reached}; pin a start that reaches no goal"
            )
        return np.asarray(goals, dtype=np.int64), hits, int(start_cell)

    def free_cell_goal_test(self) -> np.ndarray:
        """The goal test between free cells, bool ``(n_free, n_free)`` indexed ``[cell, goal cell]``.

        Entry ``[i, j]`` tells whether standing on free cell ``i`` reaches a goal on free cell ``j``
        (rows of :meth:`free_cells`): the environment's goal test, evaluated once for every pair and
        cached (read-only). With the default test it is the identity.
        """
        if self._pair_test is None:
            test = self._goal_spec.goal_test
            free = self._free_cells.astype(np.float64)
            table = np.empty((free.shape[0], free.shape[0]), dtype=bool)
            for lo in range(0, free.shape[0], 256):  # chunks bound the (rows, n_free, 2) temporary
                table[lo : lo + 256] = test(free[lo : lo + 256, None, :], free[None, :, :])
            table.setflags(write=False)
            self._pair_test = table
        return self._pair_test

    def draw_episodes(self, count: int, rng: np.random.Generator | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Starts and goals of ``count`` episodes at once, by :meth:`reset`'s rules.

        For learners that run many episodes on this layout without stepping the environment (the
        vectorised :class:`~sb3_hrlmg.qlearning.QLearning`). The rules are reset's: the goals are
        ``n_goals`` distinct free cells, every ordered choice equally likely; the start is a free
        cell that reaches none of them under the goal test (:meth:`free_cell_goal_test`), each
        equally likely. The distribution is reset's, the random stream is not: the draws are
        vectorised (uniform cells, rows with a repeated goal or a start that reaches a goal drawn
        again, which keeps the distribution uniform; after 1,000 rounds the rows left are drawn
        one by one from the allowed cells). The environment's own episode is left alone.

        :param count: episodes to draw, ``>= 0``.
        :param rng: the generator to draw with (default: the environment's ``np_random``).
        :return: starts, int ``(count,)``, and goals, int ``(count, n_goals)`` in listed order, both
            as free-cell numbers (rows of :meth:`free_cells`).
        :raises ValueError: when every free cell reaches a goal of a draw (lower ``goal_threshold``).
        """
        if not _is_int(count) or count < 0:
            raise ValueError(f"count must be an integer >= 0, got {count!r}")
        rng = self.np_random if rng is None else rng
        n_free, n_goals = self._free_cells.shape[0], self._n_goals
        goals = rng.integers(n_free, size=(count, n_goals))
        for _ in range(1_000):
            ordered = np.sort(goals, axis=1)
            repeated = np.flatnonzero((ordered[:, 1:] == ordered[:, :-1]).any(axis=1))
            if repeated.size == 0:
                break
            goals[repeated] = rng.integers(n_free, size=(repeated.size, n_goals))
        else:
            for i in repeated.tolist():
                goals[i] = rng.choice(n_free, size=n_goals, replace=False)
        reach = self.free_cell_goal_test()
        starts = rng.integers(n_free, size=count)
        for _ in range(1_000):
            blocked = np.flatnonzero(reach[starts[:, None], goals].any(axis=1))
            if blocked.size == 0:
                break
            starts[blocked] = rng.integers(n_free, size=blocked.size)
        else:
            for i in blocked.tolist():
                candidates = np.flatnonzero(~reach[:, goals[i]].any(axis=1))
                if candidates.size == 0:
                    raise ValueError("every free cell reaches a goal under the goal test; lower goal_threshold")
                starts[i] = rng.choice(candidates)
        return starts.astype(np.int64), goals.astype(np.int64)

    def transition_table(self) -> np.ndarray:
        """The cell each action leads to, int ``(n * n, 4)`` indexed ``[y * n + x, action]`` (a copy).

        A move into a wall stays in place: the table :meth:`step` looks up.
        """
        return np.array(self._moves, dtype=np.int64)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], SupportsFloat, bool, bool, dict[str, Any]]:
        if self._needs_reset:
            raise RuntimeError(
                "call reset() before step(): "
                + ("the episode has ended (terminated or truncated)" if self._cell >= 0 else "no episode started")
            )
        # a Python int is what the learners pass; anything else is checked, not truncated by int()
        a = action if type(action) is int else _action_index(action)
        if not 0 <= a < 4:
            raise ValueError(f"action must be in {{0, 1, 2, 3}} (up, down, left, right), got {action!r}")
        cell = self._cell = self._moves[self._cell][a]
        self._elapsed += 1
        tracker = self._tracker
        newly = np.zeros(self._n_goals, dtype=bool)
        goals_here = self._goals_at[cell]
        if goals_here:
            reached = tracker.reached
            for i in goals_here:
                if not reached[i]:
                    reached[i] = 1
                    newly[i] = True
            tracker.n_reached = int(reached.sum())
        terminated = tracker.n_reached == self._n_goals
        truncated = not terminated and self._elapsed >= self._max_episode_steps
        self._needs_reset = terminated or truncated
        obs = {
            "observation": self._obs_rows[cell].copy(),
            "achieved_goal": self._pos_rows[cell].copy(),
            "desired_goals": self._goals_f.copy(),
            "reached": tracker.reached.copy(),
        }
        if self.render_mode == "human":
            self.render()
        return obs, 0.0 if terminated else -1.0, terminated, truncated, tracker.info(newly)

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode is None:
            gym.logger.warn("render() called with render_mode=None; pass render_mode='rgb_array' or 'human'")
            return None
        image = self._draw()
        if self.render_mode == "rgb_array":
            return image
        import matplotlib.pyplot as plt  # only needed for on-screen rendering

        if self._figure is None or not plt.fignum_exists(self._figure.number):
            plt.ion()
            self._figure, ax = plt.subplots()
            ax.set_axis_off()
            self._image = ax.imshow(image)
        else:
            self._image.set_data(image)
        self._figure.canvas.draw_idle()
        plt.pause(1.0 / self.metadata["render_fps"])
        return None

    def close(self) -> None:
        if self._figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self._figure)
            self._figure = self._image = None
        super().close()

    # ------------------------------------------------------------------ helpers

    def _require_reset(self) -> None:
        if self._cell < 0:
            raise RuntimeError("call reset() first")

    def _cell_xy(self, index: int) -> np.ndarray:
        return np.array([index % self._n, index // self._n], dtype=np.int64)

    def _observation(self) -> dict[str, np.ndarray]:
        return {
            "observation": self._obs_rows[self._cell].copy(),
            "achieved_goal": self._pos_rows[self._cell].copy(),
            "desired_goals": self._goals_f.copy(),
            "reached": self._tracker.reached.copy(),
        }

    def _cell_index(self, cell: Any, name: str, need_free: bool = True) -> int:
        """Validate one cell ``(x, y)`` and return its index ``y * n + x``."""
        point = np.asarray(cell)
        hi = self._n - 1
        if point.shape != (2,) or not np.issubdtype(point.dtype, np.number):
            raise ValueError(f"{name} must be one cell (x, y) of integers in [0, {hi}], got {cell!r}")
        if not np.all(np.isfinite(point)) or not np.all(point == np.rint(point)):
            raise ValueError(f"{name} must have integer coordinates in [0, {hi}], got {cell!r}")
        x, y = int(point[0]), int(point[1])
        if not (0 <= x <= hi and 0 <= y <= hi):
            raise ValueError(f"{name} {(x, y)} is outside the grid: x and y must be in [0, {hi}]")
        if need_free and self._walls[y, x]:
            raise ValueError(f"{name} {(x, y)} is a wall; it must be a free cell (see free_cells())")
        return y * self._n + x

    def _check_goals(self, goals: Any) -> np.ndarray:
        array = np.asarray(goals)
        if self._n_goals == 1 and array.shape == (2,):
            array = array.reshape(1, 2)
        if array.shape != (self._n_goals, 2):
            raise ValueError(
                f"options['goals'] must have shape (n_goals, 2) = ({self._n_goals}, 2) of cells (x, y) in "
                f"[0, {self._n - 1}], got shape {array.shape}"
            )
        indices = [self._cell_index(g, f"options['goals'][{i}]") for i, g in enumerate(array)]
        if len(set(indices)) != len(indices):
            raise ValueError(f"options['goals'] must be distinct cells, got {array.tolist()}")
        return np.array([[i % self._n, i // self._n] for i in indices], dtype=np.int64)

    def _draw(self) -> np.ndarray:
        """The maze as an RGB image ``(n * p, n * p, 3)``, ``p = cell_pixels``."""
        p = self.cell_pixels
        colours = np.where(self._walls[..., None], _WALL_RGB, _FREE_RGB).astype(np.uint8)
        if self._cell >= 0:
            for (x, y), done in zip(self._goals, self._tracker.reached, strict=True):
                colours[y, x] = _REACHED_RGB if done else _GOAL_RGB
        image = np.repeat(np.repeat(colours, p, axis=0), p, axis=1)
        frame = max(1, p // 8)
        for x, y in self._subgoal_markers:
            cell = image[y * p : (y + 1) * p, x * p : (x + 1) * p]
            cell[:frame], cell[-frame:], cell[:, :frame], cell[:, -frame:] = (_SUBGOAL_RGB,) * 4
        if self._cell >= 0:
            x, y = self._cell % self._n, self._cell // self._n
            inset = max(1, p // 5)
            image[y * p + inset : (y + 1) * p - inset, x * p + inset : (x + 1) * p - inset] = _AGENT_RGB
        return image
