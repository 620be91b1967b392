"""A training phase's learners updated in threads give the numbers of one after another, bit for bit."""

from __future__ import annotations

import threading
import time
from typing import Any

import gymnasium as gym
import pytest
import torch as th
from stable_baselines3.common.env_util import make_vec_env
from threadpoolctl import threadpool_info

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.hierarchy.fast.numpy_mlp import single_thread_blas
from sb3_hrlmg.hierarchy.training_threads import TrainingJob, TrainingPhase, available_cores


def _learned_state(model: Any) -> dict[str, Any]:
    """Every learner's parameters, optimizer moments and update count, and the logger's last values."""
    learners = {name: level.model for name, level in model._goal_levels().items()}
    learners.update(model._other_learners())
    state: dict[str, Any] = {}
    for name, learner in learners.items():
        state[f"{name}.parameters"] = [tensor.detach().clone() for tensor in learner.policy.state_dict().values()]
        modules = (learner.policy, *learner.policy.children())
        optimizers = [module.optimizer for module in modules if hasattr(module, "optimizer")]
        state[f"{name}.moments"] = [
            value.clone()
            for optimizer in optimizers
            for moments in optimizer.state.values()
            for value in moments.values()
        ]
        state[f"{name}.n_updates"] = learner._n_updates
    state["logged"] = dict(model.logger.name_to_value)
    return state


def _assert_same(actual: dict[str, Any], expected: dict[str, Any]) -> None:
    assert actual.keys() == expected.keys()
    for key, value in expected.items():
        if isinstance(value, list):
            assert len(actual[key]) == len(value), key
            assert all(th.equal(a, b) for a, b in zip(actual[key], value, strict=True)), key
        else:
            assert actual[key] == value, key


def _maze_run(threads: int | None) -> dict[str, Any]:
    env = make_vec_env("Maze2DMultiGoal-v0", n_envs=4, env_kwargs={"m": 0, "n_goals": 2}, seed=0)
    model = HRLMG(
        env,
        seed=0,
        learning_starts=300,
        gradient_steps=4,
        batch_size=32,
        buffer_size=5_000,
        selector_learning_starts=20,
        selector_gradient_steps=3,
        training_threads=threads,
    )
    model.learn(3_000, log_interval=None)
    assert model.bottom.model._n_updates > 0 and model.upper.model._n_updates > 0
    assert model.selector._n_updates > 0  # the selector's job ran in the phases too
    return _learned_state(model)


def test_the_mazes_learners_in_threads_learn_as_one_after_another() -> None:
    sequential = _maze_run(1)
    _assert_same(_maze_run(3), sequential)
    _assert_same(_maze_run(None), sequential)


@pytest.mark.parametrize("level_algorithm", ["ddpg", "td3"])
def test_the_continuous_levels_in_threads_learn_as_one_after_another(level_algorithm: str) -> None:
    # TD3 draws its target noise from torch's generator: its jobs run in the calling thread, in order
    def run(threads: int) -> dict[str, Any]:
        th.manual_seed(0)
        env = gym.make("PointMultiGoal-v0", n_goals=2, max_episode_steps=100)
        model = HRLMG(
            env,
            seed=0,
            learning_starts=200,
            gradient_steps=3,
            batch_size=32,
            buffer_size=5_000,
            level_algorithm=level_algorithm,
            training_threads=threads,
        )
        model.learn(1_200, log_interval=None)
        assert model.bottom.model._n_updates > 0
        return _learned_state(model)

    _assert_same(run(2), run(1))


def test_hacs_levels_in_threads_learn_as_one_after_another() -> None:
    def run(threads: int) -> dict[str, Any]:
        env = gym.make("PointMultiGoal-v0", n_goals=1, max_episode_steps=100)
        model = HAC(env, seed=0, learning_starts=200, gradient_steps=3, batch_size=32, training_threads=threads)
        model.learn(1_200, log_interval=None)
        return _learned_state(model)

    _assert_same(run(2), run(1))


