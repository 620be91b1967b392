"""Asynchronous training: actor processes collect experience while the learner trains.

With ``n_actors >= 1`` (``HRLMG(..., n_actors=1)``), :meth:`~sb3_hrlmg.hierarchy.algorithm.HierarchicalAlgorithm.learn`
runs the environments in actor processes and keeps only the updates in its own process (the learner):

* **An actor** holds a copy of the model and its own environments (made again from the training
  environments' ``spec``) and runs the same ``collect_rollouts`` as synchronous training: one
  episode per call, with every rule of the hierarchy (attempts, subgoal tests, hindsight, the
  dynamic goal test). Its replay buffers have *sinks*: a closed sequence or a stored option goes
  into a list instead of the ring (``GoalSequenceBuffer.sequence_sink``,
  ``OptionReplayBuffer.option_sink``). After each episode the actor sends one :class:`ActorPacket`
  (the episode's closed sequences as arrays, its options, its episode statistics) through a queue:
  one message per episode, never one per step.
* **The learner** writes a packet's rows into its buffers (``write_rows``, ``write_option``: the
  same contiguous writes as synchronous training), calls the callbacks' ``on_step`` once per step
  the packet holds, and then runs the training phases the synchronous loop would (one per finished
  episode, ``gradient_steps`` updates each), so the updates per environment step are unchanged.
  After each phase it publishes every network's weights (:class:`SharedWeights`, shared memory
  under a sequence lock); an actor takes the newest before each episode.
* **The lag is bounded**: before each collection an actor waits until the learner has trained on all
  but ``max_actor_lag`` of the packets it sent (a count in shared memory, raised after each packet's
  training phases). A packet is one ``collect_rollouts`` call, one episode on one environment, so with
  one actor on one environment and ``max_actor_lag=1`` an episode is collected with the weights of every
  phase but the one of the episode before it, which the learner trains on meanwhile (with more actors,
  the others' packets come between, and the lag in phases grows with their number).
  The lag (training phases between the weights an episode was collected with and the learner's
  when it is stored) and the age of the data when it becomes sampleable are logged
  (``async/weight_lag``, ``async/data_age_s``), with the share of time each side waited for the
  other (``async/learner_wait``, ``async/actor_wait``).

Actors live as long as the model (kept across ``learn`` calls, as the environments' episodes are in
synchronous training): ``model.close_actors()``, ``set_env``, the model's deletion, the end of the
process or a ``kill -9`` of it end them (each watches its parent). A failed or killed actor stops
``learn`` with an error that names it. The processes are started with ``spawn``, so a script that
trains with actors needs the usual ``if __name__ == "__main__":`` guard, as with SB3's ``SubprocVecEnv``.
"""

from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import io
import os
import queue
import signal
import sys
import time
import traceback
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import partial
from multiprocessing import get_context
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv

from sb3_hrlmg.common.logger import record_finished_episodes
from sb3_hrlmg.common.processes import stop_with_parent
from sb3_hrlmg.hierarchy.buffers import GoalSequenceBuffer, OptionReplayBuffer, OptionRow, SequenceRows

if TYPE_CHECKING:
    from sb3_hrlmg.hierarchy.algorithm import HierarchicalAlgorithm

#: seconds the learner waits for a packet before it checks that every actor is alive
POLL_SECONDS = 1.0
#: seconds an actor may take to build its model and environments
START_TIMEOUT_SECONDS = 600.0
#: actor ``k`` is seeded ``seed + SEED_STRIDE * k`` (actor 0 with the model's own seed)
SEED_STRIDE = 7919
#: the thread-count variables an actor starts with: one core per actor
SINGLE_THREAD_ENVIRONMENT = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


