"""Asynchronous training (``n_actors``): the same data as the synchronous loop, callbacks, logs,
save / load, the runner's cells, learning, and faults (a killed actor, a killed learner)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.callbacks import BaseCallback, StopTrainingOnMaxEpisodes
from stable_baselines3.common.logger import configure

from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.analysis.evaluation import run_episodes, summarize
from sb3_hrlmg.experiments.protocol import train_cell
from sb3_hrlmg.experiments.spec import BatchProtocol

TINY: dict[str, Any] = dict(buffer_size=5_000, batch_size=16, gradient_steps=2, learning_starts=100, net_arch=(16,))
SELECTOR: dict[str, Any] = dict(selector_batch_size=8, selector_learning_starts=2, selector_net_arch=(8,))


def point_env(max_episode_steps: int = 50) -> gym.Env:
    return gym.make("PointMultiGoal-v0", n_goals=2, max_episode_steps=max_episode_steps)


def actor_pids(model: Any) -> list[int]:
    assert model._actor_pool is not None
    return [process.pid for process in model._actor_pool.processes]


def gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    # a zombie (ended, not yet reaped by its parent) has ended too
    status = Path(f"/proc/{pid}/status")
    return status.exists() and "State:\tZ" in status.read_text()


def wait_gone(pids: list[int], seconds: float) -> bool:
    deadline = time.time() + seconds
    while time.time() < deadline:
        if all(gone(pid) for pid in pids):
            return True
        time.sleep(0.2)
    return False


def stored(model: HRLMG) -> dict[str, np.ndarray]:
    """What the buffers hold: every level's ring and the selector's transitions."""
    arrays: dict[str, np.ndarray] = {}
    for name, level in model._goal_levels().items():
        buffer = level.buffer
        n = buffer.size()
        arrays[f"{name}.states"] = buffer.observations["observation"][:n].copy()
        arrays[f"{name}.goals"] = buffer.observations["desired_goal"][:n].copy()
        arrays[f"{name}.actions"] = buffer.actions[:n].copy()
        arrays[f"{name}.rewards"] = buffer.rewards[:n].copy()
        arrays[f"{name}.seq_end"] = buffer.seq_end[:n].copy()
    selector = model.selector.replay_buffer
    assert selector is not None
    n = selector.size()
    arrays["selector.actions"] = selector.actions[:n].copy()
    arrays["selector.rewards"] = selector.rewards[:n].copy()
    arrays["selector.steps"] = selector.option_steps[:n].copy()  # type: ignore[attr-defined]
    return arrays


def test_one_actor_stores_exactly_what_the_synchronous_loop_stores() -> None:
    """Before any update the weights never change, so one actor (seeded as the model) must collect
    the synchronous run's transitions bit for bit: the hierarchy's rules are the same code."""
    kwargs = dict(TINY, learning_starts=10_000, **SELECTOR)
    synchronous = HRLMG(point_env(), seed=3, **kwargs)
    synchronous.learn(600)
    asynchronous = HRLMG(point_env(), seed=3, n_actors=1, **kwargs)
    asynchronous.learn(600)
    pids = actor_pids(asynchronous)
    try:
        assert asynchronous.num_timesteps == synchronous.num_timesteps == 600
        assert asynchronous._episode_num == synchronous._episode_num
        expected, got = stored(synchronous), stored(asynchronous)
        assert expected["bottom.states"].shape[0] > 500
        for key, array in expected.items():
            np.testing.assert_array_equal(got[key], array, err_msg=key)
        assert asynchronous._total_options == synchronous._total_options > 0
        assert list(asynchronous.ep_success_buffer) == list(synchronous.ep_success_buffer)
    finally:
        asynchronous.close_actors()
    assert wait_gone(pids, 10.0)


class CountingCallback(BaseCallback):
    def __init__(self) -> None:
        super().__init__()
        self.steps = self.rollouts_started = self.rollouts_ended = self.episodes = 0

    def _on_rollout_start(self) -> None:
        self.rollouts_started += 1

    def _on_step(self) -> bool:
        self.steps += 1
        self.episodes += int(np.sum(self.locals["dones"]))
        return True

    def _on_rollout_end(self) -> None:
        self.rollouts_ended += 1


@pytest.mark.parametrize("algorithm", [HRLMG, HAC])
def test_callbacks_see_every_step_and_episode_and_can_stop_training(algorithm: type) -> None:
    # HAC's top level proposes to the step limit here, so that every episode has 50 steps
    extra = SELECTOR if algorithm is HRLMG else {"limit_top_level_in_training": False}
    model = algorithm(point_env(), seed=0, n_actors=1, **TINY, **extra)
    counter = CountingCallback()
    model.learn(500, callback=counter)
    assert counter.steps == model.num_timesteps == 500
    assert counter.episodes == 10  # 50-step episodes
    assert counter.rollouts_started == counter.rollouts_ended == 10
    bottom = next(iter(model._goal_levels().values()))
    assert bottom.model._n_updates > 0
    # a callback's stop ends the actors' collection; what they collected by then is stored and counted
    stop = StopTrainingOnMaxEpisodes(max_episodes=3)
    before = model.num_timesteps
    model.learn(10_000, callback=stop, reset_num_timesteps=False)
    assert 150 <= model.num_timesteps - before < 400
    assert bottom.buffer.size() == model.num_timesteps
    model.close_actors()


def test_two_actors_on_two_environments_each_fill_one_buffer() -> None:
    from stable_baselines3.common.env_util import make_vec_env

    env = make_vec_env("PointMultiGoal-v0", n_envs=2, env_kwargs={"n_goals": 2, "max_episode_steps": 50})
    model = HRLMG(env, seed=0, n_actors=2, **TINY, **SELECTOR)
    counter = CountingCallback()
    model.learn(1_000, callback=counter)
    model.close_actors()
    # each actor stops at the run's budget as it sees it: at most one vector step of each beyond it
    assert 1_000 <= model.num_timesteps <= 1_000 + 2 * 2
    assert counter.steps * 2 == model.num_timesteps
    assert model.bottom.buffer.size() == model.num_timesteps
    assert counter.episodes >= 16
    # the actors have their own seeds: the selector's first options differ in their goals' positions
    obs = model.selector.replay_buffer.observations["desired_goals"][: model.selector.replay_buffer.size(), 0]
    assert len({tuple(np.round(goals.ravel(), 4)) for goals in obs}) > counter.episodes // 2


def test_lag_and_staleness_are_logged(tmp_path: Path) -> None:
    model = HRLMG(point_env(), seed=0, n_actors=1, **TINY, **SELECTOR)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(1_000, log_interval=5)
    model.close_actors()
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    for key in ("async/weight_lag", "async/data_age_s", "async/learner_wait", "async/actor_wait"):
        assert key in header, key


@pytest.mark.parametrize("max_actor_lag", [1, 2])
def test_an_episode_is_collected_at_most_max_actor_lag_phases_behind(
    max_actor_lag: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    import sb3_hrlmg.hierarchy.algorithm as algorithm_module

    lags: list[int] = []
    ingest = algorithm_module.ingest_packet

    def recording_ingest(model: Any, packet: Any) -> None:
        # training phases published since the weights the packet was collected with
        lags.append((model._actor_pool.weights.version - packet.weights_version) // 2)
        ingest(model, packet)

    monkeypatch.setattr(algorithm_module, "ingest_packet", recording_ingest)
    # a slow learner (many updates per short episode), so an unbounded actor would run ahead
    slow = {**TINY, "gradient_steps": 200, "learning_starts": 0}
    model = HRLMG(point_env(max_episode_steps=20), seed=0, n_actors=1, max_actor_lag=max_actor_lag, **slow, **SELECTOR)
    model.learn(600)
    model.close_actors()
    assert len(lags) >= 20
    assert max(lags) == max_actor_lag  # bounded, and the bound is reached: the actor overlaps the learner


def test_a_killed_actor_stops_learn_with_an_error_that_names_it() -> None:
    model = HRLMG(point_env(), seed=0, n_actors=1, **TINY, **SELECTOR)
    model.learn(200)
    pid = actor_pids(model)[0]

    class KillActor(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps == 300:
                os.kill(pid, signal.SIGKILL)
            return True

    started = time.time()
    with pytest.raises(RuntimeError, match=r"actor 0 .*\(pid \d+\) ended \(killed by signal SIGKILL\)"):
        model.learn(100_000, callback=KillActor(), reset_num_timesteps=False)
    assert time.time() - started < 60
    assert model._actor_pool is None
    # the next learn starts new actors
    model.learn(100, reset_num_timesteps=False)
    assert model.num_timesteps >= 400
    model.close_actors()


LEARNER_SCRIPT = textwrap.dedent(
    """
    import sys, gymnasium as gym
    from sb3_hrlmg import HRLMG
    from stable_baselines3.common.callbacks import BaseCallback

    class Announce(BaseCallback):
        def _on_step(self):
            if self.num_timesteps == 200:
                print(" ".join(str(p.pid) for p in self.model._actor_pool.processes), flush=True)
            return True

    if __name__ == "__main__":
        env = gym.make("PointMultiGoal-v0", n_goals=2, max_episode_steps=50)
        model = HRLMG(env, seed=0, n_actors=2, buffer_size=5000, learning_starts=100, batch_size=16,
                      gradient_steps=2, net_arch=(16,), selector_net_arch=(8,))
        model.learn(10_000_000, callback=Announce())
    """
)


def test_the_actors_end_with_a_learner_killed_by_sigkill(tmp_path: Path) -> None:
    script = tmp_path / "learner.py"
    script.write_text(LEARNER_SCRIPT)
    learner = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True)
    try:
        assert learner.stdout is not None
        pids = [int(pid) for pid in learner.stdout.readline().split()]
        assert len(pids) == 2 and not any(gone(pid) for pid in pids)
        learner.kill()
        learner.wait(timeout=10)
        assert wait_gone(pids, 15.0), "an actor outlived its learner"
    finally:
        learner.kill()


def test_save_load_keeps_the_mode_and_training_goes_on(tmp_path: Path) -> None:
    model = HRLMG(point_env(), seed=0, n_actors=1, max_actor_lag=2, **TINY, **SELECTOR)
    model.learn(300)
    model.save(tmp_path / "model")
    model.close_actors()
    loaded = HRLMG.load(tmp_path / "model", env=point_env())
    assert (loaded.n_actors, loaded.max_actor_lag, loaded._actor_pool) == (1, 2, None)
    loaded.learn(0, reset_num_timesteps=False)  # nothing to collect: no actor is started
    assert loaded._actor_pool is None
    loaded.learn(200, reset_num_timesteps=False, progress_bar=True)
    assert loaded.num_timesteps == 500
    loaded.close_actors()
    synchronous = HRLMG.load(tmp_path / "model", env=point_env(), n_actors=0)
    synchronous.learn(100, reset_num_timesteps=False)
    assert synchronous._actor_pool is None and synchronous.num_timesteps == 400


def test_a_runner_cell_trains_with_actors_and_resumes(tmp_path: Path) -> None:
    hyper = {"learning_starts": 0, "gradient_steps": 1, "batch_size": 32, "buffer_size": 5000, "n_actors": 1}
    train_cell("hrlmg", "PointMultiGoal-v0", {"max_episode_steps": 30}, hyper, 0, BatchProtocol(2, 2, 2), tmp_path)
    rows = [json.loads(line) for line in (tmp_path / "curve_seed0.jsonl").read_text().splitlines()]
    assert [row["batch"] for row in rows] == [1, 2]
    assert rows[-1]["train_episodes"] == 4 and rows[-1]["timesteps"] >= 4 * 30 - 30
    # one more batch resumes from the checkpoint, with actors again
    train_cell("hrlmg", "PointMultiGoal-v0", {"max_episode_steps": 30}, hyper, 0, BatchProtocol(2, 2, 3), tmp_path)
    rows = [json.loads(line) for line in (tmp_path / "curve_seed0.jsonl").read_text().splitlines()]
    assert [row["batch"] for row in rows] == [1, 2, 3]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_actors": -1}, r"n_actors must be an integer >= 0"),
        ({"n_actors": 1.5}, r"n_actors must be an integer >= 0"),
        ({"n_actors": "2"}, r"n_actors must be an integer >= 0"),
        ({"max_actor_lag": 0}, r"max_actor_lag must be an integer >= 1"),
    ],
)
def test_bad_actor_settings_are_named(kwargs: dict[str, Any], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        HRLMG(point_env(), **kwargs)


def test_an_environment_an_actor_cannot_make_again_is_refused_by_name() -> None:
    from sb3_hrlmg.envs.point import PointMultiGoalEnv

    model = HRLMG(PointMultiGoalEnv(n_goals=2), n_actors=1, **TINY)
    with pytest.raises(ValueError, match=r"n_actors=.*has none"):
        model.learn(100)


def test_a_main_script_read_from_stdin_is_refused_by_name(monkeypatch: pytest.MonkeyPatch) -> None:
    # spawn would import "<stdin>" again in the actor, which dies before it is ready
    main = sys.modules["__main__"]
    monkeypatch.setattr(main, "__spec__", None, raising=False)
    monkeypatch.setattr(main, "__file__", "<stdin>", raising=False)
    model = HRLMG(point_env(), seed=0, n_actors=1, **TINY, **SELECTOR)
    with pytest.raises(ValueError, match=r"n_actors=.*standard input.*n_actors=0"):
        model.learn(200)


def test_an_actor_that_dies_while_starting_is_an_error_not_a_hang(tmp_path: Path) -> None:
    # an actor that failed before it read its start pickle once blocked the learner's spawn for ever
    script = tmp_path / "learner.py"
    script.write_text(
        textwrap.dedent(
            """
            import gymnasium as gym
            from sb3_hrlmg import HRLMG

            if __name__ != "__main__":  # the actor, importing this script again, dies before it reads its start
                raise SystemExit(3)
            # the default networks: a saved model of more than the 64 KiB a pipe holds
            model = HRLMG(gym.make("PointMultiGoal-v0", n_goals=2, max_episode_steps=50), n_actors=1, buffer_size=5000)
            model.learn(1000)
            """
        )
    )
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120)
    assert result.returncode != 0
    assert "actor 0 of asynchronous training" in result.stderr and "exit code 3" in result.stderr


def test_asynchronous_training_learns_the_point_task() -> None:
    """The learning check of the asynchronous mode in CI: one actor, the point task with 2 goals."""
    model = HRLMG("PointMultiGoal-v0", seed=0, n_actors=1, learning_starts=2_000)
    model.learn(120_000)  # about 2.5 minutes on 2 cores
    model.close_actors()
    success = summarize(run_episodes(model, gym.make("PointMultiGoal-v0"), 50, seed=100))["success_rate"]["mean"]
    assert success >= 0.9, success


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"n_actors": -1}, r"n_actors must be an integer >= 0"),
        ({"max_actor_lag": 0.5}, r"max_actor_lag must be an integer >= 1"),
        ({"seed": "a"}, r"seed must be None or an integer"),
        ({"stats_window_size": 0}, r"stats_window_size .* must be an integer >= 1"),
    ],
)
def test_load_checks_its_overrides_as_the_constructor_does(
    kwargs: dict[str, Any], message: str, tmp_path: Path
) -> None:
    HRLMG(point_env(), **TINY).save(tmp_path / "model")
    with pytest.raises(ValueError, match=message):
        HRLMG.load(tmp_path / "model", **kwargs)
    assert HRLMG.load(tmp_path / "model", seed=np.int64(5), n_actors=2).seed == 5
