"""Tests of the discrete multi-goal maze ``Maze2DMultiGoal-v0``."""

from __future__ import annotations

import hashlib
from collections import deque

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_hrlmg  # noqa: F401  (registers the ids)
from sb3_hrlmg import HRLMG
from sb3_hrlmg.envs.maze import ACTION_OFFSETS, Maze2DMultiGoalEnv, generate_maze
from sb3_hrlmg.qlearning import QLearning

UP, DOWN, LEFT, RIGHT = 0, 1, 2, 3


def reachable_cells(walls: np.ndarray, source: tuple[int, int]) -> set[tuple[int, int]]:
    """Independent BFS over the free cells of ``walls`` (indexed [y, x])."""
    seen = {source}
    queue = deque([source])
    while queue:
        x, y = queue.popleft()
        for dx, dy in ACTION_OFFSETS:
            nxt = (x + dx, y + dy)
            if not walls[nxt[1], nxt[0]] and nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return seen


def path_actions(env: Maze2DMultiGoalEnv, start: np.ndarray, target: np.ndarray) -> list[int]:
    """Actions of a shortest path from ``start`` to ``target`` (descending the BFS distances)."""
    dist = env.distances_from(target)
    actions, (x, y) = [], (int(start[0]), int(start[1]))
    while dist[y, x] > 0:
        for a, (dx, dy) in enumerate(ACTION_OFFSETS):
            if dist[y + dy, x + dx] == dist[y, x] - 1:
                actions.append(a)
                x, y = x + dx, y + dy
                break
    return actions