@dataclass
class ActorPacket:
    """What an actor collected in one :meth:`collect_rollouts` call (one episode, or a cut one).

    :param actor: the actor's index.
    :param sequences: per goal level (by attribute name), its closed sequences in the order they closed.
    :param options: per other learner with an option buffer (the selector), its options in order.
    :param n_envs: the actor's environments (primitive steps per vector step).
    :param vec_steps: vector steps collected (``steps = vec_steps * n_envs``).
    :param phase_steps: the training phases it asks for, one per episode ended on the last step (or one
        for a cut collection): the steps its environment made since its last phase
        (``HierarchicalAlgorithm._count_collection_step``).
    :param continue_training: False when the budget or the learner stopped the collection.
    :param episode_ends: ``(vector step index, dones (n_envs,), infos)`` of every step on which an
        episode ended, the infos without their ``terminal_observation``.
    :param subgoal_hit_rates: the episodes' subgoal hit rates (``rollout/subgoal_hit_rate``).
    :param counters: the algorithm's collection counters accrued in the packet (``_collection_counters``).
    :param weights_version: the version of the weights it was collected with.
    :param started: ``time.time()`` when its collection began.
    :param ended: ``time.time()`` when it ended.
    :param actor_wait_s: seconds the actor waited for the learner before this packet (the lag bound, room in the queue).
    """

    actor: int
    sequences: dict[str, list[SequenceRows]]
    options: dict[str, list[OptionRow]]
    n_envs: int
    vec_steps: int
    phase_steps: list[int]
    continue_training: bool
    episode_ends: list[tuple[int, np.ndarray, list[dict[str, Any]]]]
    subgoal_hit_rates: list[float]
    counters: dict[str, int]
    weights_version: int
    started: float
    ended: float
    actor_wait_s: float = 0.0

    @property
    def steps(self) -> int:
        """Primitive steps collected (over the actor's environments)."""
        return self.vec_steps * self.n_envs


def shared_block(nbytes: int) -> Any:
    """A block of shared memory for the actors: a ``RawArray`` of the start method's context, handed
    to each actor at its start (no lock: every entry has one writer)."""
    return get_context(start_method()).RawArray(ctypes.c_byte, nbytes)


class SharedWeights:
    """Every network's weights in one block of shared memory, under a sequence lock.

    Layout: ``int64`` version, then the ``float32`` entries of ``policy.state_dict()`` in its order.
    The learner (the only writer) makes the version odd, writes, and makes it even again with the
    next version; a reader copies and keeps the copy only if the version was even and unchanged
    around it, so it never loads a half-written set.

    :param policy: the model's policy container (``HierarchyPolicy``: every learner's networks).
    :param block: the block to use (an actor's, from the learner), or ``None`` to make one (the learner).
    """

    def __init__(self, policy: th.nn.Module, block: Any = None) -> None:
        self.policy = policy
        tensors = self._tensors()
        if any(tensor.dtype != th.float32 for tensor in tensors):
            raise TypeError("asynchronous training shares float32 networks only")
        self.size = sum(tensor.numel() for tensor in tensors)
        self.block = shared_block(8 + 4 * self.size) if block is None else block
        self._version = np.frombuffer(self.block, dtype=np.int64, count=1, offset=0)
        self._values = np.frombuffer(self.block, dtype=np.float32, count=self.size, offset=8)

    def _tensors(self) -> list[th.Tensor]:
        # read each time: a level's networks may be replaced between learn calls (a transferred actuator)
        return list(self.policy.state_dict().values())

    @property
    def version(self) -> int:
        """The version of the published weights (even; 0 before the first publication)."""
        return int(self._version[0]) // 2 * 2

    def publish(self) -> None:
        """Write the policy's current weights (the learner, after a training phase)."""
        self._version[0] += 1  # odd: writing
        offset = 0
        for tensor in self._tensors():
            n = tensor.numel()
            self._values[offset : offset + n] = tensor.detach().reshape(-1).numpy()
            offset += n
        self._version[0] += 1  # even: the next version

    def read_into(self, known_version: int) -> int:
        """Load the published weights into this process's policy if newer than ``known_version``;
        return the version it holds afterwards."""
        while True:
            before = int(self._version[0])
            if before == known_version:
                return known_version
            if before % 2:
                time.sleep(0.0005)  # the learner is writing (a copy of about a megabyte)
                continue
            values = self._values.copy()
            if int(self._version[0]) == before:
                break
        offset = 0
        with th.no_grad():
            for tensor in self._tensors():
                n = tensor.numel()
                tensor.copy_(th.from_numpy(values[offset : offset + n]).view_as(tensor))
                offset += n
        return before


