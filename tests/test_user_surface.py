"""What an SB3 user meets first: SB3's conventions, clear errors on bad input and mismatched files."""

from __future__ import annotations

import io
import math
import os
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, StopTrainingOnMaxEpisodes

import sb3_hrlmg
from sb3_hrlmg import HAC, HRLMG, QLearning
from sb3_hrlmg.envs.point import PointMultiGoalEnv
from sb3_hrlmg.hierarchy.policies import HierarchyPolicy

#: small networks and buffers: these tests only need the machinery to run
TINY: dict[str, Any] = dict(
    horizon=4, buffer_size=2_000, batch_size=16, gradient_steps=1, learning_starts=20, net_arch=(8,)
)
HRLMG_TINY: dict[str, Any] = dict(
    TINY, option_attempts=3, selector_batch_size=8, selector_gradient_steps=1, selector_net_arch=(8,)
)
POINT = "PointMultiGoal-v0"


def point(max_episode_steps: int = 40, **kwargs: Any) -> gym.Env:
    return gym.make(POINT, max_episode_steps=max_episode_steps, **kwargs)


def hrlmg(env: Any = None, **kwargs: Any) -> HRLMG:
    return HRLMG(point() if env is None else env, seed=0, **{**HRLMG_TINY, **kwargs})


def hac(env: Any = None, **kwargs: Any) -> HAC:
    return HAC(point() if env is None else env, seed=0, **{**TINY, **kwargs})


# ------------------------------------------------------------------ SB3's conventions
@pytest.mark.parametrize("algorithm, kwargs", [(HRLMG, HRLMG_TINY), (HAC, TINY)])
def test_policy_then_env_as_sb3_orders_them_and_env_first(algorithm: type, kwargs: dict[str, Any]) -> None:
    sb3_order = algorithm("MultiInputPolicy", point(), **kwargs)
    by_id = algorithm("MultiInputPolicy", POINT, **kwargs)
    policy_class = algorithm(HierarchyPolicy, point(), **kwargs)
    env_first = algorithm(POINT, **kwargs)
    env_instance = algorithm(point(), "MultiInputPolicy", **kwargs)
    for model in (sb3_order, by_id, policy_class, env_first, env_instance):
        assert isinstance(model.env.envs[0].unwrapped, PointMultiGoalEnv)
        assert isinstance(model.policy, HierarchyPolicy)
    with pytest.raises(ValueError, match="Policy MlpPolicy unknown"):
        algorithm("MlpPolicy", POINT, **kwargs)
    with pytest.raises(ValueError, match="needs an environment"):
        algorithm("MultiInputPolicy", **kwargs)


def test_qlearning_takes_the_env_first_and_sb3_order() -> None:
    from sb3_hrlmg.envs.maze import Maze2DMultiGoalEnv
    from sb3_hrlmg.qlearning import TabularPolicy

    maze = "Maze2DMultiGoal-v0"
    models = [
        QLearning(maze),
        QLearning("TabularPolicy", maze),
        QLearning("TabularPolicy", gym.make(maze)),
        QLearning(TabularPolicy, maze),
        QLearning(gym.make(maze), "TabularPolicy"),
        QLearning(policy="TabularPolicy", env=maze),
    ]
    for model in models:
        assert isinstance(model.env.envs[0].unwrapped, Maze2DMultiGoalEnv)
        assert isinstance(model.policy, TabularPolicy)
    with pytest.raises(ValueError, match="Policy MlpPolicy unknown"):
        QLearning("MlpPolicy", maze)
    with pytest.raises(ValueError, match="needs an environment"):
        QLearning("TabularPolicy")


