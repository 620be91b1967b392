"""Gymnasium-Robotics' mazes with n goals (sb3_hrlmg.envs.robotics) and the generic goal-env adapter."""

from __future__ import annotations

import dataclasses
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering (test_the_mazes_render...)

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from gymnasium.utils.env_checker import check_env as gymnasium_check_env
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import sb3_hrlmg
from sb3_hrlmg import HRLMG
from sb3_hrlmg.analysis.evaluation import run_episodes, summarize
from sb3_hrlmg.envs.core import FreeSpace
from sb3_hrlmg.envs.goal_adapter import MultiGoalAdapter
from sb3_hrlmg.envs.robotics import make_goal_maze

pytest.importorskip("gymnasium_robotics")

POINT_MEDIUM = "sb3_hrlmg/PointMaze_Medium-v3"
ANT_UMAZE = "sb3_hrlmg/AntMaze_UMaze-v5"


def _cell(env: gym.Env, xy: np.ndarray) -> tuple[int, int]:
    return tuple(int(v) for v in env.unwrapped.maze.cell_xy_to_rowcol(xy))  # type: ignore[return-value]


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("n_goals", [1, 2])
@pytest.mark.parametrize("env_id", sorted(sb3_hrlmg.envs.ROBOTICS_ENV_IDS))
def test_every_maze_id_passes_both_checkers(env_id: str, n_goals: int) -> None:
    env = gym.make(env_id, n_goals=n_goals)
    gymnasium_check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env)
    spec = env.unwrapped.goal_spec
    assert spec.goal_dim == 2 and spec.goal_test.threshold[0] == 0.45
    maze_limit = gym.spec(sb3_hrlmg.envs.ROBOTICS_ENV_IDS[env_id]).max_episode_steps
    assert env.unwrapped.max_episode_steps == n_goals * maze_limit
    if "AntMaze" in env_id:  # HAC's 5-D subgoal: position, torso height, speeds
        assert spec.subgoal_projection.indices == (0, 1, 2, 15, 16)
        assert env.observation_space["observation"].shape == (29,)


def test_goals_are_distinct_cells_other_than_the_start_and_seeded() -> None:
    env = gym.make(POINT_MEDIUM, n_goals=3)
    seen_start_cells, seen_goal_cells = set(), set()
    for episode in range(60):
        obs, info = env.reset(seed=episode)
        start = _cell(env, obs["achieved_goal"])
        goals = [_cell(env, goal) for goal in obs["desired_goals"]]
        assert len(set(goals)) == 3 and start not in goals
        assert info["goals_reached"] == 0 and obs["reached"].tolist() == [0, 0, 0]
        seen_start_cells.add(start)
        seen_goal_cells.update(goals)
    free_cells = {tuple(cell) for cell in env.unwrapped.goal_cells.tolist()}
    assert seen_goal_cells == free_cells and len(seen_start_cells) > 10  # every cell drawn, starts spread
    again, _ = env.reset(seed=7)
    first, _ = gym.make(POINT_MEDIUM, n_goals=3).reset(seed=7)
    assert np.array_equal(again["desired_goals"], first["desired_goals"])
    assert np.array_equal(again["observation"], first["observation"])


def test_n_goals_beyond_the_maze_is_named() -> None:
    with pytest.raises(ValueError, match=r"n_goals must be an integer in \[1, 6\] for AntMaze_UMaze-v5"):
        gym.make(ANT_UMAZE, n_goals=7)
    with pytest.raises(ValueError, match="n_goals"):
        gym.make(POINT_MEDIUM, n_goals=0)


def test_reset_options_pin_the_episode_and_bad_ones_are_named() -> None:
    env = gym.make(POINT_MEDIUM, n_goals=2)
    goals = np.array([[1.0, 1.0], [-2.0, 2.0]])
    obs, _ = env.reset(seed=0, options={"start_cell": [6, 1], "goals": goals})
    assert _cell(env, obs["achieved_goal"]) == (6, 1)
    assert np.array_equal(obs["desired_goals"], goals)
    with pytest.raises(ValueError, match="start_cell"):
        env.reset(options={"start_cell": [0, 0]})  # a wall
    with pytest.raises(ValueError, match=r"options\['goals'\] must be finite, of shape \(2, 2\)"):
        env.reset(options={"goals": [[0.0, 0.0]]})
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"goal_cell": [1, 1]})
    with pytest.raises(ValueError, match="already reaches every goal"):
        start, _ = env.reset(seed=1)
        env.reset(seed=1, options={"goals": np.repeat(start["achieved_goal"][None], 2, axis=0)})