class _Control:
    """A small shared block: the learner's stop flag, each actor's step count in the current ``learn``
    and how many of each actor's episodes the learner has trained on.

    Layout (``int64``): ``[stop, steps of actor 0 .. n-1, episodes trained of actor 0 .. n-1]``. Each
    slot has one writer (an actor its steps, the learner the rest), so no lock is needed; an actor's
    view of the run's steps is the learner's count when the call began plus the sum of the step slots.
    """

    def __init__(self, n_actors: int, block: Any = None) -> None:
        self.n_actors = n_actors
        self.block = shared_block(8 * (1 + 2 * n_actors)) if block is None else block
        self.values = np.frombuffer(self.block, dtype=np.int64, count=1 + 2 * n_actors)

    @property
    def stop(self) -> bool:
        return bool(self.values[0])

    def set_stop(self, stop: bool) -> None:
        self.values[0] = int(stop)

    def steps(self) -> int:
        return int(self.values[1 : 1 + self.n_actors].sum())

    def set_actor_steps(self, actor: int, steps: int) -> None:
        self.values[1 + actor] = steps

    def reset_steps(self) -> None:
        """Zero the step and trained-episode counts (a new ``learn`` call)."""
        self.values[1:] = 0

    def trained(self, actor: int) -> int:
        """Episodes (packets) of ``actor`` the learner has trained on and published weights after."""
        return int(self.values[1 + self.n_actors + actor])

    def count_trained(self, actor: int) -> None:
        self.values[1 + self.n_actors + actor] += 1

    def wait_until_trained(self, actor: int, episodes: int) -> float:
        """Block until the learner has trained on ``episodes`` of ``actor``'s packets, or the stop
        flag is set; return the seconds waited. (Polling: a wait ends within half a millisecond of
        the publication, against episodes of hundreds of milliseconds.)"""
        if self.trained(actor) >= episodes or self.stop:
            return 0.0
        started = time.time()
        while self.trained(actor) < episodes and not self.stop:
            time.sleep(0.0005)
        return time.time() - started


@dataclass
class _ActorSettings:
    """What an actor process is started with (pickled to it).

    The saved model travels in shared memory, not in the pickle: ``spawn`` writes the pickle into a pipe
    whose reading end the parent holds until the write ends, so a pickle larger than the pipe (64 KiB) to
    a child that died while starting would block the learner for ever, not raise.
    """

    index: int
    algorithm: type[HierarchicalAlgorithm]
    model_block: Any
    env_specs: list[Any]
    seed: int | None
    n_actors: int
    max_actor_lag: int


class _ActorStepCallback(BaseCallback):
    """The actor's callback: counts its steps into the shared block, keeps the model's step count at
    the run's (all actors'), records the steps on which episodes end, and stops on the learner's flag."""

    def __init__(self, control: _Control, index: int) -> None:
        super().__init__()
        self.control = control
        self.index = index
        self.start_steps = 0
        self.own_steps = 0
        self.vec_steps = 0
        self.episode_ends: list[tuple[int, np.ndarray, list[dict[str, Any]]]] = []

    def _on_step(self) -> bool:
        assert self.model is not None
        n_envs = self.model.env.num_envs  # type: ignore[union-attr]
        self.own_steps += n_envs
        self.control.set_actor_steps(self.index, self.own_steps)
        # what the model compares with its budget: the steps of every actor in this learn call
        self.model.num_timesteps = self.start_steps + self.control.steps()
        dones = self.locals["dones"]
        if dones.any():
            infos = [
                {key: value for key, value in info.items() if key != "terminal_observation"}
                for info in self.locals["infos"]
            ]
            self.episode_ends.append((self.vec_steps, np.array(dones), infos))
        self.vec_steps += 1
        return not self.control.stop


