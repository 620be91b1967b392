"""Tests of the MuJoCo multi-goal environments (ant and point, reacher and four rooms)."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_hrlmg  # noqa: F401  (registers the ids)
from sb3_hrlmg.envs import mjcf
from sb3_hrlmg.envs.ant import AntMultiGoalEnv
from sb3_hrlmg.envs.arenas import FourRoomsArena
from sb3_hrlmg.envs.mujoco_multigoal import GOAL_RGBA, REACHED_RGBA, SUBGOAL_RGBA
from sb3_hrlmg.envs.point import PointFourRoomsMultiGoalEnv, PointMultiGoalEnv

REACHER_IDS = ["AntMultiGoal-v0", "PointMultiGoal-v0"]
FOUR_ROOMS_IDS = ["AntFourRoomsMultiGoal-v0", "PointFourRoomsMultiGoal-v0"]
ALL_IDS = REACHER_IDS + FOUR_ROOMS_IDS
#: The paper's largest goal count per arena.
LARGEST = {
    "AntMultiGoal-v0": 10,
    "PointMultiGoal-v0": 10,
    "AntFourRoomsMultiGoal-v0": 8,
    "PointFourRoomsMultiGoal-v0": 8,
}


def make(env_id: str, **kwargs):
    return gym.make(env_id, **kwargs).unwrapped


@pytest.mark.parametrize("env_id", ALL_IDS)
@pytest.mark.parametrize("size", ["one", "two", "largest"])
def test_env_checkers(env_id: str, size: str) -> None:
    n_goals = {"one": 1, "two": 2, "largest": LARGEST[env_id]}[size]
    env = gym.make(env_id, n_goals=n_goals)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        # The "human" render mode needs a display; rgb_array is tested in test_render.
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    assert obs["desired_goals"].shape == (n_goals, env.unwrapped.goal_spec.goal_dim)
    assert env.unwrapped.max_episode_steps == env.unwrapped.single_goal_max_steps * n_goals
    env.close()


@pytest.mark.parametrize("env_id", ALL_IDS)
def test_episodes_after_a_seed_do_not_depend_on_the_steps_taken(env_id: str) -> None:
    # why: two models tested on one seed meet the same episodes (goals and start), which the
    # paired selector comparisons of Table 3 (the _swap_ and _learned_as_built rows) rely on
    def episode_starts(steps_per_episode: tuple[int, ...]) -> list[np.ndarray]:
        env = gym.make(env_id, n_goals=3)
        env.reset(seed=10_001)
        env.action_space.seed(0)
        starts = []
        for steps in steps_per_episode:
            for _ in range(steps):
                env.step(env.action_space.sample())
            obs, _ = env.reset()
            starts.append(np.concatenate([obs["desired_goals"].ravel(), obs["observation"]]))
        return starts

    for short, long in zip(episode_starts((2, 40, 1)), episode_starts((60, 1, 9)), strict=True):
        np.testing.assert_array_equal(short, long)


def test_spaces_and_goal_spec() -> None:
    ant = make("AntMultiGoal-v0")
    obs, _ = ant.reset(seed=3)
    spec = ant.goal_spec
    assert obs["observation"].shape == (29,) and obs["achieved_goal"].shape == (3,)
    assert spec.subgoal_dim == 5 and ant.action_space.shape == (8,)
    np.testing.assert_array_equal(spec.goal_projection(obs["observation"]), obs["achieved_goal"])
    np.testing.assert_allclose(ant.goal_spec.subgoal_space.high, [11.75, 11.75, 1.0, 3.0, 3.0])
    np.testing.assert_allclose(ant.goal_spec.subgoal_test.threshold, [0.5, 0.5, 0.2, 0.5, 0.5])
    # Initial state of the HAC ant.
    np.testing.assert_allclose(obs["observation"][2:15], [0.55, 1, 0, 0, 0, 0, 1, 0, -1, 0, -1, 0, 1])
    np.testing.assert_array_equal(obs["observation"][:2], ant.start_xy)
    assert np.all(obs["observation"][15:] == 0)
    assert ant.frame_skip == 15 and ant.model.opt.timestep == pytest.approx(0.02)
    np.testing.assert_allclose(ant.model.actuator_gear[:, 0], 16.0)
    four = make("AntFourRoomsMultiGoal-v0")
    np.testing.assert_allclose(four.model.actuator_gear[:, 0], 15.0)
    np.testing.assert_allclose(four.goal_spec.goal_test.threshold, [0.4, 0.4, 0.2])
    np.testing.assert_allclose(four.goal_spec.subgoal_test.threshold, [0.4, 0.4, 0.2, 0.8, 0.8])
    assert four.arena.wall_rectangles().shape == (10, 4)
    point = make("PointMultiGoal-v0", goal_test="euclidean")
    obs, _ = point.reset(seed=0)
    assert obs["observation"].shape == (4,) and point.goal_spec.goal_test.mode.value == "euclidean"
    # Vectorised goal test: a batch of achieved goals against the desired ones.
    batch = np.repeat(obs["achieved_goal"][None], 5, axis=0)
    assert point.goal_spec.goal_test(batch, obs["desired_goals"][0]).shape == (5,)


@pytest.mark.parametrize("env_id", REACHER_IDS)
def test_reacher_sampling(env_id: str) -> None:
    env = make(env_id, n_goals=10)
    test = env.goal_spec.goal_test
    for seed in range(100):
        obs, _ = env.reset(seed=seed)
        start, goals = env.start_xy, env.goals
        assert np.all(np.abs(start) <= 9.5) and np.all(np.abs(goals[:, :2]) <= 9.5)
        assert np.all(np.linalg.norm(goals[:, :2] - start, axis=1) >= 8.0)
        for i in range(len(goals)):
            assert np.all(test.distinct(goals[i], np.delete(goals, i, axis=0)))
        if goals.shape[1] == 3:
            assert np.all((goals[:, 2] >= 0.45) & (goals[:, 2] <= 0.55))
        assert not obs["reached"].any()


@pytest.mark.parametrize("env_id", FOUR_ROOMS_IDS)
def test_four_rooms_sampling(env_id: str) -> None:
    env = make(env_id, n_goals=8)
    rooms_seen = set()
    for seed in range(100):
        env.reset(seed=seed)
        start, goals = env.start_xy, env.goals
        start_room = int(FourRoomsArena.room_of(start))
        goal_rooms = FourRoomsArena.room_of(goals[:, :2])
        rooms_seen.add(start_room)
        assert np.all(goal_rooms != start_room)
        for xy in (start, *goals[:, :2]):
            assert np.all((np.abs(xy) >= 3.0) & (np.abs(xy) <= 6.5))
            assert not env.arena.in_wall(xy)
        for i in range(len(goals)):
            assert np.all(env.goal_spec.goal_test.distinct(goals[i], np.delete(goals, i, axis=0)))
    assert rooms_seen == {0, 1, 2, 3}


def test_four_rooms_doorways() -> None:
    arena = FourRoomsArena()
    # rooms are numbered around the centre: neighbours differ by one (mod 4), opposites by two
    assert [[arena.doorways_between(a, b) for b in range(4)] for a in range(4)] == [
        [0, 1, 2, 1],
        [1, 0, 1, 2],
        [2, 1, 0, 1],
        [1, 2, 1, 0],
    ]
    for x, y in arena.doorways:
        centre = np.array([x, y])
        assert not arena.in_wall(centre, 1.0)  # a 3 m gap: 1 m either side of its centre is free
        # the gap lies on an axis, between the inner wall (to 3.5 m) and the outer wall's stub (from 6.5 m)
        outward = centre / np.linalg.norm(centre)
        assert arena.in_wall(centre - 1.75 * outward, 0.0) and arena.in_wall(centre + 1.75 * outward, 0.0)


def test_largest_capacity_samples() -> None:
    capacity = FourRoomsArena().max_goals(PointFourRoomsMultiGoalEnv(n_goals=1).goal_spec.goal_test)
    env = PointFourRoomsMultiGoalEnv(n_goals=capacity)
    for seed in range(5):
        env.reset(seed=seed)


@pytest.mark.parametrize("env_id", ["PointMultiGoal-v0", "PointFourRoomsMultiGoal-v0"])
def test_point_does_not_pass_walls(env_id: str) -> None:
    env = make(env_id, n_goals=1)
    radius = env.body.radius
    if env_id == "PointMultiGoal-v0":
        start, goal, push, limit = (10.0, 0.0), (-5.0, 0.0), (1.0, 0.3), 11.75 - radius
    else:  # the inner wall at x in [-0.5, 0.5] for |y| <= 3.5, pushed from room 0
        start, goal, push, limit = (3.0, 2.0), (-5.0, -5.0), (-1.0, 0.0), -(0.5 - radius)
    env.reset(seed=0, options={"start": start, "goals": np.array([goal])})
    xs = []
    for _ in range(150):
        obs, *_ = env.step(np.array(push, dtype=np.float32))
        xs.append(obs["observation"][0])
        np.testing.assert_array_equal(env.goal_spec.goal_projection(obs["observation"]), obs["achieved_goal"])
    # The impact is soft (up to 0.1 into the wall), the resting contact firm.
    assert (max(xs) if push[0] > 0 else -min(xs)) <= abs(limit) + 0.15
    x = xs[-1]
    if env_id == "PointMultiGoal-v0":
        assert 11.0 < x <= limit + 0.05
    else:
        assert 0.5 + radius - 0.05 <= x < 1.0
    assert env.arena.contains(obs["observation"][:2])


@pytest.mark.parametrize("env_id", ["AntMultiGoal-v0", "AntFourRoomsMultiGoal-v0"])
def test_ant_does_not_pass_walls(env_id: str) -> None:
    env = make(env_id, n_goals=1)
    wall = env.arena.interior_high[0]
    start = np.array([wall - 1.2, 0.0]) if env_id == "AntMultiGoal-v0" else np.array([wall - 1.2, 5.0])
    env.reset(seed=0, options={"start": start})
    env.data.qvel[0] = 6.0  # throw the ant at the wall, then act randomly
    env.action_space.seed(0)
    for _ in range(100):
        obs, _, _, _, info = env.step(env.action_space.sample())
        torso = obs["observation"][:2]
        assert torso[0] < wall - 0.2
        assert env.arena.contains(torso) and not env.arena.in_wall(torso)
        assert isinstance(info["fell_over"], bool)


def test_goal_passed_on_the_way_and_termination() -> None:
    env = make("PointMultiGoal-v0", n_goals=2)
    # Goal 0 is the far one: the point passes goal 1 on the way.
    goals = np.array([[6.0, 0.0], [0.0, 0.0]])
    obs, info = env.reset(seed=0, options={"start": (-6.0, 0.0), "goals": goals})
    assert info["goals_reached"] == 0
    reached_order = []
    for t in range(1, 200):  # noqa: B007 (t is checked after the loop)
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0], dtype=np.float32))
        for i in np.flatnonzero(info["newly_reached"]):
            reached_order.append(int(i))
            np.testing.assert_allclose(env.model.site_rgba[env._goal_sites[i]], REACHED_RGBA)
        assert terminated == bool(obs["reached"].all()) == info["is_success"]
        assert reward == (1.0 if terminated else 0.0)
        assert info["goals_reached"] == int(obs["reached"].sum())
        if terminated:
            break
    assert reached_order == [1, 0]
    assert terminated and not truncated and t < 100
    np.testing.assert_array_equal(obs["reached"], [1, 1])


def test_truncation_and_default_limits() -> None:
    # Through the class: gym.make consumes max_episode_steps itself (it adds a TimeLimit wrapper).
    env = PointFourRoomsMultiGoalEnv(n_goals=2, max_episode_steps=5)
    assert env.max_episode_steps == 5
    env.reset(seed=0)
    for t in range(1, 6):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample() * 0)
        assert truncated == (t == 5) and not terminated
    assert make("AntMultiGoal-v0", n_goals=3).max_episode_steps == 1500
    assert make("AntFourRoomsMultiGoal-v0", n_goals=2).max_episode_steps == 1400


def test_pinned_goal_at_start_is_reached_at_reset() -> None:
    env = make("PointMultiGoal-v0", n_goals=2)
    obs, info = env.reset(seed=0, options={"start": (1.0, 1.0), "goals": np.array([[1.2, 1.0], [5.0, 5.0]])})
    np.testing.assert_array_equal(obs["reached"], [1, 0])
    assert info["goals_reached"] == 1


def test_determinism() -> None:
    actions = np.random.default_rng(0).uniform(-1, 1, size=(30, 8)).astype(np.float32)

    def rollout(seed: int) -> tuple[np.ndarray, np.ndarray]:
        env = make("AntMultiGoal-v0", n_goals=3)
        obs, _ = env.reset(seed=seed)
        goals = obs["desired_goals"]
        states = [env.step(a)[0]["observation"] for a in actions]
        return goals, np.array(states)

    goals_a, states_a = rollout(7)
    goals_b, states_b = rollout(7)
    goals_c, _ = rollout(8)
    np.testing.assert_array_equal(goals_a, goals_b)
    np.testing.assert_array_equal(states_a, states_b)
    assert not np.allclose(goals_a, goals_c)


@pytest.mark.parametrize(
    ("env_id", "kwargs", "options"),
    [
        ("PointMultiGoal-v0", {"n_goals": 0}, None),
        ("PointMultiGoal-v0", {"n_goals": 1000}, None),
        ("AntFourRoomsMultiGoal-v0", {"n_goals": 1000}, None),
        ("PointMultiGoal-v0", {"goal_test": "manhattan"}, None),
        ("PointMultiGoal-v0", {"goal_threshold": -0.5}, None),
        ("PointMultiGoal-v0", {"n_subgoal_markers": -1}, None),
        ("PointMultiGoal-v0", {"n_goals": 1}, {"goals": np.array([[20.0, 0.0]])}),
        ("PointFourRoomsMultiGoal-v0", {"n_goals": 1}, {"goals": np.array([[0.0, 2.0]])}),
        ("PointMultiGoal-v0", {"n_goals": 2}, {"goals": np.array([[1.0, 0.0], [1.2, 0.0]])}),
        ("PointMultiGoal-v0", {"n_goals": 2}, {"goals": np.array([[1.0, 0.0]])}),
        ("AntMultiGoal-v0", {"n_goals": 1}, {"goals": np.array([[1.0, 0.0]])}),
        ("AntFourRoomsMultiGoal-v0", {"n_goals": 1}, {"start": (0.2, 2.0)}),
        ("AntMultiGoal-v0", {"n_goals": 1}, {"start": (11.5, 0.0)}),
        ("PointMultiGoal-v0", {"n_goals": 1}, {"start": (1.0, 2.0, 3.0)}),
        ("PointMultiGoal-v0", {"n_goals": 1}, {"begin": (1.0, 2.0)}),
    ],
)
def test_bad_input_raises(env_id: str, kwargs: dict, options: dict | None) -> None:
    with pytest.raises(ValueError):
        env = make(env_id, **kwargs)
        env.reset(seed=0, options=options)


def test_bad_step_limit_raises() -> None:
    with pytest.raises(ValueError):
        AntMultiGoalEnv(max_episode_steps=-1)
    with pytest.raises(ValueError):
        PointMultiGoalEnv(max_episode_steps=0)


def test_bad_action_raises() -> None:
    env = make("PointMultiGoal-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(ValueError):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    # Out-of-range actions are clipped to the action space, with a warning (once per environment).
    with pytest.warns(UserWarning, match="clipped"):
        env.step(np.array([5.0, -5.0], dtype=np.float32))
    np.testing.assert_array_equal(env.data.ctrl, [1.0, -1.0])


@pytest.mark.parametrize("env_id", ["PointMultiGoal-v0", "AntFourRoomsMultiGoal-v0"])
def test_render_and_markers(env_id: str) -> None:
    env = gym.make(env_id, n_goals=2, render_mode="rgb_array", width=96, height=64)
    u = env.unwrapped
    env.reset(seed=0)
    image = env.render()
    assert image.shape == (64, 96, 3) and image.dtype == np.uint8
    assert image.std() > 5.0
    np.testing.assert_allclose(u.model.site_rgba[u._goal_sites], np.tile(GOAL_RGBA, (2, 1)))
    assert np.all(u.model.site_rgba[u._subgoal_sites, 3] == 0.0)
    u.set_subgoal_markers(np.array([[1.0, 2.0, 0.5, 0.0, 0.0]]))
    np.testing.assert_allclose(u.model.site_rgba[u._subgoal_sites[0]], SUBGOAL_RGBA)
    np.testing.assert_allclose(u.data.site_xpos[u._subgoal_sites[0]], [1.0, 2.0, 0.5])
    assert u.model.site_rgba[u._subgoal_sites[1], 3] == 0.0
    with_marker = env.render()
    assert not np.array_equal(image, with_marker)
    u.set_subgoal_markers(None)
    assert np.all(u.model.site_rgba[u._subgoal_sites, 3] == 0.0)
    with pytest.raises(ValueError):
        u.set_subgoal_markers(np.zeros((3, 2)))
    env.close()


def test_markers_do_not_affect_physics() -> None:
    plain = make("PointMultiGoal-v0", n_goals=1, n_subgoal_markers=0)
    marked = make("PointMultiGoal-v0", n_goals=1, n_subgoal_markers=3)
    for env in (plain, marked):
        env.reset(seed=1, options={"start": (0.0, 0.0)})
    marked.set_subgoal_markers(np.array([[0.5, 0.0], [1.0, 0.0], [2.0, 0.0]]))
    for _ in range(30):
        a = np.array([1.0, 0.0], dtype=np.float32)
        np.testing.assert_array_equal(plain.step(a)[0]["observation"], marked.step(a)[0]["observation"])


def test_point_crossing_time() -> None:
    assert 80 <= mjcf.point_crossing_steps() <= 120


@pytest.mark.parametrize("filename", sorted(mjcf.MODELS))
def test_shipped_assets_match_generator(filename: str) -> None:
    assert mjcf.asset_path(filename).read_text(encoding="utf-8") == mjcf.model_xml(filename)


@pytest.mark.parametrize("env_cls", [PointMultiGoalEnv, PointFourRoomsMultiGoalEnv, AntMultiGoalEnv])
def test_step_needs_reset_first_and_after_the_episode_ends(env_cls: type) -> None:
    env = env_cls(n_goals=1, max_episode_steps=3)  # the class itself: no OrderEnforcing wrapper
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\): no episode started"):
        env.step(action)
    env.reset(seed=0)
    for _ in range(3):
        *_, terminated, truncated, _ = env.step(action)
    assert truncated and not terminated
    with pytest.raises(RuntimeError, match=r"call reset\(\) before step\(\): the episode has ended"):
        env.step(action)
    env.reset(seed=1)
    env.step(action)  # a new episode steps again


def test_step_after_termination_raises() -> None:
    env = PointMultiGoalEnv(n_goals=1)
    env.reset(seed=0, options={"start": (0.0, 0.0), "goals": np.array([[0.7, 0.0]])})
    terminated = False
    for _ in range(50):
        _, reward, terminated, _, _ = env.step(np.array([1.0, 0.0], dtype=np.float32))
        if terminated:
            break
    assert terminated and reward == 1.0
    with pytest.raises(RuntimeError, match="the episode has ended"):
        env.step(np.array([1.0, 0.0], dtype=np.float32))


def test_pinned_start_on_the_only_goal_is_refused() -> None:
    env = make("PointMultiGoal-v0", n_goals=1)
    with pytest.raises(ValueError, match="already reaches every goal"):
        env.reset(seed=0, options={"start": (1.0, 1.0), "goals": np.array([[1.2, 1.0]])})
    with pytest.raises(RuntimeError, match=r"call reset\(\)"):
        env.step(np.zeros(2, dtype=np.float32))
    env.reset(seed=0, options={"start": (1.0, 1.0), "goals": np.array([[5.0, 5.0]])})
    ant = make("AntMultiGoal-v0", n_goals=1)
    start_qpos, _ = ant._initial_state(np.array([1.0, 1.0]))
    with pytest.raises(ValueError, match="already reaches every goal"):
        ant.reset(seed=0, options={"start": (1.0, 1.0), "goals": start_qpos[None, :3]})
