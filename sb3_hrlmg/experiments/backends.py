"""Where the cells of a grid run: Ray tasks, a local process pool, or one after another in this process.

:func:`run_experiment` runs the cells that are not finished, each after the cell it starts from
(``actuator_from``), at most ``max_parallel`` at once; the cells of a group with ``adopt`` are checked
and copied instead (:mod:`sb3_hrlmg.experiments.adoption`). A worker trains one cell with
:func:`sb3_hrlmg.experiments.protocol.run_cell`.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from pathlib import Path
from typing import Any

from sb3_hrlmg.common.processes import stop_with_parent
from sb3_hrlmg.experiments.adoption import adopt_cell
from sb3_hrlmg.experiments.checkpoints import find_checkpoint_model, is_finished
from sb3_hrlmg.experiments.protocol import cell_result, run_cell
from sb3_hrlmg.experiments.spec import Cell, CellResult, Experiment, cell_folder
from sb3_hrlmg.hierarchy.training_threads import available_cores

#: how the cells run: "ray" (Ray tasks, the default), "processes" (a local process pool, one process per
#: cell, for machines without Ray or where its local instance cannot start) or "inline" (one cell after
#: another in this process: no worker to start, for debugging and for the tests' tiny cells)
BACKENDS = ("ray", "processes", "inline")


def cell_training_threads(workers: int, cores: int) -> int | None:
    """The ``training_threads`` of a hierarchical cell that runs beside ``workers - 1`` others on ``cores``
    cores: its share of them (at least 1), or ``None`` (the algorithm's default) for a cell alone.
    ``run_experiment`` takes ``workers`` as the cells that will train at once: ``--max-parallel`` (or the
    backend's workers), at most the cells to run; a grid's last cell, once the others have ended, keeps
    the share it started with.

    A learner's thread overlaps the others' only on a free core, and where every core is busy the
    threads cost without paying (on the maze 16% more CPU per step: results/README.md, "The learners
    of a phase side by side"); two cells at once on two cores each get one."""
    if workers <= 1:
        return None
    return max(1, cores // workers)


class _RayBackend:
    """Cells as Ray tasks, one worker process each (``num_cpus=1``, ``max_calls=1``)."""

    def __init__(self, address: str | None, num_cpus: int | None, ray_temp_dir: str | None, verbose: bool) -> None:
        import ray

        self.ray = ray
        self.started = False
        if not ray.is_initialized():
            if address is None:
                ray.init(
                    num_cpus=num_cpus,
                    include_dashboard=False,
                    log_to_driver=verbose,
                    logging_level=logging.WARNING,
                    _temp_dir=ray_temp_dir,
                )
            else:
                ray.init(address=address, log_to_driver=verbose, logging_level=logging.WARNING)
            self.started = True
        self.remote = ray.remote(num_cpus=1, max_calls=1)(run_cell)

    def parallel(self) -> int:
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def submit(self, cell: Cell, root: str, source_model: str | None, training_threads: int | None) -> Any:
        # a task holds one of Ray's CPUs, so its learners update one after another
        return self.remote.remote(cell, root, source_model, 1)  # type: ignore[call-arg]

    def wait(self, handles: list[Any]) -> list[Any]:
        ready, _ = self.ray.wait(handles, num_returns=1)
        return list(ready)

    def result(self, handle: Any) -> CellResult:
        result: CellResult = self.ray.get(handle)
        return result

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


class _ProcessBackend:
    """Cells in a local pool of processes (spawned, one process per cell, each ending with the command)."""

    def __init__(self, workers: int) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.workers = workers
        self.pool = ProcessPoolExecutor(
            workers,
            mp_context=multiprocessing.get_context("spawn"),
            max_tasks_per_child=1,
            initializer=stop_with_parent,
            initargs=(os.getpid(),),
        )

    def parallel(self) -> int:
        return self.workers

    def submit(self, cell: Cell, root: str, source_model: str | None, training_threads: int | None) -> Any:
        return self.pool.submit(run_cell, cell, root, source_model, training_threads)

    def wait(self, handles: list[Any]) -> list[Any]:
        from concurrent.futures import FIRST_COMPLETED, wait

        done, _ = wait(handles, return_when=FIRST_COMPLETED)
        return list(done)

    def result(self, handle: Any) -> CellResult:
        result: CellResult = handle.result()
        return result

    def close(self) -> None:
        self.pool.shutdown()

    def terminate(self) -> None:
        """Stop the workers now (the command was stopped): a cell resumes from its last checkpoint.

        Without it a worker outlives a ``SIGTERM`` to the command and goes on training and writing rows.
        """
        # the pool lists its live workers only in a private attribute
        workers = list(getattr(self.pool, "_processes", {}).values())
        for worker in workers:
            worker.terminate()
        for worker in workers:
            worker.join(timeout=10)
        self.pool.shutdown(wait=False, cancel_futures=True)


def _raise_on_sigterm() -> Callable[[], None]:
    """From now on ``SIGTERM`` raises ``SystemExit(143)`` in the main thread (as Ctrl-C raises
    ``KeyboardInterrupt``), so that the pool's workers are stopped on the way out; returns the function
    that puts the previous handler back. Outside the main thread (where no handler can be set) a no-op."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def stop(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, stop)

    def restore() -> None:
        signal.signal(signal.SIGTERM, previous)

    return restore


class _InlineBackend:
    """Cells one after another in this process: ``submit`` trains the cell before it returns."""

    def parallel(self) -> int:
        return 1

    def submit(
        self, cell: Cell, root: str, source_model: str | None, training_threads: int | None
    ) -> Future[CellResult]:
        # a finished future, so that run_experiment's loop treats it as the pool's
        future: Future[CellResult] = Future()
        try:
            future.set_result(run_cell(cell, root, source_model, training_threads))
        except (Exception, SystemExit) as error:  # reported by result(), as a worker's failure is
            future.set_exception(error)
        return future

    def wait(self, handles: list[Any]) -> list[Any]:
        return list(handles)  # all done at submit

    def result(self, handle: Any) -> CellResult:
        result: CellResult = handle.result()
        return result

    def close(self) -> None:
        pass


def run_experiment(
    experiment: Experiment,
    cells: Sequence[Cell],
    root: str | Path,
    *,
    address: str | None = None,
    max_parallel: int | None = None,
    num_cpus: int | None = None,
    ray_temp_dir: str | None = None,
    backend: str = "ray",
    verbose: bool = True,
) -> tuple[list[CellResult], dict[str, str]]:
    """Run the cells that are not finished, each cell after the one it starts from, at most
    ``max_parallel`` at once.

    With the ``ray`` backend Ray is started here unless it already is (``ray.init()``: a local instance
    without ``address``), and shut down at the end when started here.

    :param experiment: the experiment (for messages).
    :param cells: the cells, in running order (:meth:`Experiment.select`).
    :param root: ``OUT/EXPERIMENT``.
    :param address: a Ray cluster (``auto``, ``ray://host:port``); ``None``: a local instance.
    :param max_parallel: cells at once (default: the CPUs Ray sees; the machine's for ``processes``; always 1
        for ``inline``).
    :param num_cpus: the CPUs of a local Ray instance (default: the machine's).
    :param ray_temp_dir: the local Ray instance's session folder (default: Ray's).
    :param backend: one of :data:`BACKENDS`.
    :param verbose: print each cell's progress, and the workers' output.
    :return: the results of the cells run or skipped, and the errors of the cells that failed (by name).
    :raises ValueError: for an unknown backend.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: choose one of {list(BACKENDS)}")
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    results: list[CellResult] = []
    done: set[str] = set()
    pending: list[Cell] = []
    failed: dict[str, str] = {}
    # cells that adopt the run of another cell of this call that is still to run: adopted once it has
    adopting_later: list[Cell] = []

    def adopt(cell: Cell) -> None:  # cheap: a check and a copy, here rather than in a worker
        try:
            results.append(adopt_cell(cell, root))
            done.add(cell.name)
            if verbose:
                print(f"{experiment.name}: {cell.name} adopted from {cell.adopt}", flush=True)
        except ValueError as error:
            failed[cell.name] = str(error)
            if verbose:
                print(f"{experiment.name}: {cell.name} FAILED: {error}", file=sys.stderr, flush=True)

    finished = {cell.name: is_finished(cell_folder(root, cell), cell.seed, cell.protocol) for cell in cells}
    unfinished = {cell_folder(root, cell).resolve() for cell in cells if not finished[cell.name]}
    for cell in cells:
        if finished[cell.name]:
            results.append(cell_result(root, cell, skipped=True))
            done.add(cell.name)
        elif cell.adopt is not None and Path(cell.adopt).resolve() in unfinished:
            adopting_later.append(cell)
        elif cell.adopt is not None:
            adopt(cell)
        else:
            pending.append(cell)
    if verbose:
        print(f"{experiment.name}: {len(cells)} cells, {len(done)} finished, {len(pending)} to run", flush=True)
    if not pending:
        for cell in adopting_later:
            adopt(cell)
        return results, failed
    runner: _RayBackend | _ProcessBackend | _InlineBackend
    if backend == "ray":
        runner = _RayBackend(address, num_cpus, ray_temp_dir, verbose)
    elif backend == "processes":
        runner = _ProcessBackend(max_parallel or num_cpus or os.cpu_count() or 1)
    else:
        runner = _InlineBackend()
    restore_sigterm = _raise_on_sigterm()
    try:
        parallel = 1 if backend == "inline" else max_parallel or runner.parallel()
        # the cells' share of the cores, by how many will train at once (one alone: the algorithm's default)
        training_threads = cell_training_threads(min(parallel, len(pending)), available_cores())
        in_flight: dict[Any, Cell] = {}
        begun: dict[str, float] = {}
        while pending or in_flight:
            for cell in list(pending):
                if len(in_flight) >= parallel:
                    break
                source = cell.actuator_from
                if source is not None and source in failed:
                    pending.remove(cell)
                    failed[cell.name] = f"not run: its source cell {source} failed"
                    continue
                if source is not None and source not in done:
                    continue
                source_model = None
                if source is not None:
                    source_cell = next(c for c in cells if c.name == source)
                    source_model = str(find_checkpoint_model(cell_folder(root, source_cell), source_cell.seed))
                pending.remove(cell)
                # before submit: the inline backend trains the cell within it
                begun[cell.name] = time.time()
                if verbose:
                    print(f"{experiment.name}: started {cell.name}", flush=True)
                in_flight[runner.submit(cell, str(root), source_model, training_threads)] = cell
            if not in_flight:
                for cell in pending:  # sources that never finished
                    failed[cell.name] = f"not run: its source cell {cell.actuator_from} is not finished"
                break
            for handle in runner.wait(list(in_flight)):
                cell = in_flight.pop(handle)
                try:
                    result = runner.result(handle)
                except (Exception, SystemExit) as error:  # a failed cell does not stop the others
                    failed[cell.name] = f"{type(error).__name__}: {error}"
                    if verbose:
                        print(f"{experiment.name}: {cell.name} FAILED: {error}", file=sys.stderr, flush=True)
                    continue
                results.append(result)
                if result.finished:
                    done.add(cell.name)
                if verbose:
                    final = " ".join(f"{k}={v:.3g}" for k, v in result.final.items())
                    print(
                        f"{experiment.name}: {cell.name} done in {time.time() - begun[cell.name]:.0f} s "
                        f"({result.batches} batches, {result.timesteps:,} steps) {final}",
                        flush=True,
                    )
    except BaseException:  # Ctrl-C, SIGTERM, an error here: no worker may go on training
        if isinstance(runner, _ProcessBackend):
            runner.terminate()
        raise
    finally:
        restore_sigterm()
        runner.close()
    for cell in adopting_later:  # their sources have run now (or failed, which the adoption then says)
        adopt(cell)
    return results, failed


__all__ = ["BACKENDS", "cell_training_threads", "run_experiment"]