def test_goals_are_reached_in_any_order_and_the_last_ends_the_episode() -> None:
    env = gym.make(POINT_MEDIUM, n_goals=2)
    start, _ = env.reset(seed=0, options={"start_cell": [6, 1]})
    xy = start["achieved_goal"]
    # the first goal at the start, the second 0.7 to its east, in the same corridor (cells (6, 1), (6, 2))
    goals = np.stack([xy + np.array([0.7, 0.0]), xy + np.array([0.1, 0.0])])
    obs, info = env.reset(seed=0, options={"start_cell": [6, 1], "goals": goals})
    assert obs["reached"].tolist() == [0, 1] and info["goals_reached"] == 1
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.0]))
        if terminated or truncated:
            break
    assert terminated and not truncated and reward == 1.0 and info["is_success"]
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2))


def test_the_goal_test_is_the_mazes_own() -> None:
    env = gym.make(POINT_MEDIUM, n_goals=1)
    obs, _ = env.reset(seed=3)
    maze = env.unwrapped.goal_env.unwrapped
    rng = np.random.default_rng(0)
    goal = obs["desired_goals"][0]
    points = goal + rng.uniform(-0.6, 0.6, size=(500, 2))
    ours = env.unwrapped.goal_spec.goal_test(points, goal)
    theirs = maze.compute_reward(points, goal, {}) == 1.0
    assert np.array_equal(ours, theirs) and 0 < ours.sum() < 500
    # a threshold that is not the maze's is refused by the adapter's check
    square = spaces.Box(-1.5, 1.5, (2,))
    wrong = MultiGoalAdapter(make_goal_maze("PointMaze_UMaze-v3"), goal_threshold=0.3, goal_space=square)
    with pytest.raises(ValueError, match=r"goal_threshold 0\.3 is not the environment's success threshold"):
        wrong.reset(seed=0)


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_any_goal_environment_takes_the_adapter() -> None:
    maze = make_goal_maze("PointMaze_UMaze-v3")
    with pytest.raises(ValueError, match="goal_space must be given"):
        MultiGoalAdapter(maze, goal_threshold=0.45)
    with pytest.raises(ValueError, match="goal environment"):
        MultiGoalAdapter(gym.make("CartPole-v1"))
    env = MultiGoalAdapter(maze, n_goals=2, goal_threshold=0.45, goal_space=spaces.Box(-1.5, 1.5, (2,)))
    gymnasium_check_env(env, skip_render_check=True)
    sb3_check_env(env)
    assert env.max_episode_steps == 2 * 300  # the maze's registered limit per goal
    for episode in range(20):  # the environment's own goals, drawn by its resets
        obs, _ = env.reset(seed=episode)
        first, second = obs["desired_goals"]
        assert np.linalg.norm(first - second) > 0.9 and obs["reached"].sum() == 0


def test_the_ant_reports_falls_and_training_may_end_on_them() -> None:
    env = gym.make(ANT_UMAZE, n_goals=1)
    ant = env.unwrapped.goal_env.unwrapped.ant_env
    for terminate_on_fall in (False, True):
        env.unwrapped.set_terminate_on_fall(terminate_on_fall)
        env.reset(seed=0)
        qpos = ant.data.qpos.copy()
        qpos[3:7] = [0.0, 1.0, 0.0, 0.0]  # upside down: 180 degrees about x
        ant.set_state(qpos, np.zeros_like(ant.data.qvel))
        _, _, terminated, _, info = env.step(np.zeros(8))
        assert info["fell_over"] and not info["is_success"]
        assert terminated is terminate_on_fall
    with pytest.raises(ValueError, match="terminate_on_fall must be True or False"):
        env.unwrapped.set_terminate_on_fall("yes")


def test_the_ants_subgoals_may_leave_out_the_speeds() -> None:
    env = gym.make(ANT_UMAZE, n_goals=1, subgoal_speeds=False)
    spec = env.unwrapped.goal_spec
    assert spec.subgoal_projection.indices == (0, 1, 2)
    assert spec.subgoal_test.threshold.tolist() == [0.45, 0.45, 0.2]
    assert spec.subgoal_space.shape == (3,)
    state, _ = env.reset(seed=0)
    subgoal = spec.subgoal_projection(state["observation"])
    moving = subgoal.copy()
    assert spec.subgoal_test(subgoal, moving)  # a state's own (x, y, z) passes; no speed entry to match
    moving[2] += 0.3  # beyond the torso height's 0.2
    assert not spec.subgoal_test(subgoal, moving)
    sb3_check_env(env)
    with pytest.raises(ValueError, match="subgoal_speeds must be True or False"):
        gym.make(ANT_UMAZE, subgoal_speeds="no")