def test_the_default_thread_count_is_one_per_learner_up_to_the_cores_the_actors_leave() -> None:
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2)
    model = HRLMG(env, seed=0)
    learners = len(model._goal_levels()) + len(model._other_learners())
    assert learners == 3  # two levels and the selector
    assert model._training_thread_count() == max(1, min(learners, available_cores()))
    assert HRLMG(env, seed=0, training_threads=2)._training_thread_count() == 2
    with_actors = HRLMG(env, seed=0, n_actors=available_cores())
    assert with_actors._training_thread_count() == 1


@pytest.mark.parametrize("value", [0, -1, 1.5, "2"])
def test_a_bad_thread_count_names_the_argument(value: Any) -> None:
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2)
    with pytest.raises(ValueError, match=r"training_threads .* integer >= 1, or None"):
        HRLMG(env, training_threads=value)


def test_a_saved_model_keeps_its_thread_count_and_load_may_change_it(tmp_path: Any) -> None:
    env = gym.make("Maze2DMultiGoal-v0", m=0, n_goals=2)
    HRLMG(env, seed=0, training_threads=1).save(tmp_path / "model")
    assert HRLMG.load(tmp_path / "model", env=env).training_threads == 1
    assert HRLMG.load(tmp_path / "model", env=env, training_threads=2).training_threads == 2
    with pytest.raises(ValueError, match="training_threads"):
        HRLMG.load(tmp_path / "model", env=env, training_threads=0)


def test_a_phase_finishes_its_jobs_in_order_after_every_computation() -> None:
    events: list[str] = []
    lock = threading.Lock()

    def job(name: str, seconds: float) -> TrainingJob:
        def compute() -> str:
            time.sleep(seconds)
            with lock:
                events.append(f"computed {name}")
            return name

        return TrainingJob(compute=compute, finish=lambda result: events.append(f"finished {result}"))

    with TrainingPhase(3) as phase:
        phase.add(job("slow", 0.2))
        phase.add(None)  # a learner that does not train this phase
        phase.add(job("fast", 0.0))
    computed, finished = events[:2], events[2:]
    assert sorted(computed) == ["computed fast", "computed slow"]
    assert finished == ["finished slow", "finished fast"]


@pytest.mark.parametrize("threads", [1, 2])
def test_a_failed_computation_is_raised_after_the_others_end_and_before_any_finish(threads: int) -> None:
    finished: list[str] = []
    ended = threading.Event()

    def failing() -> None:
        raise RuntimeError("the update failed")

    def slow() -> str:
        time.sleep(0.1)
        ended.set()
        return "slow"

    with pytest.raises(RuntimeError, match="the update failed"), TrainingPhase(threads) as phase:
        phase.add(TrainingJob(compute=failing, finish=lambda _: finished.append("failing")))
        phase.add(TrainingJob(compute=slow, finish=lambda _: finished.append("slow")))
    assert ended.is_set() and not finished


def test_a_job_that_draws_torch_random_numbers_runs_in_the_calling_thread() -> None:
    threads: list[str] = []
    job = TrainingJob(
        compute=lambda: threads.append(threading.current_thread().name),
        finish=lambda _: None,
        draws_torch_random=True,
    )
    with TrainingPhase(2) as phase:
        phase.add(job)
    assert threads == [threading.current_thread().name]


def test_the_blas_limit_holds_in_other_threads_until_its_holders_context_ends() -> None:
    def blas_threads() -> list[int]:
        return [info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"]

    before = blas_threads()
    inside: list[list[int]] = []
    entered, release = threading.Barrier(2), threading.Event()

    def worker() -> None:
        with single_thread_blas():  # another thread holds the limit: nothing changes
            entered.wait()
            release.wait()
            inside.append(blas_threads())
        inside.append(blas_threads())

    with single_thread_blas():
        with single_thread_blas():  # nested in the holder: the outer one restores
            pass
        assert all(count == 1 for count in blas_threads())
        thread = threading.Thread(target=worker)
        thread.start()
        entered.wait()
        release.set()
        thread.join()
    assert all(count == 1 for count in inside[0] + inside[1])
    assert blas_threads() == before