def far_pair(env: Maze2DMultiGoalEnv) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A start, a goal on its shortest path to a far cell, and that far cell."""
    free = env.free_cells()
    start = free[0]
    dist = env.distances_from(start)
    far = free[np.argmax(dist[free[:, 1], free[:, 0]])]
    path = [start]
    for a in path_actions(env, start, far):
        dx, dy = ACTION_OFFSETS[a]
        path.append(path[-1] + np.array([dx, dy]))
    return start, path[len(path) // 2], far


@pytest.mark.parametrize("n_goals", [1, 2, 5])
def test_env_checkers(n_goals: int) -> None:
    gym_check_env(Maze2DMultiGoalEnv(n_goals=n_goals), skip_render_check=True)
    gym_check_env(gym.make("Maze2DMultiGoal-v0", n_goals=n_goals, render_mode="rgb_array").unwrapped)
    sb3_check_env(Maze2DMultiGoalEnv(n_goals=n_goals), warn=False)


def test_registered_id_has_no_time_limit_wrapper() -> None:
    env = gym.make("Maze2DMultiGoal-v0", m=1)
    assert isinstance(env.unwrapped, Maze2DMultiGoalEnv)
    assert env.spec is not None and env.spec.max_episode_steps is None
    assert env.unwrapped.max_episode_steps == (13 * 13 // 2) * 2


@pytest.mark.parametrize("m", [0, 1, 7, 19])
def test_grid_size(m: int) -> None:
    env = Maze2DMultiGoalEnv(m=m)
    n = 11 + 2 * m
    assert env.size == n and env.walls.shape == (n, n)
    assert env.walls[0].all() and env.walls[-1].all() and env.walls[:, 0].all() and env.walls[:, -1].all()
    assert np.array_equal(Maze2DMultiGoalEnv(size=n).walls, env.walls)


@pytest.mark.parametrize("k", [0, 1, 2])
def test_observation_layout(k: int) -> None:
    env = Maze2DMultiGoalEnv(m=2, view_grid=k, n_goals=3)
    obs, _ = env.reset(seed=3)
    assert obs["observation"].shape == (2 + (2 * k + 1) ** 2,)
    assert obs["observation"].dtype == np.float64
    assert obs["desired_goals"].shape == (3, 2) and obs["reached"].shape == (3,)
    for _ in range(50):
        x, y = env.position
        np.testing.assert_array_equal(obs["observation"][:2], [x, y])
        np.testing.assert_array_equal(obs["achieved_goal"], [x, y])
        padded = np.pad(env.walls, k, constant_values=True)
        expected = padded[y : y + 2 * k + 1, x : x + 2 * k + 1]
        np.testing.assert_array_equal(env.local_view(), expected)
        np.testing.assert_array_equal(obs["observation"][2:], expected.reshape(-1))
        assert env.local_view()[k, k] == 0  # the agent stands on a free cell
        assert env.observation_space.contains(obs)
        obs, *_ = env.step(int(env.np_random.integers(4)))


def test_start_and_goals_on_distinct_free_cells() -> None:
    env = Maze2DMultiGoalEnv(m=0, n_goals=5)
    walls = env.walls
    for seed in range(200):
        obs, _ = env.reset(seed=seed)
        cells = np.vstack([env.start[None], env.goals])
        assert not walls[cells[:, 1], cells[:, 0]].any()
        assert len({tuple(c) for c in cells}) == 6
        np.testing.assert_array_equal(obs["desired_goals"], env.goals)
        assert not obs["reached"].any()


@pytest.mark.parametrize(("m", "maze_seed", "loops"), [(0, 0, 0.0), (5, 1, 0.0), (19, 2, 0.0), (8, 3, 0.3)])
def test_maze_is_connected(m: int, maze_seed: int, loops: float) -> None:
    env = Maze2DMultiGoalEnv(m=m, maze_seed=maze_seed, loop_fraction=loops)
    free = {tuple(int(v) for v in c) for c in env.free_cells()}
    assert reachable_cells(env.walls, next(iter(free))) == free
    rooms = (env.size - 1) // 2
    if loops == 0.0:  # a perfect maze: rooms plus the rooms - 1 passages of a spanning tree
        assert len(free) == 2 * rooms**2 - 1
    else:
        assert len(free) > 2 * rooms**2 - 1


def test_walls_block_moves() -> None:
    env = Maze2DMultiGoalEnv(m=3)
    walls = env.walls
    checked = 0
    for x, y in env.free_cells()[:40]:
        for a, (dx, dy) in enumerate(ACTION_OFFSETS):
            env.reset(options={"start": (x, y)})
            env.step(a)
            expected = (x, y) if walls[y + dy, x + dx] else (x + dx, y + dy)
            assert tuple(env.position) == expected
            checked += int(walls[y + dy, x + dx])
    assert checked > 0


def test_goal_on_the_way_is_marked_and_termination() -> None:
    env = Maze2DMultiGoalEnv(m=2, n_goals=2)
    start, middle, far = far_pair(env)
    # Heading for goal 0 (far) passes goal 1 (middle) first, which counts as reached.
    obs, _ = env.reset(options={"start": start, "goals": np.stack([far, middle])})
    actions = path_actions(env, start, far)
    assert env.shortest_path_length(start, far) == len(actions)
    rewards = []
    for t, a in enumerate(actions):
        obs, reward, terminated, truncated, info = env.step(a)
        rewards.append(reward)
        last = t == len(actions) - 1
        assert terminated == last and not truncated
        assert info["is_success"] == last
        if np.array_equal(env.position, middle):
            assert info["newly_reached"].tolist() == [False, True]
        if last:
            assert info["newly_reached"].tolist() == [True, False]
    assert rewards == [-1.0] * (len(actions) - 1) + [0.0]
    assert obs["reached"].tolist() == [1, 1] and info["goals_reached"] == 2


def test_truncation_at_step_limit() -> None:
    env = Maze2DMultiGoalEnv(m=2, max_episode_steps=7)
    start, middle, far = far_pair(env)
    env.reset(options={"start": start, "goals": np.stack([middle, far])})
    for t in range(7):
        *_, terminated, truncated, info = env.step(UP)
        assert not terminated and truncated == (t == 6)
        assert not info["is_success"]


def test_step_needs_reset_first_and_after_the_episode_ends() -> None:
    env = Maze2DMultiGoalEnv(m=2, n_goals=1, max_episode_steps=3)  # the class itself: no OrderEnforcing wrapper
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\): no episode started"):
        env.step(UP)
    start, _, far = far_pair(env)
    env.reset(options={"start": start, "goals": far[None]})
    for _ in range(3):
        *_, terminated, truncated, _ = env.step(UP)
    assert truncated and not terminated  # ended by the environment's own step limit
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\): the episode has ended"):
        env.step(UP)
    first = path_actions(env, start, far)[0]
    next_cell = start + np.array(ACTION_OFFSETS[first])
    env.reset(options={"start": start, "goals": next_cell[None]})
    *_, terminated, truncated, _ = env.step(first)
    assert terminated and not truncated
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\): the episode has ended"):
        env.step(UP)
    np.testing.assert_array_equal(env.position, next_cell)  # the finished episode can still be read
    env.reset(seed=1)
    env.step(UP)  # a new episode steps again


def test_seeding() -> None:
    def rollout(seed: int) -> list[np.ndarray]:
        env = Maze2DMultiGoalEnv(m=1, n_goals=3)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        out = [obs["observation"], obs["desired_goals"]]
        for _ in range(30):
            obs, *_ = env.step(env.action_space.sample())
            out.append(obs["observation"])
        return out

    for a, b in zip(rollout(5), rollout(5), strict=True):
        np.testing.assert_array_equal(a, b)
    env = Maze2DMultiGoalEnv(m=1, n_goals=3)
    goals = {env.reset(seed=s)[0]["desired_goals"].tobytes() for s in range(5)}
    assert len(goals) == 5


def test_maze_seed_fixes_layout() -> None:
    np.testing.assert_array_equal(Maze2DMultiGoalEnv(m=4).walls, Maze2DMultiGoalEnv(m=4, maze_seed=0).walls)
    env = Maze2DMultiGoalEnv(m=4, maze_seed=7)
    before = env.walls
    env.reset(seed=123)
    np.testing.assert_array_equal(env.walls, before)
    np.testing.assert_array_equal(Maze2DMultiGoalEnv(m=4, maze_seed=7).walls, before)
    assert not np.array_equal(Maze2DMultiGoalEnv(m=4, maze_seed=8).walls, before)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"m": -1}, "m must be"),
        ({"m": 20}, "m must be"),
        ({"m": 1.5}, "m must be"),
        ({"size": 12}, "size must be"),
        ({"size": 51}, "size must be"),
        ({"m": 0, "size": 13}, "disagree"),
        ({"view_grid": -1}, "view_grid"),
        ({"n_goals": 0}, "n_goals"),
        ({"n_goals": 49}, "n_goals"),
        ({"maze_seed": -3}, "maze_seed"),
        ({"loop_fraction": 1.5}, "loop_fraction"),
        ({"max_episode_steps": 0}, "max_episode_steps"),
        ({"goal_test": "manhattan"}, "goal_test"),
        ({"render_mode": "ansi"}, "render_mode"),
    ],
)
def test_bad_kwargs(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Maze2DMultiGoalEnv(**kwargs)


def test_bad_reset_options() -> None:
    env = Maze2DMultiGoalEnv(m=0, n_goals=2)
    free = env.free_cells()
    wall = np.argwhere(env.walls)[0][::-1]  # (x, y) of a wall cell
    cases = [
        ({"goals": np.stack([free[0], wall])}, r"options\['goals'\]\[1\].*wall"),
        ({"goals": np.stack([free[0], (11, 3)])}, r"outside the grid.*\[0, 10\]"),
        ({"goals": np.stack([free[0], (-1, 3)])}, "outside the grid"),
        ({"goals": free[:3]}, r"shape \(n_goals, 2\)"),
        ({"goals": np.stack([free[0], free[0]])}, "distinct"),
        ({"goals": np.stack([free[0], free[1] + 0.5])}, "integer"),
        ({"start": wall}, r"options\['start'\].*wall"),
        ({"start": (3, 30)}, "outside the grid"),
        ({"start": free[0], "goals": free[:2]}, "already reaches"),
        ({"begin": free[0]}, "unknown reset options"),
    ]
    for options, match in cases:
        with pytest.raises(ValueError, match=match):
            env.reset(options=options)


def test_goal_spec() -> None:
    env = Maze2DMultiGoalEnv(m=0)
    spec = env.goal_spec
    assert spec.goal_dim == spec.subgoal_dim == 2
    obs, _ = env.reset(seed=0)
    assert not spec.goal_test(spec.goal_projection(obs["observation"]), obs["desired_goals"]).any()
    cell = np.array([3.0, 5.0])
    assert spec.goal_test(cell, cell) and not spec.goal_test(cell, cell + np.array([1.0, 0.0]))
    assert spec.subgoal_test(spec.subgoal_projection(np.r_[cell, 0.0]), cell + np.array([0.4, -0.3]))
    euclid = Maze2DMultiGoalEnv(goal_test="euclidean").goal_spec.goal_test
    assert euclid(cell, cell) and not euclid(cell, cell + np.array([0.0, 1.0]))
    # A Euclidean radius of 1 also accepts the neighbours of a goal: pin the start two steps before it.
    wide = Maze2DMultiGoalEnv(goal_test="euclidean", goal_threshold=1.0)
    start, _, far = far_pair(wide)
    actions = path_actions(wide, start, far)
    path = [start]
    for a in actions[:3]:
        path.append(path[-1] + np.array(ACTION_OFFSETS[a]))
    wide.reset(options={"start": path[0], "goals": np.stack([path[2], far])})
    *_, info = wide.step(actions[0])
    assert info["newly_reached"].tolist() == [True, False]


def test_returned_arrays_are_copies() -> None:
    env = Maze2DMultiGoalEnv()
    obs, _ = env.reset(seed=1)
    obs["observation"][:] = -5
    obs["desired_goals"][:] = -5
    obs["reached"][:] = 1
    env.goals[:] = 0
    obs2, *_ = env.step(UP)
    assert obs2["observation"].min() >= 0 and obs2["desired_goals"].min() >= 1
    assert not obs2["reached"].any()


def test_geometry_helpers() -> None:
    env = Maze2DMultiGoalEnv(m=3)
    rects = env.wall_rectangles()
    assert rects.shape[1] == 4
    area = np.sum((rects[:, 2] - rects[:, 0]) * (rects[:, 3] - rects[:, 1]))
    assert area == env.walls.sum()
    centres = np.argwhere(env.walls)[:, ::-1]  # (x, y) of every wall cell lies inside a rectangle
    inside = (
        (centres[:, None, 0] > rects[None, :, 0])
        & (centres[:, None, 0] < rects[None, :, 2])
        & (centres[:, None, 1] > rects[None, :, 1])
        & (centres[:, None, 1] < rects[None, :, 3])
    )
    assert inside.any(axis=1).all()
    a = env.free_cells()[0]
    assert env.shortest_path_length(a, a) == 0
    with pytest.raises(ValueError, match="wall"):
        env.shortest_path_length(a, (0, 0))


def test_rgb_render() -> None:
    env = Maze2DMultiGoalEnv(m=0, n_goals=2, render_mode="rgb_array")
    p = env.cell_pixels
    start, middle, far = far_pair(env)
    env.reset(options={"start": start, "goals": np.stack([far, middle])})
    image = env.render()
    assert isinstance(image, np.ndarray)
    assert image.shape == (11 * p, 11 * p, 3) and image.dtype == np.uint8
    assert len(np.unique(image.reshape(-1, 3), axis=0)) >= 4  # walls, free, agent, goals

    def corner(cell: np.ndarray, img: np.ndarray) -> np.ndarray:
        return img[cell[1] * p + 2, cell[0] * p + 2]

    before = corner(middle, image)
    for a in path_actions(env, start, middle):
        env.step(a)
    after = corner(middle, env.render())
    assert not np.array_equal(before, after)
    np.testing.assert_array_equal(corner(far, env.render()), corner(far, image))  # still unreached

    env.set_subgoal_markers(np.array([far[0] + 0.2, far[1] - 0.3]))
    marked = env.render()
    assert not np.array_equal(marked[far[1] * p, far[0] * p], image[far[1] * p, far[0] * p])
    env.set_subgoal_markers(None)
    cleared = env.render()
    np.testing.assert_array_equal(cleared[far[1] * p, far[0] * p], image[far[1] * p, far[0] * p])


@pytest.mark.parametrize("action", [-0.5, 1.7, 2.0, "2", True, np.True_, np.array([1]), np.array(1.0), None])
def test_actions_that_are_not_integers_are_refused(action: object) -> None:
    env = Maze2DMultiGoalEnv(m=0)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action must be an integer in \{0, 1, 2, 3\}"):
        env.step(action)


@pytest.mark.parametrize("action", [2, np.int64(2), np.int8(2), np.array(2), np.array(2, dtype=np.uint8)])
def test_integer_actions_of_every_kind_move_alike(action: object) -> None:
    env = Maze2DMultiGoalEnv(m=0)
    env.reset(seed=0)
    expected = Maze2DMultiGoalEnv(m=0)
    expected.reset(seed=0)
    np.testing.assert_array_equal(env.step(action)[0]["observation"], expected.step(LEFT)[0]["observation"])
    with pytest.raises(ValueError, match=r"action must be in \{0, 1, 2, 3\}"):
        env.step(np.int64(4))


def test_view_grid_larger_than_the_grid_is_refused() -> None:
    with pytest.raises(ValueError, match=r"view_grid must be an integer in \[0, 9\] for this 11 x 11 grid"):
        Maze2DMultiGoalEnv(m=0, view_grid=10_000)
    with pytest.raises(ValueError, match=r"view_grid must be an integer in \[0, 9\]"):
        Maze2DMultiGoalEnv(m=0, view_grid=10)
    whole = Maze2DMultiGoalEnv(m=0, view_grid=9)  # the largest: the whole grid from every free cell
    whole.reset(seed=0)
    x, y = whole.position
    view = whole.local_view()
    np.testing.assert_array_equal(view[9 - y : 9 - y + 11, 9 - x : 9 - x + 11], whole.walls.astype(np.int8))


# ---------------------------------------------------------------------- layouts


@pytest.mark.parametrize(
    ("m", "maze_seed", "loops", "digest"),
    [
        # sha256 of np.packbits(walls) from the generator before `layout` existed (commit 5d552f1)
        (0, 0, 0.0, "76beb097405ff58c"),
        (0, 3, 0.0, "5a615ccb679cbf3c"),
        (5, 1, 0.0, "5b8002e40ecd71d6"),
        (8, 7, 0.3, "519bbc209f77c098"),
        (19, 2, 0.0, "6fdc778a9203bd55"),
    ],
)
def test_maze_layout_is_unchanged(m: int, maze_seed: int, loops: float, digest: str) -> None:
    env = Maze2DMultiGoalEnv(m=m, maze_seed=maze_seed, loop_fraction=loops, layout="maze")
    expected = generate_maze(11 + 2 * m, np.random.default_rng(maze_seed), loops)
    np.testing.assert_array_equal(env.walls, expected)
    np.testing.assert_array_equal(Maze2DMultiGoalEnv(m=m, maze_seed=maze_seed, loop_fraction=loops).walls, expected)
    assert hashlib.sha256(np.packbits(env.walls).tobytes()).hexdigest()[:16] == digest
    assert env.layout == "maze" and env.obstacle_density is None


@pytest.mark.parametrize(
    ("m", "maze_seed", "density"), [(0, 0, 0.2), (0, 5, 0.5), (3, 1, 0.0), (5, 2, 0.3), (8, 3, 0.7)]
)
def test_obstacles_layout(m: int, maze_seed: int, density: float) -> None:
    env = Maze2DMultiGoalEnv(m=m, maze_seed=maze_seed, layout="obstacles", obstacle_density=density, n_goals=1)
    walls, n = env.walls, env.size
    assert walls[0].all() and walls[-1].all() and walls[:, 0].all() and walls[:, -1].all()
    interior = walls[1:-1, 1:-1]
    assert interior.sum() == round(density * (n - 2) ** 2)  # the count is exact, not trimmed afterwards
    free = {tuple(int(v) for v in c) for c in env.free_cells()}
    assert len(free) == (n - 2) ** 2 - interior.sum()
    assert reachable_cells(walls, next(iter(free))) == free
    np.testing.assert_array_equal(
        Maze2DMultiGoalEnv(m=m, maze_seed=maze_seed, layout="obstacles", obstacle_density=density, n_goals=1).walls,
        walls,
    )
    if density > 0.0:
        other = Maze2DMultiGoalEnv(m=m, maze_seed=maze_seed + 1, layout="obstacles", obstacle_density=density)
        assert not np.array_equal(other.walls, walls)
    # downstream tables follow the walls: subgoal cells, observation table, distances
    spec = env.goal_spec
    assert spec.subgoal_cells is not None
    np.testing.assert_array_equal(spec.subgoal_cells, env.free_cells().astype(np.float64))
    x, y = env.free_cells()[0]
    np.testing.assert_array_equal(env.local_view(np.array([x, y])), walls[y - 1 : y + 2, x - 1 : x + 2].astype(np.int8))
    dist = env.distances_from(np.array([x, y]))
    assert (dist[~walls] >= 0).all() and (dist[walls] == -1).all()


def test_obstacles_default_density_and_env_checkers() -> None:
    env = Maze2DMultiGoalEnv(layout="obstacles")
    assert env.obstacle_density == 0.2 and env.layout == "obstacles"
    assert env.walls[1:-1, 1:-1].sum() == round(0.2 * 81)
    assert env.max_episode_steps == (11 * 11 // 2) * 2  # the default limit depends on n only
    gym_check_env(gym.make("Maze2DMultiGoal-v0", layout="obstacles", render_mode="rgb_array").unwrapped)
    sb3_check_env(Maze2DMultiGoalEnv(layout="obstacles", n_goals=3), warn=False)
    rendered = Maze2DMultiGoalEnv(layout="obstacles", render_mode="rgb_array")
    rendered.reset(seed=0)
    image = rendered.render()
    assert image is not None and image.shape == (11 * 16, 11 * 16, 3)


@pytest.mark.parametrize(("m", "maze_seed"), [(0, 0), (5, 0), (5, 3), (10, 1)])
def test_room_layout_is_the_obstacles_layout_without_obstacles(m: int, maze_seed: int) -> None:
    # the calibration (results/maze_calibration.md) ran `layout="obstacles", obstacle_density=0.0`: the
    # named room must be that task exactly, episodes included
    room = Maze2DMultiGoalEnv(m=m, maze_seed=maze_seed, layout="room")
    open_grid = Maze2DMultiGoalEnv(m=m, maze_seed=maze_seed, layout="obstacles", obstacle_density=0.0)
    assert room.layout == "room" and room.obstacle_density == 0.0
    n = room.size
    assert not room.walls[1:-1, 1:-1].any() and len(room.free_cells()) == (n - 2) ** 2
    np.testing.assert_array_equal(room.walls, open_grid.walls)
    first, second = room.reset(seed=7)[0], open_grid.reset(seed=7)[0]
    for key in first:
        np.testing.assert_array_equal(first[key], second[key])
    gym_check_env(gym.make("Maze2DMultiGoal-v0", m=m, layout="room").unwrapped)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"layout": "rooms"}, r"layout must be one of \['maze', 'obstacles', 'room'\]"),
        ({"layout": None}, "layout must be"),
        ({"layout": "obstacles", "loop_fraction": 0.3}, "loop_fraction must be 0 with layout='obstacles'"),
        ({"layout": "obstacles", "obstacle_density": 1.0}, r"obstacle_density must be in \[0, 1\)"),
        ({"layout": "obstacles", "obstacle_density": -0.1}, r"obstacle_density must be in \[0, 1\)"),
        ({"layout": "obstacles", "obstacle_density": "dense"}, "obstacle_density must be a number"),
        ({"layout": "obstacles", "obstacle_density": True}, "obstacle_density must be a number"),
        ({"obstacle_density": 0.2}, "obstacle_density is only for layout='obstacles'"),
        ({"layout": "obstacles", "obstacle_density": 0.99}, "n_goals.*obstacle_density"),
        ({"layout": "room", "obstacle_density": 0.0}, "obstacle_density is only for layout='obstacles'.*'room'"),
        ({"layout": "room", "loop_fraction": 0.5}, "loop_fraction must be 0 with layout='room'"),
    ],
)
def test_bad_layout_kwargs(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Maze2DMultiGoalEnv(**kwargs)


def test_learners_run_on_the_obstacles_layout() -> None:
    model = HRLMG(
        gym.make("Maze2DMultiGoal-v0", m=0, layout="obstacles"),
        seed=0,
        horizon=4,
        buffer_size=2_000,
        batch_size=16,
        gradient_steps=1,
        learning_starts=50,
        net_arch=(16, 16),
    )
    model.learn(200)
    assert model.num_timesteps >= 200
    q_model = QLearning(gym.make("Maze2DMultiGoal-v0", layout="obstacles", obstacle_density=0.3), seed=0)
    q_model.learn(2_000)
    free = Maze2DMultiGoalEnv(layout="obstacles", obstacle_density=0.3).free_cells()
    assert q_model.n_free_cells == len(free)
    with pytest.raises(ValueError, match="layout, maze_seed"):  # a Q-table is tied to its layout
        q_model.set_env(gym.make("Maze2DMultiGoal-v0"))
        q_model.learn(10)