def test_the_ants_subgoal_speed_threshold_loosens_the_speed_entries_only() -> None:
    default, loose = (gym.make(ANT_UMAZE, n_goals=1, subgoal_speed_threshold=v) for v in (0.5, 0.8))
    assert default.unwrapped.goal_spec.subgoal_test.threshold.tolist() == [0.45, 0.45, 0.2, 0.5, 0.5]
    spec = loose.unwrapped.goal_spec
    assert spec.subgoal_test.threshold.tolist() == [0.45, 0.45, 0.2, 0.8, 0.8]
    state, _ = loose.reset(seed=0)
    subgoal = spec.subgoal_projection(state["observation"])
    faster = subgoal.copy()
    faster[3] += 0.7  # beyond 0.5, within 0.8
    assert spec.subgoal_test(subgoal, faster)
    assert not default.unwrapped.goal_spec.subgoal_test(subgoal, faster)
    sb3_check_env(loose)
    for bad in (0.0, -0.5, 7.0):
        with pytest.raises(ValueError, match=r"subgoal_speed_threshold must be in \(0, 6\]"):
            gym.make(ANT_UMAZE, subgoal_speed_threshold=bad)


def test_the_ants_frame_skip_passes_through_with_its_step_limit() -> None:
    env = gym.make(ANT_UMAZE, n_goals=2, frame_skip=15, max_steps_per_goal=234)
    ant = env.unwrapped.goal_env.unwrapped.ant_env
    assert ant.frame_skip == 15 and ant.dt == pytest.approx(0.15)
    assert env.unwrapped.max_episode_steps == 2 * 234
    sb3_check_env(env)


def test_without_gymnasium_robotics_the_ids_say_what_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "gymnasium_robotics", None)  # import fails as if not installed
    with pytest.raises(gym.error.DependencyNotInstalled, match=r"sb3_hrlmg\[robotics\]"):
        gym.make(POINT_MEDIUM)


def test_hrlmg_learns_the_point_umaze() -> None:
    # a cheap learning check of the adapter end to end (about a minute): the maze's own 1-goal task
    env_id = "sb3_hrlmg/PointMaze_UMaze-v3"
    model = HRLMG(env_id, seed=0, max_updates_per_step=0.1)
    model.learn(20_000)
    success = summarize(run_episodes(model, gym.make(env_id), 20, seed=1))["success_rate"]["mean"]
    assert success >= 0.6


def test_the_adapter_example_of_the_docs_runs_as_written() -> None:
    text = (Path(__file__).resolve().parents[1] / "docs" / "extending.md").read_text()
    section = text[text.index("## A Gymnasium goal environment") :]
    start = section.index("```python") + len("```python")
    block = section[start : section.index("```\n", start)]
    namespace: dict = {}
    exec(compile(block, "docs/extending.md", "exec"), namespace)
    assert namespace["model"].num_timesteps >= 10_000


