"""HRL-MG: smoke runs, persistence, the dynamic goal test, determinism, logging, learning."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
from stable_baselines3.common.monitor import Monitor

import sb3_hrlmg
from sb3_hrlmg import HRLMG

#: a small, fast configuration for tests that only need the machinery to run
TINY = dict(
    horizon=4,
    option_attempts=3,
    buffer_size=5_000,
    batch_size=32,
    gradient_steps=2,
    learning_starts=50,
    selector_batch_size=16,
    selector_gradient_steps=2,
    selector_learning_starts=5,
    net_arch=(16, 16),
    selector_net_arch=(16,),
)


def make_model(env_id: str = "PointMultiGoal-v0", seed: int = 0, **kwargs: object) -> HRLMG:
    env_kwargs = kwargs.pop("env_kwargs", {"max_episode_steps": 150})
    return HRLMG(gym.make(env_id, **env_kwargs), seed=seed, **{**TINY, **kwargs})  # type: ignore[arg-type]


@pytest.mark.parametrize("env_id", sorted(sb3_hrlmg.ENV_ENTRY_POINTS))
def test_learn_smoke_every_environment(env_id: str) -> None:
    model = make_model(env_id)
    model.learn(200)
    assert model.num_timesteps >= 200
    assert model.selector.replay_buffer.size() > 0
    assert model.upper.buffer.size() > 0 and model.bottom.buffer.size() > 0
    obs = model.env.reset()
    action, state = model.predict(obs, deterministic=True)
    assert model.env.action_space.contains(action[0])
    assert state.shape[0] == 1


def test_td3_levels_and_ablation_flags_run() -> None:
    model = make_model(
        level_algorithm="td3",
        subgoal_testing=False,
        hindsight_action=False,
        bounded_critic=False,
        dynamic_goal_test=False,
    )
    model.learn(200)
    assert model.num_timesteps >= 200


def test_default_horizon_comes_from_the_step_limit() -> None:
    model = HRLMG("PointMultiGoal-v0", _init_setup_model=False)
    steps_per_goal = model.env.get_attr("max_episode_steps")[0] / 2
    assert model.horizon == int(np.ceil(np.sqrt(steps_per_goal)))


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(horizon=0), "horizon"),
        (dict(batch_size=0), "batch_size"),
        (dict(subgoal_test_rate=1.5), "subgoal_test_rate"),
        (dict(level_algorithm="sac"), "level_algorithm"),
        (dict(random_action_prob=-0.1), "random_action_prob"),
        (dict(policy_kwargs=dict(activation_fn=None)), "policy_kwargs"),
    ],
)
def test_bad_arguments_raise_clear_errors(kwargs: dict, name: str) -> None:
    with pytest.raises(ValueError, match=name):
        HRLMG("PointMultiGoal-v0", **kwargs)


def test_rejects_environments_without_the_multi_goal_layout() -> None:
    with pytest.raises(ValueError, match="multi-goal observation layout"):
        HRLMG("Pendulum-v1")


def test_save_load_identical_deterministic_actions(tmp_path) -> None:
    model = make_model()
    model.learn(400)
    model.save(tmp_path / "model")
    loaded = HRLMG.load(tmp_path / "model")  # no environment needed to predict
    assert loaded.env is None
    env = gym.make("PointMultiGoal-v0")
    obs, _ = env.reset(seed=3)
    state_a = state_b = None
    for step in range(30):
        start = np.array([step == 0])
        batch = {key: value[None] for key, value in obs.items()}
        action_a, state_a = model.predict(batch, state=state_a, episode_start=start, deterministic=True)
        action_b, state_b = loaded.predict(batch, state=state_b, episode_start=start, deterministic=True)
        np.testing.assert_allclose(action_a, action_b)
        np.testing.assert_allclose(state_a, state_b)
        obs, *_ = env.step(action_a[0])
    for name in ("selector", "upper", "bottom"):
        original = getattr(model.policy, name).state_dict()
        restored = getattr(loaded.policy, name).state_dict()
        for key, tensor in original.items():
            assert th.equal(tensor, restored[key]), f"{name}.{key} differs after load"


def test_load_with_a_different_environment_is_a_clear_error(tmp_path) -> None:
    model = make_model()
    model.save(tmp_path / "model")
    with pytest.raises(ValueError, match="spaces do not match"):
        HRLMG.load(tmp_path / "model", env=gym.make("PointMultiGoal-v0", n_goals=3))


def test_resume_with_replay_buffers_continues_counters(tmp_path) -> None:
    model = make_model()
    model.learn(500)
    sizes = [buffer.size() for buffer in model.replay_buffer]
    n_updates = (model.selector._n_updates, model.upper.model._n_updates, model.bottom.model._n_updates)
    model.save(tmp_path / "model")
    model.save_replay_buffer(tmp_path / "buffers")

    resumed = HRLMG.load(tmp_path / "model", env=gym.make("PointMultiGoal-v0"))
    resumed.load_replay_buffer(tmp_path / "buffers")
    assert [buffer.size() for buffer in resumed.replay_buffer] == sizes
    assert (resumed.selector._n_updates, resumed.upper.model._n_updates, resumed.bottom.model._n_updates) == n_updates
    assert resumed.selector.exploration_rate == model.selector.exploration_rate
    steps_before, episodes_before = resumed.num_timesteps, resumed._episode_num
    resumed.learn(300, reset_num_timesteps=False)
    assert resumed.num_timesteps >= steps_before + 300
    assert resumed._episode_num > episodes_before
    assert resumed.upper.model._n_updates > n_updates[1]
    assert all(buffer.size() >= size for buffer, size in zip(resumed.replay_buffer, sizes, strict=True))


def _run_one_pinned_option(dynamic_goal_test: bool) -> tuple[HRLMG, np.ndarray, bool]:
    """Pursue goal 0 at (4, 0) from (0, 0) with goal 1 at (2, 0) on the way; the bottom pushes +x.

    Runs the training loop until the first option ends; returns whether the episode ended with it.
    """
    model = make_model(
        dynamic_goal_test=dynamic_goal_test, horizon=10, option_attempts=10, subgoal_testing=False, selector="listed"
    )
    goals = np.array([[4.0, 0.0], [2.0, 0.0]])
    _, callback = model._setup_learn(10_000)
    model.env.set_options({"start": np.zeros(2), "goals": goals})
    model._last_obs = model.env.reset()
    model.bottom.act_rows = lambda states, goals, explore, rng, *rest: (  # type: ignore[method-assign]
        np.tile([1.0, 0.0], (len(states), 1)),
        np.tile([1.0, 0.0], (len(states), 1)),
    )
    collection = model._new_rollout_state()
    while True:
        finished, keep_training = model._collect_step(collection, callback)
        assert keep_training
        if model.selector.replay_buffer.size():
            return model, goals, bool(finished)


def test_dynamic_goal_test_relabels_selector_and_actuator_transitions() -> None:
    model, goals, episode_done = _run_one_pinned_option(dynamic_goal_test=True)
    assert not episode_done  # the option ended on goal 1, goal 0 is still to be reached
    selector_buffer = model.selector.replay_buffer
    assert selector_buffer.size() == 1
    assert selector_buffer.actions[0, 0, 0] == 1  # relabelled from goal 0 to goal 1
    assert selector_buffer.rewards[0, 0] == 0.0  # Eq. 2: the (relabelled) chosen goal was reached
    assert selector_buffer.next_observations["reached"][0, 0].tolist() == [0, 1]

    upper = model.upper.buffer
    n = upper.size()
    assert n >= 1
    stored_goals = upper.observations["desired_goal"][:n, 0]
    np.testing.assert_allclose(stored_goals, np.repeat(goals[1:2], n, axis=0))
    # the option ended on reaching goal 1: its last transition is a success towards goal 1
    assert upper.rewards[n - 1, 0] == 0.0 and upper.dones[n - 1, 0] == 1.0
    assert np.all(upper.rewards[: n - 1, 0] < 0)
    # the option stopped right when goal 1 was reached, far from goal 0
    assert model.env.get_attr("tracker")[0].reached.tolist() == [0, 1]


def test_without_dynamic_goal_test_nothing_is_relabelled() -> None:
    model, goals, episode_done = _run_one_pinned_option(dynamic_goal_test=False)
    assert episode_done  # the option went on through goal 1 to goal 0: both reached
    selector_buffer = model.selector.replay_buffer
    assert selector_buffer.actions[0, 0, 0] == 0  # the chosen goal is kept
    upper = model.upper.buffer
    n = upper.size()
    np.testing.assert_allclose(upper.observations["desired_goal"][:n, 0], np.repeat(goals[0:1], n, axis=0))
    assert selector_buffer.next_observations["reached"][0, 0].tolist() == [1, 1]
    assert selector_buffer.rewards[0, 0] == 1.0  # Eq. 2: the mission is accomplished
    assert selector_buffer.dones[0, 0] == 1.0


def _propose_far(states: np.ndarray, *rest: object, **keywords: object) -> tuple[np.ndarray, np.ndarray]:
    """A pinned subgoal proposal, (5, 5): far from the points the prediction tests use."""
    return np.tile([5.0, 5.0], (len(states), 1)), np.tile([0.4, 0.4], (len(states), 1))


@pytest.mark.parametrize("dynamic_goal_test", [True, False])
def test_prediction_follows_the_attempt_rules(dynamic_goal_test: bool) -> None:
    """``predict`` on observations of a point that does not move: a subgoal is kept until reached or
    H actions, an option until its goal is reached or its attempts are used up, and with the dynamic
    goal test until any unreached goal is reached; ``episode_start`` starts afresh."""
    model = make_model(
        horizon=4, option_attempts=3, selector="listed", dynamic_goal_test=dynamic_goal_test, env_kwargs={"n_goals": 3}
    )
    model.upper.act_rows = _propose_far  # type: ignore[method-assign]
    env = gym.make("PointMultiGoal-v0", n_goals=3)
    goals = np.array([[4.0, 0.0], [-4.0, 3.0], [3.0, -4.0]])
    obs, _ = env.reset(seed=0, options={"start": np.zeros(2), "goals": goals})
    batch = {key: value[None] for key, value in obs.items()}
    state = None

    def predict(reached: list[int], episode_start: bool = False) -> tuple[int, int, int]:
        """The end goal, then the actions the bottom and the upper level took under their goals."""
        nonlocal state
        observation = dict(batch, reached=np.array([reached], dtype=np.int8))
        _, state = model.predict(observation, state=state, episode_start=np.array([episode_start]), deterministic=True)
        return int(state[0, 0]), int(state[0, 1]), int(state[0, 2])

    calls = [predict([0, 0, 0], episode_start=True)] + [predict([0, 0, 0]) for _ in range(13)]
    # H = 4 actions per subgoal, 3 subgoals per option, then a new option on goal 0 (the first unreached)
    expected = [(0, bottom, upper) for upper in (1, 2, 3) for bottom in (1, 2, 3, 4)] + [(0, 1, 1), (0, 2, 1)]
    assert calls == expected
    np.testing.assert_array_equal(state[0, model.actuator.subgoal_slice(0)], [5.0, 5.0])
    # goal 1 reached on the way: the dynamic goal test ends the option (a new one on goal 0), else it goes on
    assert predict([0, 1, 0]) == ((0, 1, 1) if dynamic_goal_test else (0, 3, 1))
    # the option's goal reached: a new option on the next unreached goal
    assert predict([1, 1, 0]) == (2, 1, 1)
    assert predict([1, 1, 0]) == (2, 2, 1)
    assert predict([0, 0, 0], episode_start=True) == (0, 1, 1)


def test_same_seed_same_parameters() -> None:
    def train() -> dict[str, th.Tensor]:
        model = make_model(seed=7)
        model.learn(1_500)
        return {key: value.clone() for key, value in model.policy.state_dict().items()}

    first, second = train(), train()
    assert first.keys() == second.keys()
    for key in first:
        assert th.equal(first[key], second[key]), key


def test_callbacks_eval_checkpoint_and_progress_bar(tmp_path) -> None:
    model = make_model()
    eval_callback = EvalCallback(
        Monitor(gym.make("PointMultiGoal-v0")), eval_freq=300, n_eval_episodes=2, log_path=str(tmp_path / "eval")
    )
    checkpoint = CheckpointCallback(save_freq=300, save_path=str(tmp_path / "ckpt"), save_replay_buffer=True)
    model.learn(700, callback=CallbackList([eval_callback, checkpoint]), progress_bar=True)
    assert (tmp_path / "eval" / "evaluations.npz").exists()
    saved = sorted(os.listdir(tmp_path / "ckpt"))
    assert any(name.endswith("_steps.zip") for name in saved)
    assert any("replay_buffer" in name for name in saved)


def test_tensorboard_scalars(tmp_path) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    model = make_model(tensorboard_log=str(tmp_path), selector_learning_starts=1)
    model.learn(1_500, log_interval=1, tb_log_name="run")
    run_dirs = [os.path.join(tmp_path, name) for name in os.listdir(tmp_path)]
    accumulator = EventAccumulator(run_dirs[0])
    accumulator.Reload()
    tags = set(accumulator.Tags()["scalars"])
    expected = {
        "rollout/success_rate",
        "rollout/goals_reached",
        "rollout/subgoal_hit_rate",
        "rollout/relabelled_options",
        "rollout/relabelled_upper_transitions",
        "train/selector/loss",
        "train/upper/critic_loss",
        "train/upper/actor_loss",
        "train/bottom/critic_loss",
        "train/bottom/actor_loss",
    }
    assert expected <= tags, expected - tags


def bottom_level_hit_rate(model: HRLMG, trials: int = 40) -> float:
    """Share of nearby subgoals (1 to 2.5 away) the bottom level reaches deterministically within H steps."""
    env = gym.make("PointMultiGoal-v0", n_goals=1).unwrapped
    goal_spec = env.goal_spec
    rng = np.random.default_rng(123)
    hits = 0
    for _ in range(trials):
        start = rng.uniform(-6.0, 6.0, size=2)
        obs, _ = env.reset(seed=int(rng.integers(1_000)), options={"start": start, "goals": np.array([[9.5, 9.5]])})
        direction = rng.normal(size=2)
        subgoal = start + direction / np.linalg.norm(direction) * rng.uniform(1.0, 2.5)
        for _ in range(model.horizon):
            action, _ = model.bottom.act(obs["observation"], subgoal, explore=False, rng=rng)
            obs, *_ = env.step(action)
            if goal_spec.subgoal_test(goal_spec.subgoal_projection(obs["observation"]), subgoal):
                hits += 1
                break
    return hits / trials


def test_learns_cheaply() -> None:
    """Cheap learning check (CI): a fixed seed, well under a minute of training on the point task.

    The bottom level of the actuator must learn, from the sparse rewards and hindsight relabelling
    of HRL-MG's own training loop, to reach nearby subgoals: an untrained bottom level reaches
    almost none of them, a trained one most.
    """
    model = HRLMG(
        gym.make("PointMultiGoal-v0", n_goals=1),
        seed=0,
        learning_starts=1_000,
        batch_size=256,
        gradient_steps=20,
    )
    before = bottom_level_hit_rate(model)
    model.learn(30_000)
    after = bottom_level_hit_rate(model)
    assert before <= 0.3, before
    assert after >= 0.7, (before, after)


def test_reference_selectors_choose_by_their_rule_and_survive_save_load(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from sb3_hrlmg.hierarchy.selectors import first_unreached, nearest_unreached

    obs = {
        "achieved_goal": np.array([0.0, 0.0]),
        "desired_goals": np.array([[5.0, 0.0], [1.0, 0.0], [0.5, 0.0]]),
        "reached": np.array([0.0, 0.0, 1.0]),
    }
    assert nearest_unreached(obs) == 1 and first_unreached(obs) == 0
    model = make_model(selector="nearest")
    assert model.selector_rule == "nearest"
    model.save(tmp_path / "nearest")
    assert HRLMG.load(tmp_path / "nearest").selector_rule == "nearest"
    # a rule given at load replaces the saved one, and the learned selector can be swapped out
    make_model().save(tmp_path / "learned")
    assert HRLMG.load(tmp_path / "learned", selector="listed").selector_rule == "listed"
    with pytest.raises(ValueError, match="selector must be"):
        make_model(selector="closest")