def _make_monitored(spec: Any) -> gym.Env:
    return Monitor(gym.make(spec))


def _actor_model(settings: _ActorSettings) -> HierarchicalAlgorithm:
    """The actor's copy of the model, on its own environments, its buffers writing into sinks."""
    env_fns: list[Callable[[], gym.Env]] = [partial(_make_monitored, spec) for spec in settings.env_specs]
    vec_env = DummyVecEnv(env_fns)
    model: HierarchicalAlgorithm = settings.algorithm.load(
        io.BytesIO(bytes(memoryview(settings.model_block))),
        env=vec_env,
        device="cpu",
        seed=settings.seed,
        n_actors=0,
        tensorboard_log=None,
        verbose=0,
    )
    # actor 0 explores with the model's own generator; the others with their own seeds
    if settings.index > 0:
        model._rng = np.random.default_rng(settings.seed)
        model.policy.rng = model._rng
    for level in model._goal_levels().values():
        level.buffer.sequence_sink = []
    for learner in model._other_learners().values():
        if isinstance(learner.replay_buffer, OptionReplayBuffer):
            learner.replay_buffer.option_sink = []
    return model


def _refresh_acting(model: HierarchicalAlgorithm) -> None:
    # acting runs on numpy copies of the level networks
    for level in model._goal_levels().values():
        level.refresh_inference()


def _actor_main(settings: _ActorSettings, weights_block: Any, control_block: Any, commands: Any, packets: Any) -> None:
    """An actor process: build the model, then collect for every ``learn`` command until told to close."""
    stop_with_parent(os.getppid())
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the learner's to handle: it ends the actors
    th.set_num_threads(1)
    try:
        model = _actor_model(settings)
        weights = SharedWeights(model.policy, weights_block)
        control = _Control(settings.n_actors, control_block)
        callback = _ActorStepCallback(control, settings.index)
        packets.put(("ready", settings.index, None))
        version = -1
        while True:
            command = commands.get()
            if command[0] == "close":
                break
            _, start_steps, total_timesteps, reset_num_timesteps = command
            model._setup_learn(total_timesteps, None, reset_num_timesteps, "actor", False)
            model._total_timesteps = total_timesteps
            model.num_timesteps = start_steps
            callback.init_callback(model)
            callback.start_steps, callback.own_steps = start_steps, 0
            model._rollout = model._new_rollout_state()
            waited, sent = 0.0, 0
            while True:
                # the lag bound: the learner has trained on all but max_actor_lag of this actor's episodes
                waited += control.wait_until_trained(settings.index, sent - settings.max_actor_lag)
                newest = weights.read_into(version)
                if newest != version:  # the numpy copies only when the weights changed
                    version = newest
                    _refresh_acting(model)
                model._update_current_progress_remaining(model.num_timesteps, model._total_timesteps)
                callback.vec_steps, callback.episode_ends = 0, []
                counters_before = model._collection_counter_values()
                started = time.time()
                rollout = model.collect_rollouts(model.env, callback)  # type: ignore[arg-type]
                packet = ActorPacket(
                    actor=settings.index,
                    sequences=_drain_sequences(model),
                    options=_drain_options(model),
                    n_envs=model.env.num_envs,  # type: ignore[union-attr]
                    vec_steps=callback.vec_steps,
                    phase_steps=list(model._phase_steps),
                    continue_training=rollout.continue_training,
                    episode_ends=callback.episode_ends,
                    subgoal_hit_rates=list(model._recent_subgoal_hits),
                    counters={
                        name: value - counters_before[name]
                        for name, value in model._collection_counter_values().items()
                    },
                    weights_version=version,
                    started=started,
                    ended=time.time(),
                    actor_wait_s=waited,
                )
                model._recent_subgoal_hits.clear()
                before_put = time.time()
                packets.put(("packet", settings.index, packet))
                sent += 1
                waited = time.time() - before_put
                if not rollout.continue_training:
                    break
    except BaseException:  # whatever ends the actor, the learner must hear of it
        packets.put(("error", settings.index, traceback.format_exc()))
        raise


