"""A training phase's learners updated side by side in threads, with the numbers of one after another.

A hierarchy's training phase updates several learners that share nothing: each goal level its own
networks on its own buffer's rows, and HRL-MG's selector its own. Their updates are the arithmetic of
small matrix products (numpy's, or torch's kernels), which release Python's GIL, so on a machine with
cores to spare the learners' updates can run at once. What must keep its order is every draw from a
global random generator: the minibatches are drawn from numpy's (``np.random``, as SB3's buffers draw
them), so each learner's phase is split into

* its **preparation** in the calling thread, in the learners' order: the minibatches drawn, the
  learning rate set (``prepare``: the caller's code before it makes a :class:`TrainingJob`);
* its **computation** (:attr:`TrainingJob.compute`), in a worker thread: the updates of this learner's
  networks and optimizer on the rows drawn for it, touching nothing another learner reads and drawing
  from no global generator; a computation that does (TD3's target noise from torch's generator)
  says so (:attr:`TrainingJob.draws_torch_random`) and runs in the calling thread, where the draws
  keep their order;
* its **finish** (:attr:`TrainingJob.finish`) in the calling thread once every computation has
  ended, in the learners' order: counters, logger records, target networks, the acting copies.

So a phase's parameters come out bit for bit the same with any number of threads
(``tests/test_training_threads.py``); ``HRLMG(..., training_threads=1)`` runs each job's computation
where it is prepared, as before the threads existed. numpy's BLAS is held on one thread per product
through the phase (:func:`~sb3_hrlmg.hierarchy.fast.numpy_mlp.single_thread_blas`): the threads are
the parallelism, and splitting a product of these sizes costs more than it saves.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor, wait
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from sb3_hrlmg.hierarchy.fast.numpy_mlp import single_thread_blas


@dataclass(frozen=True)
class TrainingJob:
    """One learner's part of a training phase, split where a worker thread may run it.

    :param compute: the updates (no arguments; returns what ``finish`` takes): they touch only this
        learner's networks, optimizer and the rows drawn for it, and, unless ``draws_torch_random``,
        draw from no global random generator.
    :param finish: the calling thread's part after every computation of the phase has ended, given
        ``compute``'s result.
    :param draws_torch_random: ``compute`` draws from torch's global generator; it then runs in the
        calling thread, so that such draws keep their order.
    """

    compute: Callable[[], Any]
    finish: Callable[[Any], None]
    draws_torch_random: bool = False


def available_cores() -> int:
    """The CPU cores this process may run on (its affinity where the platform has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


# (process id, workers) -> pool: a forked child, which inherits the dict but none of its threads, makes its own
_EXECUTORS: dict[tuple[int, int], ThreadPoolExecutor] = {}
_EXECUTORS_LOCK = threading.Lock()


def _executor(workers: int) -> ThreadPoolExecutor:
    """This process's pool of ``workers`` threads (made on first use; its idle threads cost nothing)."""
    key = (os.getpid(), workers)
    with _EXECUTORS_LOCK:
        executor = _EXECUTORS.get(key)
        if executor is None:
            executor = _EXECUTORS[key] = ThreadPoolExecutor(workers, thread_name_prefix="sb3_hrlmg-training")
        return executor


class TrainingPhase:
    """A context that runs the :class:`TrainingJob` s added to it: with ``threads > 1`` each job's
    computation starts in a worker thread as soon as it is added (so the next learner's minibatches
    are drawn while it runs), and on leaving, once all have ended, the finishes run in the order the
    jobs were added. With ``threads == 1`` a job computes when it is added.

    An error in a computation is raised on leaving, after every other computation has ended and
    before any finish runs.

    :param threads: most computations at once (the calling thread waits meanwhile); ``>= 1``.
    """

    def __init__(self, threads: int) -> None:
        if threads < 1:
            raise ValueError(f"threads must be >= 1, got {threads}")
        self.threads = threads
        self._jobs: list[tuple[TrainingJob, Future[Any]]] = []
        self._blas: Any = None

    def __enter__(self) -> TrainingPhase:
        self._blas = single_thread_blas()
        self._blas.__enter__()
        return self

    def add(self, job: TrainingJob | None) -> None:
        """Start ``job``'s computation (``None``: a learner that does not train this phase)."""
        if job is None:
            return
        future: Future[Any]
        if self.threads == 1 or job.draws_torch_random:
            future = Future()
            try:
                future.set_result(job.compute())
            except BaseException as error:  # raised on leaving, after the others, as from a thread
                future.set_exception(error)
        else:
            future = _executor(self.threads).submit(job.compute)
        self._jobs.append((job, future))

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, traceback: TracebackType | None
    ) -> None:
        try:
            # every computation ends before anything else happens: none may go on changing a learner
            wait([future for _, future in self._jobs])
        finally:
            self._blas.__exit__(None, None, None)
        if kind is not None:
            return  # the error raised inside the block
        results = [future.result() for _, future in self._jobs]  # the first failed computation's error
        for (job, _), result in zip(self._jobs, results, strict=True):
            job.finish(result)
