"""Arenas of the MuJoCo multi-goal tasks: walls as data, and the rules that draw starts and goals.

An :class:`Arena` is plain data (a tuple of :class:`Wall` boxes and the interior bounds) plus the
sampling rules of its task. The MJCF generator (:mod:`sb3_hrlmg.envs.mjcf`) builds the walls from
the same data, so the simulation, the plots (:meth:`Arena.wall_rectangles`) and the validation of
pinned starts and goals (:meth:`Arena.contains`, :meth:`Arena.in_wall`) cannot disagree.

Every draw uses the generator it is given (the environment's ``np_random``), never global state.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sb3_hrlmg.envs.core import GoalTest, GoalTestMode

#: Attempts per goal before the whole goal set is redrawn, and redraws before giving up.
_TRIES_PER_GOAL = 2_000
_RESTARTS = 20


@dataclass(frozen=True)
class Wall:
    """An axis-aligned wall box standing on the floor.

    :param center: (x, y) of the box centre.
    :param half_size: (x, y) half-extents.
    :param height: full height (the box spans z in [0, height]).
    """

    center: tuple[float, float]
    half_size: tuple[float, float]
    height: float

    @property
    def rectangle(self) -> tuple[float, float, float, float]:
        """``(x_min, y_min, x_max, y_max)`` of the footprint."""
        (cx, cy), (hx, hy) = self.center, self.half_size
        return (cx - hx, cy - hy, cx + hx, cy + hy)


@dataclass(frozen=True)
class Arena:
    """A walled, square arena with the sampling rules of its task.

    Subclasses fill in the data and implement :meth:`sample_start` and :meth:`_goal_candidate`.

    :param name: short name, used in the MJCF file names.
    :param walls: wall boxes.
    :param interior_low: lower (x, y) corner of the free interior.
    :param interior_high: upper (x, y) corner of the free interior.
    """

    name: str
    walls: tuple[Wall, ...]
    interior_low: tuple[float, float]
    interior_high: tuple[float, float]
    _rects: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        rects = np.array([w.rectangle for w in self.walls], dtype=np.float64).reshape(-1, 4)
        rects.setflags(write=False)
        object.__setattr__(self, "_rects", rects)

    # ----------------------------------------------------------------- geometry
    @property
    def half_extent(self) -> float:
        """Half-size of the square that holds the arena and its walls (for the floor and camera)."""
        return float(np.max(np.abs(self._rects))) if len(self.walls) else float(max(self.interior_high))

    def wall_rectangles(self) -> np.ndarray:
        """Wall footprints, shape ``(k, 4)``, rows ``[x_min, y_min, x_max, y_max]`` (for plots)."""
        return self._rects.copy()

    def contains(self, xy: np.ndarray, margin: float = 0.0) -> bool:
        """Whether ``xy`` lies inside the interior, at least ``margin`` from its border."""
        x, y = float(xy[0]), float(xy[1])
        (lx, ly), (hx, hy) = self.interior_low, self.interior_high
        return lx + margin <= x <= hx - margin and ly + margin <= y <= hy - margin

    def in_wall(self, xy: np.ndarray, margin: float = 0.0) -> bool:
        """Whether ``xy`` lies inside a wall footprint grown by ``margin``."""
        x, y = float(xy[0]), float(xy[1])
        r = self._rects
        inside = (r[:, 0] - margin < x) & (x < r[:, 2] + margin) & (r[:, 1] - margin < y) & (y < r[:, 3] + margin)
        return bool(inside.any())

    # ----------------------------------------------------------------- sampling
    def sample_start(self, rng: np.random.Generator) -> np.ndarray:
        """Draw a start (x, y)."""
        raise NotImplementedError

    def _goal_candidate(self, rng: np.random.Generator, start_xy: np.ndarray) -> np.ndarray | None:
        """One candidate goal (x, y) for the start, or ``None`` when the draw breaks a rule."""
        raise NotImplementedError

    def _goal_region_grid(self, spacing: np.ndarray) -> int:
        """Points of a grid with the given (x, y) spacing inside the goal region of the worst start."""
        raise NotImplementedError

    def max_goals(self, goal_test: GoalTest) -> int:
        """A conservative number of mutually distinct goals the sampler reaches quickly.

        Half of a grid packing whose spacing is just over twice the threshold (any two grid points
        then pass :meth:`GoalTest.distinct`), counted for the start that leaves the smallest goal
        region. Only the x, y thresholds count: other goal dimensions (the ant's z) are not relied
        on to separate goals.
        """
        thr = goal_test.threshold
        euclidean = goal_test.mode is GoalTestMode.EUCLIDEAN
        spacing = np.full(2, 2.0 * thr[0]) if euclidean else 2.0 * thr[:2]
        return max(1, self._goal_region_grid(spacing * 1.01) // 2)

    def sample_goals(
        self,
        rng: np.random.Generator,
        start_xy: np.ndarray,
        n_goals: int,
        goal_test: GoalTest,
        extra_low: tuple[float, ...] = (),
        extra_high: tuple[float, ...] = (),
    ) -> np.ndarray:
        """Draw ``n_goals`` pairwise distinct goals by rejection sampling.

        :param rng: the environment's generator.
        :param start_xy: the episode's start (x, y).
        :param n_goals: number of goals.
        :param goal_test: decides whether two goals are distinct.
        :param extra_low: lower bounds of goal dimensions after (x, y), drawn uniformly.
        :param extra_high: upper bounds of those dimensions.
        :return: goals, shape ``(n_goals, 2 + len(extra_low))``.
        """
        lo, hi = np.asarray(extra_low, dtype=np.float64), np.asarray(extra_high, dtype=np.float64)
        goals = np.empty((n_goals, 2 + lo.size), dtype=np.float64)
        for _ in range(_RESTARTS):
            count = 0
            for _ in range(_TRIES_PER_GOAL * n_goals):
                xy = self._goal_candidate(rng, start_xy)
                if xy is None:
                    continue
                goals[count, :2] = xy
                if lo.size:
                    goals[count, 2:] = rng.uniform(lo, hi)
                if count == 0 or np.all(goal_test.distinct(goals[count], goals[:count])):
                    count += 1
                    if count == n_goals:
                        return goals
        raise RuntimeError(
            f"could not draw {n_goals} distinct goals in the {self.name} arena; lower n_goals or the "
            f"goal threshold (capacity {self.max_goals(goal_test)})"
        )


def _outer_walls(center: float, half_thickness: float, height: float) -> tuple[Wall, ...]:
    """Four walls centred at +-center, long enough to close the corners."""
    length = center + half_thickness
    return (
        Wall((center, 0.0), (half_thickness, length), height),
        Wall((-center, 0.0), (half_thickness, length), height),
        Wall((0.0, center), (length, half_thickness), height),
        Wall((0.0, -center), (length, half_thickness), height),
    )


@dataclass(frozen=True)
class ReacherArena(Arena):
    """The open Ant Reacher arena (HAC): interior [-11.75, 11.75]^2.

    Start and goals (x, y) are uniform on [-sample_bound, sample_bound]^2; each goal is redrawn
    until it lies at least ``min_start_distance`` from the start (Euclidean in x, y) and is distinct
    from the goals drawn before it.

    :param sample_bound: half-size of the sampling square.
    :param min_start_distance: smallest start-to-goal distance.
    """

    name: str = "reacher"
    walls: tuple[Wall, ...] = _outer_walls(12.0, 0.25, 0.8)
    interior_low: tuple[float, float] = (-11.75, -11.75)
    interior_high: tuple[float, float] = (11.75, 11.75)
    sample_bound: float = 9.5
    min_start_distance: float = 8.0

    def sample_start(self, rng: np.random.Generator) -> np.ndarray:
        return rng.uniform(-self.sample_bound, self.sample_bound, size=2)

    def _goal_candidate(self, rng: np.random.Generator, start_xy: np.ndarray) -> np.ndarray | None:
        xy = rng.uniform(-self.sample_bound, self.sample_bound, size=2)
        d = xy - start_xy
        return xy if d[0] * d[0] + d[1] * d[1] >= self.min_start_distance**2 else None

    def _goal_region_grid(self, spacing: np.ndarray) -> int:
        # The excluded disc lies wholly inside the sampling square when the start is at the centre:
        # that start leaves the smallest region.
        b = self.sample_bound
        xs = np.arange(-b, b + 1e-9, spacing[0])
        ys = np.arange(-b, b + 1e-9, spacing[1])
        gx, gy = np.meshgrid(xs, ys)
        return int(np.count_nonzero(gx * gx + gy * gy >= self.min_start_distance**2))


#: Signs of (x, y) in each room of the four-rooms arena.
ROOM_SIGNS = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])


@dataclass(frozen=True)
class FourRoomsArena(Arena):
    """The Ant Four Rooms arena (HAC): interior [-8, 8]^2 split into four rooms with doorways.

    Rooms are the quadrants, 0 = (+, +), 1 = (-, +), 2 = (-, -), 3 = (+, -). A point in room r is
    drawn as (x, y) ~ U[room_low, room_high]^2 with the room's signs. The start room is uniform;
    each goal's room is uniform among the three others. A goal that is not distinct from the goals
    drawn before it is redrawn, room included.

    :param room_low: lower bound of |x|, |y| of sampled points.
    :param room_high: upper bound of |x|, |y| of sampled points.
    """

    name: str = "four_rooms"
    walls: tuple[Wall, ...] = (
        *_outer_walls(8.25, 0.25, 2.0),
        Wall((0.0, 0.0), (0.5, 3.5), 2.0),
        Wall((0.0, 0.0), (3.5, 0.5), 2.0),
        Wall((7.25, 0.0), (0.75, 0.5), 2.0),
        Wall((-7.25, 0.0), (0.75, 0.5), 2.0),
        Wall((0.0, 7.25), (0.5, 0.75), 2.0),
        Wall((0.0, -7.25), (0.5, 0.75), 2.0),
    )
    interior_low: tuple[float, float] = (-8.0, -8.0)
    interior_high: tuple[float, float] = (8.0, 8.0)
    room_low: float = 3.0
    room_high: float = 6.5
    #: (x, y) centres of the four doorways: the gaps between the inner walls (|x| or |y| <= 3.5) and
    #: the stubs on the outer walls (from 6.5), on the axes
    doorways: tuple[tuple[float, float], ...] = ((5.0, 0.0), (0.0, 5.0), (-5.0, 0.0), (0.0, -5.0))

    @staticmethod
    def room_of(xy: np.ndarray) -> np.ndarray:
        """Room index of points ``(..., 2)`` (quadrant by the signs of x and y)."""
        xy = np.asarray(xy)
        pos_x, pos_y = xy[..., 0] >= 0, xy[..., 1] >= 0
        return np.where(pos_y, np.where(pos_x, 0, 1), np.where(pos_x, 3, 2))

    def _in_room(self, rng: np.random.Generator, room: int) -> np.ndarray:
        return ROOM_SIGNS[room] * rng.uniform(self.room_low, self.room_high, size=2)

    def sample_start(self, rng: np.random.Generator) -> np.ndarray:
        return self._in_room(rng, int(rng.integers(4)))

    @staticmethod
    def doorways_between(room_a: int, room_b: int) -> int:
        """Doorways the shortest way from room ``room_a`` to room ``room_b`` crosses: 0 (the same room),
        1 (side by side) or 2 (diagonally opposite)."""
        return min((room_a - room_b) % 4, (room_b - room_a) % 4)

    def _goal_candidate(self, rng: np.random.Generator, start_xy: np.ndarray) -> np.ndarray | None:
        start_room = int(self.room_of(start_xy))
        room = (start_room + 1 + int(rng.integers(3))) % 4
        return self._in_room(rng, room)

    def _goal_region_grid(self, spacing: np.ndarray) -> int:
        side = self.room_high - self.room_low
        per_axis = np.floor(side / spacing + 1e-9).astype(int) + 1
        return 3 * int(per_axis[0] * per_axis[1])


__all__ = ["ROOM_SIGNS", "Arena", "FourRoomsArena", "ReacherArena", "Wall"]