def _drain_sequences(model: HierarchicalAlgorithm) -> dict[str, list[SequenceRows]]:
    drained: dict[str, list[SequenceRows]] = {}
    for name, level in model._goal_levels().items():
        sink = level.buffer.sequence_sink
        assert sink is not None
        drained[name] = list(sink)
        sink.clear()
    return drained


def _drain_options(model: HierarchicalAlgorithm) -> dict[str, list[OptionRow]]:
    drained: dict[str, list[OptionRow]] = {}
    for name, learner in model._other_learners().items():
        buffer = learner.replay_buffer
        if isinstance(buffer, OptionReplayBuffer) and buffer.option_sink is not None:
            drained[name] = list(buffer.option_sink)
            buffer.option_sink.clear()
    return drained


def actor_env_specs(env: VecEnv, name: str) -> list[Any]:
    """The ``spec`` of every training environment, what an actor makes its own from.

    :raises ValueError: naming the parameter when an environment has no spec (made without
        ``gymnasium.make``), which an actor could not make again.
    """
    specs = env.get_attr("spec")
    if any(spec is None for spec in specs):
        raise ValueError(
            f"{name}(n_actors=...) makes each actor's environments again from the training environments' "
            "gymnasium spec, and this environment has none: pass an environment id or one made with "
            "gymnasium.make, or n_actors=0"
        )
    return [_without_monitor(spec, name) for spec in specs]


def check_main_importable(name: str) -> None:
    """Refuse, naming the parameter, a main script that the ``spawn`` start method cannot import again.

    A spawned actor first imports the learner's ``__main__`` from its file; a script read from standard
    input (``python - < script.py``: ``__file__ == "<stdin>"``) has none, and the actor would die
    before it starts. An interactive session or ``python -c`` (no ``__file__``) is fine.

    :raises ValueError: for a main module whose ``__file__`` is not a file.
    """
    main = sys.modules.get("__main__")
    if main is None or getattr(getattr(main, "__spec__", None), "name", None) is not None:
        return
    path = getattr(main, "__file__", None)
    if path is not None and not os.path.isfile(path):
        raise ValueError(
            f"{name}(n_actors=...) starts its actors with multiprocessing's 'spawn', which imports the main "
            f"script again from its file, and this one has none ({path!r}, a script read from standard input): "
            "run it from a file, or pass n_actors=0"
        )


def _without_monitor(spec: Any, name: str) -> Any:
    """``spec`` without SB3's ``Monitor`` (an actor adds its own); another wrapper that gymnasium cannot
    make again (no recorded arguments) is refused, naming it."""
    kept = []
    for wrapper in spec.additional_wrappers:
        if wrapper.entry_point == f"{Monitor.__module__}:{Monitor.__name__}":
            continue
        if wrapper.kwargs is None:
            raise ValueError(
                f"{name}(n_actors=...) makes each actor's environments again from the training environments' "
                f"gymnasium spec, and their wrapper {wrapper.name} records no constructor arguments "
                "(gymnasium.utils.RecordConstructorArgs), so it cannot be made again: register an environment "
                "that applies it, or use n_actors=0"
            )
        kept.append(wrapper)
    return dataclasses.replace(spec, additional_wrappers=tuple(kept))


def start_method() -> str:
    """``spawn``: a fresh interpreter per actor, whose parent is the learner itself (so it can watch
    it), on every platform; the learner's torch threads and open files are not inherited."""
    return "spawn"