class _RecordLocals(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.seen: dict[str, Any] = {}

    def _on_step(self) -> bool:
        self.seen = {key: self.locals[key] for key in ("new_obs", "rewards", "dones", "infos", "done", "info")}
        return True


@pytest.mark.parametrize("make", [hrlmg, hac])
def test_callback_locals_are_sb3s_so_stop_training_on_max_episodes_works(make: Any) -> None:
    model = make(point(max_episode_steps=15))
    recorder = _RecordLocals()
    model.learn(10_000, callback=CallbackList([recorder, StopTrainingOnMaxEpisodes(max_episodes=2)]))
    assert model._episode_num == 2 and model.num_timesteps == 30
    seen = recorder.seen
    assert seen["dones"].shape == (1,) and bool(seen["dones"][0]) and seen["done"] is True
    assert seen["rewards"].shape == (1,)
    assert seen["infos"] == [seen["info"]] and "terminal_observation" in seen["infos"][0]
    assert seen["new_obs"]["observation"].shape == (1, 4) and seen["new_obs"]["reached"].shape == (1, 2)


@pytest.mark.parametrize("make", [hrlmg, hac])
def test_policy_predict_is_the_hierarchys(make: Any) -> None:
    model = make()
    obs = model.env.reset()
    model_state = policy_state = None
    starts = np.ones(1, dtype=bool)
    for _ in range(12):
        action, model_state = model.predict(obs, model_state, starts, deterministic=True)
        policy_action, policy_state = model.policy.predict(obs, policy_state, starts, True)
        np.testing.assert_array_equal(policy_action, action)
        np.testing.assert_array_equal(policy_state, model_state)
        obs, _, dones, _ = model.env.step(action)
        starts = dones
    single, _ = model.policy.predict({key: value[0] for key, value in obs.items()}, deterministic=True)
    assert single.shape == model.action_space.shape


def test_flat_goal_baselines_are_exported_at_the_top() -> None:
    from sb3_hrlmg import FlatGoalEnv, make_ddpg_her, make_dqn_her
    from sb3_hrlmg.baselines import her as flat_goal_env

    assert (FlatGoalEnv, make_ddpg_her, make_dqn_her) == (
        flat_goal_env.FlatGoalEnv,
        flat_goal_env.make_ddpg_her,
        flat_goal_env.make_dqn_her,
    )
    assert {"FlatGoalEnv", "make_ddpg_her", "make_dqn_her"} <= set(sb3_hrlmg.__all__)


def test_default_horizon_uses_the_time_limit_episodes_really_have() -> None:
    # 72 steps for 2 goals: 36 per goal, where the environment's own limit gives 200
    cut = point(max_episode_steps=72)
    assert HRLMG(cut, _init_setup_model=False).horizon == 6  # ceil(sqrt(36))
    assert HAC(point(max_episode_steps=72), n_levels=3, _init_setup_model=False).horizon == 4  # ceil(36 ** (1/3))
    wrapped_by_hand = TimeLimit(PointMultiGoalEnv(), max_episode_steps=72)
    assert HRLMG(wrapped_by_hand, _init_setup_model=False).horizon == 6
    # a TimeLimit longer than the environment's own limit changes nothing: the environment truncates first
    assert HRLMG(point(max_episode_steps=10_000), _init_setup_model=False).horizon == math.ceil(math.sqrt(200))
    assert HRLMG(POINT, _init_setup_model=False).horizon == math.ceil(math.sqrt(200))


# --------------------------------------------------------------- loading and learning
def test_learn_on_a_model_loaded_without_env_says_how_to_set_one(tmp_path: Path) -> None:
    hrlmg().save(tmp_path / "hrlmg")
    loaded = HRLMG.load(tmp_path / "hrlmg")
    with pytest.raises(ValueError, match=r"set the environment before calling learn\(\).*set_env"):
        loaded.learn(10)
    loaded.set_env(point())
    loaded.learn(10)
    QLearning("Maze2DMultiGoal-v0", seed=0).save(tmp_path / "qlearning")
    with pytest.raises(ValueError, match=r"set the environment before calling learn\(\)"):
        QLearning.load(tmp_path / "qlearning").learn(10)


def test_loading_another_algorithms_file_names_both_classes(tmp_path: Path) -> None:
    hrlmg().save(tmp_path / "hrlmg")
    hac().save(tmp_path / "hac")
    QLearning("Maze2DMultiGoal-v0", seed=0).save(tmp_path / "qlearning")
    for cls, path, saved in [
        (HAC, "hrlmg", "HRLMG"),
        (HRLMG, "hac", "HAC"),
        (QLearning, "hrlmg", "HRLMG"),
        (HRLMG, "qlearning.zip", "QLearning"),
    ]:
        with pytest.raises(ValueError, match=rf"holds a {saved} model, not a {cls.__name__} one"):
            cls.load(tmp_path / path)
    # a stream is read from where it was: SB3's loading after the check still finds the zip
    stream = io.BytesIO(b"prefix" + (tmp_path / "hac.zip").read_bytes())
    stream.seek(len(b"prefix"))
    assert HAC.load(stream).n_levels == 2


def test_hac_refuses_an_environment_without_the_multi_goal_layout() -> None:
    with pytest.raises(ValueError, match="HAC needs the multi-goal observation layout"):
        HAC("Pendulum-v1")


def test_load_replay_buffer_refuses_another_environments_buffers(tmp_path: Path) -> None:
    hrlmg().save_replay_buffer(tmp_path / "point_buffers")
    four_rooms = hrlmg(gym.make("PointFourRoomsMultiGoal-v0", max_episode_steps=40))
    with pytest.raises(ValueError, match=r"replay buffers of another environment.*observation_space"):
        four_rooms.load_replay_buffer(tmp_path / "point_buffers")
    ant = hrlmg(gym.make("AntMultiGoal-v0", max_episode_steps=40))
    with pytest.raises(ValueError, match="replay buffers of another environment"):
        ant.load_replay_buffer(tmp_path / "point_buffers")
    same = hrlmg()
    same.load_replay_buffer(tmp_path / "point_buffers")  # the buffers of the same environment still load


# ------------------------------------------------------------------------- bad input
def test_learn_zero_steps_trains_nothing() -> None:
    qlearning = QLearning("Maze2DMultiGoal-v0", seed=0)
    assert qlearning.learn(0) is qlearning and qlearning.num_timesteps == 0
    model = hrlmg()
    assert model.learn(0) is model and model.num_timesteps == 0


@pytest.mark.parametrize("make", [hrlmg, hac])
@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(learning_rate=math.inf), "learning_rate must be a finite number >= 0"),
        (dict(learning_rate=math.nan), "learning_rate must be a finite number >= 0"),
        (dict(learning_rate=-1e-3), "learning_rate must be a finite number >= 0"),
        (dict(learning_rate=lambda progress: math.inf * progress), "learning_rate .* schedule"),
        (dict(subgoal_penalty=1.0), r"subgoal_penalty .* <= 0, or None"),
        (dict(subgoal_penalty=-math.inf), r"subgoal_penalty .* <= 0, or None"),
        (dict(net_arch=[0]), r"net_arch must be .* integer >= 1"),
        (dict(net_arch=[16, -4]), r"net_arch must be .* integer >= 1"),
    ],
)
def test_bad_level_arguments_are_refused_at_construction(make: Any, kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make(**kwargs)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(selector_exploration_initial_eps=1.5), r"selector_exploration_initial_eps must be a number in \[0, 1\]"),
        (dict(selector_exploration_final_eps=-0.1), r"selector_exploration_final_eps must be a number in \[0, 1\]"),
        (dict(selector_target_update_interval=0), r"selector_target_update_interval .* integer >= 1"),
        (dict(selector_target_update_interval=-5), r"selector_target_update_interval .* integer >= 1"),
        (dict(selector_learning_rate=math.inf), "selector_learning_rate must be a finite number >= 0"),
        (dict(selector_net_arch=[0]), r"selector_net_arch must be .* integer >= 1"),
    ],
)
def test_bad_selector_arguments_are_refused_at_construction(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        hrlmg(**kwargs)


@pytest.mark.parametrize("make", [hrlmg, hac])
def test_good_edge_arguments_are_accepted(make: Any) -> None:
    # 0: what SB3's and the zoo's loading for inference set; a schedule may decay to 0; no hidden layer
    make(learning_rate=0.0)
    make(learning_rate=lambda progress: 1e-3 * progress)
    make(subgoal_penalty=0.0, net_arch=[])