def test_the_mazes_render_and_actors_rebuild_them_from_their_spec() -> None:
    env = gym.make("sb3_hrlmg/PointMaze_UMaze-v3", n_goals=2, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (480, 480, 3) and frame.std() > 0
    # an actor process makes its environments again from the id and keyword arguments of the spec
    model = HRLMG("sb3_hrlmg/PointMaze_UMaze-v3", n_actors=1, learning_starts=500, gradient_steps=2, batch_size=64)
    try:
        model.learn(1_500)
    finally:
        model.close_actors()
    assert model.num_timesteps >= 1_500


def test_the_walls_diagnosis_counts_proposals_inside_walls() -> None:
    from sb3_hrlmg.analysis.evaluation import EpisodeRecord
    from sb3_hrlmg.diagnose.walls import wall_report

    maze = gym.make(POINT_MEDIUM).unwrapped.maze
    free, wall = maze.cell_rowcol_to_xy(np.array([1, 1])), maze.cell_rowcol_to_xy(np.array([1, 3]))
    path = np.tile(free, (11, 1))  # stood in one cell
    record = EpisodeRecord(
        success=False,
        goals_reached=0,
        length=10,
        path=path,
        reach_order=[],
        goals=np.array([free + 2.0]),
        start=free,
        subgoals=[(0, 0, wall), (5, 0, free)],
    )
    report = wall_report([record], maze, top_level=0, tail=5)
    assert report["top_proposals_in_walls"] == 0.5 and report["failures_stuck_in_1_or_2_cells"] == 1
    ending = {"cells_in_tail": 1, "distance_to_next_goal": round(float(np.hypot(2, 2)), 2), "end_cell": [1, 1]}
    assert report["failures"] == [{**ending, "fell_over": None}]
    assert report["failures_by_end_cell"] == [[[1, 1], 1]] and report["failures_fell_over"] is None
    fallen = dataclasses.replace(record, fell_over=True)
    report = wall_report([record, fallen], maze, top_level=0, tail=5)
    assert report["failures_by_end_cell"] == [[[1, 1], 2]] and report["failures_fell_over"] == 1


def test_the_mazes_free_space_is_their_free_cells_kept_off_the_walls() -> None:
    env = gym.make(POINT_MEDIUM).unwrapped
    maze, free_space = env.maze, env.goal_spec.subgoal_free_space
    centres = {
        (row, column): maze.cell_rowcol_to_xy(np.array([row, column]))
        for row in range(maze.map_length)
        for column in range(maze.map_width)
    }
    is_free = {cell: maze.maze_map[cell[0]][cell[1]] != 1 for cell in centres}
    assert all(free_space.contains(xy) == is_free[cell] for cell, xy in centres.items())
    # (1, 1) is free with walls above and left and free cells right and below: an eighth of a cell off the walls
    corner = centres[(1, 1)]
    inside, near_wall = corner + np.array([0.4, -0.45]), corner + np.array([-0.45, 0.0])
    assert free_space.contains(inside) and not free_space.contains(near_wall)
    np.testing.assert_allclose(free_space.nearest(near_wall), corner + np.array([-0.375, 0.0]))
    np.testing.assert_array_equal(free_space.nearest(inside), inside)
    # a point inside a wall goes to the nearest free point: (1, 3) is a wall between (1, 2) and (1, 4)
    moved = free_space.nearest(centres[(1, 3)] + np.array([-0.2, 0.0]))
    np.testing.assert_allclose(moved, centres[(1, 2)] + np.array([0.375, 0.0]))
    # the ant maze's subgoals are 5-D: only (x, y) move
    ant = gym.make(ANT_UMAZE).unwrapped
    subgoal = np.array([0.0, 0.0, 0.5, 1.0, -1.0])  # the U's inner wall
    repaired = ant.goal_spec.subgoal_free_space.nearest(subgoal)
    assert not ant.goal_spec.subgoal_free_space.contains(subgoal) and ant.goal_spec.subgoal_free_space.contains(
        repaired
    )
    np.testing.assert_array_equal(repaired[2:], subgoal[2:])


def test_a_free_space_refuses_bad_boxes_and_pickles_equal() -> None:
    import pickle

    with pytest.raises(ValueError, match="low <= high"):
        FreeSpace((0, 1), np.array([[0.0, 1.0]]), np.array([[1.0, 0.0]]))
    with pytest.raises(ValueError, match=r"\(n_boxes >= 1, 2\)"):
        FreeSpace((0, 1), np.zeros((2, 3)), np.ones((2, 3)))
    free_space = gym.make(POINT_MEDIUM).unwrapped.goal_spec.subgoal_free_space
    assert pickle.loads(pickle.dumps(free_space)) == free_space


class _ChildGoals(BaseCallback):
    """Records the bottom level's goal of every row after each step."""

    def __init__(self) -> None:
        super().__init__()
        self.goals: list[np.ndarray] = []

    def _on_step(self) -> bool:
        self.goals.append(self.model._rollout.rows.goals[0].copy())
        return True


@pytest.mark.filterwarnings("ignore:.*before learning_starts")
@pytest.mark.parametrize("free_space_subgoals", [False, True])
def test_free_space_subgoals_give_the_level_below_free_goals_only(free_space_subgoals: bool) -> None:
    # uniform proposals over the maze's interior, no training: about a third of the interior is wall
    model = HRLMG(
        POINT_MEDIUM, seed=0, random_action_prob=1.0, learning_starts=10**6, free_space_subgoals=free_space_subgoals
    )
    assert model.actuator_settings.free_space_subgoals is free_space_subgoals
    recorder = _ChildGoals()
    model.learn(600, callback=recorder)
    inside = model.goal_spec.subgoal_free_space.contains(np.concatenate(recorder.goals))
    assert inside.all() if free_space_subgoals else not inside.all()


def _maze_states(model: HRLMG, n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` states of the point maze (episode starts), their achieved subgoals and their first end goals."""
    env = gym.make(POINT_MEDIUM, n_goals=1)
    observations = [env.reset(seed=seed + k)[0] for k in range(n)]
    states = np.array([observation["observation"] for observation in observations])  # (n, state_dim)
    goals = np.array([observation["desired_goals"][0] for observation in observations])  # (n, 2)
    return states, model.actuator.projections[0](states), goals


@pytest.mark.filterwarnings("ignore:.*before learning_starts")
def test_subgoal_search_proposes_the_reachable_candidate_its_critic_values_most(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    model = HRLMG(POINT_MEDIUM, seed=0, learning_starts=10**6, subgoal_search=32, free_space_subgoals=True)
    model.learn(300)  # networks as initialised: the test checks the rule, not what it learns
    actuator = model.actuator
    bottom, upper = actuator.levels

    # the bottom level's values as if it reached what lies within about 1.3 of it (H = 25 steps), and
    # nothing from the maze's right half (an untrained critic calls everything reachable)
    def policy_values(states: np.ndarray, goals: np.ndarray) -> np.ndarray:
        return -15.0 * np.linalg.norm(goals - states[:, :2], axis=1) - 100.0 * (states[:, 0] > 0)

    monkeypatch.setattr(bottom, "policy_values", policy_values)
    states, achieved, goals = _maze_states(model, 40, seed=1)
    proposals = upper.act_rows(states, goals, np.zeros(40, dtype=bool), np.random.default_rng(0))[1]  # (40, 2)
    subgoals, actions = actuator._searched_subgoals(1, states, goals, achieved, proposals)
    again = actuator._searched_subgoals(1, states, goals, achieved, proposals)
    np.testing.assert_array_equal(subgoals, again[0])  # deterministic: the same offsets every call
    np.testing.assert_allclose(upper.unscale(actions), subgoals)
    assert model.goal_spec.subgoal_free_space.contains(subgoals).all()
    threshold = bottom.value_of_reaching_in(actuator.limits[0])
    chosen_reachable = bottom.policy_values(states, subgoals) >= threshold
    chosen_values = upper.critic_values(states, goals, actions)
    # brute force over the same candidates: the proposal first, then the fixed offsets' points
    offsets = actuator._search_offsets[1]
    half = len(offsets) // 2
    kept = 0
    for row in range(40):
        centres = np.concatenate(
            [
                np.repeat(upper.scale(achieved[row])[None], half, 0),
                np.repeat(proposals[row][None], len(offsets) - half, 0),
            ]
        )
        scaled = np.concatenate([proposals[row][None], np.clip(centres + offsets, -1, 1)])
        points = model.goal_spec.subgoal_free_space.nearest(upper.unscale(scaled))
        repeated = np.repeat(states[row][None], len(points), 0)
        reachable = bottom.policy_values(repeated, points) >= threshold
        reachable &= ~actuator.tests[0](np.repeat(achieved[row][None], len(points), 0), points)
        if not reachable.any():
            np.testing.assert_allclose(subgoals[row], points[0])  # the proposal kept
            kept += 1
            continue
        assert chosen_reachable[row]
        values = upper.critic_values(repeated, np.repeat(goals[row][None], len(points), 0), upper.scale(points))
        assert chosen_values[row] == pytest.approx(values[reachable].max(), abs=1e-5)
    assert chosen_reachable.sum() > 0 and 0 < kept < 40  # both branches of the rule ran


@pytest.mark.filterwarnings("ignore:.*before learning_starts")
def test_subgoal_search_changes_prediction_only_and_stays_deterministic(tmp_path: Path) -> None:
    model = HRLMG(POINT_MEDIUM, seed=0, learning_starts=200, buffer_size=5000, gradient_steps=2, batch_size=32)
    model.learn(1500)
    model.save(tmp_path / "model")

    def episode_actions(search: int) -> np.ndarray:
        loaded = HRLMG.load(tmp_path / "model", env=gym.make(POINT_MEDIUM, n_goals=1), subgoal_search=search)
        assert loaded.actuator_settings.subgoal_search == search
        env = gym.make(POINT_MEDIUM, n_goals=1)
        observation, _ = env.reset(seed=3)
        state, actions = None, []
        for _ in range(150):
            action, state = loaded.predict(observation, state=state, deterministic=True)
            actions.append(action)
            observation, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
        return np.array(actions)

    np.testing.assert_array_equal(episode_actions(16), episode_actions(16))
    assert not np.array_equal(episode_actions(16)[:150], episode_actions(0)[:150])


def test_free_space_subgoals_need_an_environment_with_a_free_space() -> None:
    with pytest.raises(ValueError, match="free_space_subgoals=True needs an environment whose goal_spec has"):
        HRLMG("PointMultiGoal-v0", free_space_subgoals=True)