@dataclass
class _Timers:
    """How long each side waited for the other since the last log dump."""

    learner_wait: float = 0.0
    actor_wait: float = 0.0
    since: float = field(default_factory=time.time)


class ActorPool:
    """The actor processes of one model, and the learner's side of their queues and shared memory.

    :param model: the learner's model (its policy's weights are shared; its environments' specs made again).
    :param n_actors: actor processes (each with as many environments as the model's VecEnv).
    :param max_actor_lag: episodes each actor may have collected and not yet had trained on.
    """

    def __init__(self, model: HierarchicalAlgorithm, n_actors: int, max_actor_lag: int) -> None:
        assert model.env is not None
        name = type(model).__name__
        specs = actor_env_specs(model.env, name)
        check_main_importable(name)
        self.n_actors = n_actors
        self.env_ids = [getattr(spec, "id", None) for spec in specs]
        context = get_context(start_method())
        self.weights = SharedWeights(model.policy)
        self.control = _Control(n_actors)
        self.packets = context.Queue(maxsize=n_actors * max_actor_lag)
        self.commands = [context.SimpleQueue() for _ in range(n_actors)]
        buffer = io.BytesIO()
        model.save(buffer)
        model_bytes = buffer.getvalue()
        self.model_block = shared_block(len(model_bytes))
        memoryview(self.model_block).cast("B")[:] = model_bytes
        self.processes = []
        previous = {key: os.environ.get(key) for key in SINGLE_THREAD_ENVIRONMENT}
        os.environ.update(SINGLE_THREAD_ENVIRONMENT)
        try:
            for index in range(n_actors):
                settings = _ActorSettings(
                    index=index,
                    algorithm=type(model),
                    model_block=self.model_block,
                    env_specs=specs,
                    seed=None if model.seed is None else model.seed + SEED_STRIDE * index,
                    n_actors=n_actors,
                    max_actor_lag=max_actor_lag,
                )
                process = context.Process(  # type: ignore[attr-defined]
                    target=_actor_main,
                    args=(settings, self.weights.block, self.control.block, self.commands[index], self.packets),
                    name=f"{name}-actor-{index}",
                    daemon=True,
                )
                process.start()
                self.processes.append(process)
        finally:
            for key, value in previous.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value
        self.closed = False
        self.running = 0
        self.timers = _Timers()
        # the processes and shared blocks go with the model, at the latest
        self._finalizer = weakref.finalize(self, ActorPool._release, self.processes, self.commands, 2.0)
        ready = 0
        deadline = time.time() + START_TIMEOUT_SECONDS
        while ready < n_actors:
            kind, index, _ = self._get(deadline)
            if kind != "ready":
                raise RuntimeError(f"actor {index} sent {kind!r} before it was ready")
            ready += 1

    # ------------------------------------------------------------------ learner side
    def begin(self, start_steps: int, total_timesteps: int, reset_num_timesteps: bool) -> None:
        """Start every actor collecting for one ``learn`` call, from the weights as they are now."""
        self.weights.publish()
        self.control.set_stop(False)
        self.control.reset_steps()
        for commands in self.commands:
            commands.put(("learn", start_steps, total_timesteps, reset_num_timesteps))
        self.running = self.n_actors

    def publish(self, trained_actor: int | None = None) -> None:
        """Share the learner's current weights with the actors, after training on a packet of
        ``trained_actor`` (counted for its lag bound)."""
        self.weights.publish()
        if trained_actor is not None:
            self.control.count_trained(trained_actor)

    def stop(self) -> None:
        """Tell the actors to end their collection at the next step (a callback stopped training)."""
        self.control.set_stop(True)

    def packets_until_done(self) -> Iterator[ActorPacket]:
        """Every packet of the current ``learn`` call, as they come, until every actor has finished it."""
        while self.running:
            waited = time.time()
            kind, index, payload = self._get(None)
            self.timers.learner_wait += time.time() - waited
            if kind != "packet":
                raise RuntimeError(f"actor {index} sent {kind!r} while collecting")
            packet: ActorPacket = payload
            self.timers.actor_wait += packet.actor_wait_s
            if not packet.continue_training:
                self.running -= 1
            yield packet

    def _get(self, deadline: float | None) -> tuple[str, int, Any]:
        """The next message from any actor; a clear error if one has failed or died instead."""
        while True:
            try:
                kind, index, payload = self.packets.get(timeout=POLL_SECONDS)
            except queue.Empty:
                self._check_alive()
                if deadline is not None and time.time() > deadline:
                    self.close()
                    raise TimeoutError(
                        f"the actors did not start within {START_TIMEOUT_SECONDS:.0f} s (building the model "
                        f"and the environments {self.env_ids})"
                    ) from None
                continue
            if kind == "error":
                self.close()
                raise RuntimeError(f"actor {index} of asynchronous training failed:\n{payload}")
            return kind, index, payload

    def _check_alive(self) -> None:
        for index, process in enumerate(self.processes):
            if process.exitcode is not None:
                code = process.exitcode
                how = f"killed by signal {signal.Signals(-code).name}" if code < 0 else f"exit code {code}"
                self.close()
                raise RuntimeError(
                    f"actor {index} of asynchronous training (pid {process.pid}) ended ({how}) while the learner "
                    "waited for its experience; training stopped. The model keeps what it learned so far: save it, "
                    "or call learn() again to start new actors"
                )

    def take_timers(self) -> tuple[float, float]:
        """The shares of time since the last call the learner waited for packets and the actors for the
        learner (the lag bound)."""
        elapsed = max(time.time() - self.timers.since, 1e-9)
        shares = self.timers.learner_wait / elapsed, self.timers.actor_wait / (elapsed * self.n_actors)
        self.timers = _Timers()
        return shares

    def alive(self) -> bool:
        """Whether every actor process is running."""
        return not self.closed and all(process.exitcode is None for process in self.processes)

    def close(self) -> None:
        """End the actors: those waiting between ``learn`` calls are told to close, those collecting
        (training stopped by an error) are terminated."""
        if self.closed:
            return
        self.closed = True
        self.control.set_stop(True)
        self._finalizer()

    @staticmethod
    def _release(processes: list[Any], commands: list[Any], wait_seconds: float) -> None:
        # an actor between learn calls reads the command and ends; one still collecting is terminated
        for queue_of_commands, process in zip(commands, processes, strict=True):
            if process.exitcode is None:
                with contextlib.suppress(OSError, ValueError):  # a queue already closed
                    queue_of_commands.put(("close",))
        deadline = time.time() + wait_seconds
        for process in processes:
            process.join(timeout=max(deadline - time.time(), 0.0))
            if process.exitcode is None:
                process.terminate()
                process.join(timeout=5.0)
            if process.exitcode is None:
                process.kill()
                process.join(timeout=5.0)


def ingest_packet(model: HierarchicalAlgorithm, packet: ActorPacket) -> None:
    """Write a packet's experience into the learner's buffers and statistics (not its step count)."""
    levels = model._goal_levels()
    for name, sequences in packet.sequences.items():
        buffer: GoalSequenceBuffer = levels[name].buffer
        for rows in sequences:
            buffer.write_rows(rows)
    others = model._other_learners()
    for name, options in packet.options.items():
        option_buffer = others[name].replay_buffer
        assert isinstance(option_buffer, OptionReplayBuffer)
        for row in options:
            option_buffer.write_option(row)
            model._on_option_ingested(name)
    for _, dones, infos in packet.episode_ends:
        record_finished_episodes(model, infos, dones, model._recent_goals_reached)
    model._recent_subgoal_hits.extend(packet.subgoal_hit_rates)
    for name, value in packet.counters.items():
        setattr(model, name, getattr(model, name) + value)
