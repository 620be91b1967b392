"""A cell's files: its checkpoint folder, written as one unit, its final model, and whether it has finished.

The checkpoint of a seed is one folder, ``OUT/checkpoint_seed<seed>/``, replaced as a whole after every
batch (see :func:`save_checkpoint`): ``model.zip`` (the model, loadable by ``sb3_hrlmg.load`` and the
command lines), ``buffers.pkl`` (its replay buffers; absent for the tabular Q-learning, which has none)
and ``state.json`` (the batch number, the step and episode counters, the wall-clock offset, the buffer
sizes, the planned budget and the curve rows up to that batch). A run killed at any point resumes from
the last complete checkpoint (:func:`recover_checkpoint`), and :func:`load_checkpoint` checks the
model's counters and buffer sizes against its state. A finished run of a hierarchy also keeps
``OUT/final_model_seed<seed>.zip`` (small enough to commit: a fresh clone can start actuator transfer
from it). Checkpoints of the layout before the folders are read through :mod:`sb3_hrlmg.common.compat`.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecEnv

from sb3_hrlmg.common.compat import old_checkpoint_zip
from sb3_hrlmg.experiments.spec import BatchProtocol
from sb3_hrlmg.registry import algorithm_names

#: files of a checkpoint folder; ``state.json`` is written last, so a folder holding it is complete
MODEL_FILE, BUFFERS_FILE, STATE_FILE = "model.zip", "buffers.pkl", "state.json"
#: version of ``state.json``'s layout
STATE_FORMAT = 1

#: called with the name of each point between the writes of a checkpoint (``"model"``, ``"buffers"``,
#: ``"state"``, ``"aside"``, ``"renamed"``, ``"checkpoint_saved"``): the tests raise there to simulate
#: a run killed at that point
fault_hook: Callable[[str], None] | None = None


def _fault(point: str, fault: Callable[[str], None] | None = None) -> None:
    hook = fault if fault is not None else fault_hook
    if hook is not None:
        hook(point)


def checkpoint_dir(out: Path, seed: int) -> Path:
    """The checkpoint folder of a seed: ``OUT/checkpoint_seed<seed>``."""
    return Path(out) / f"checkpoint_seed{seed}"


def _sibling(folder: Path, suffix: str) -> Path:
    return folder.with_name(folder.name + suffix)


def _old_layout(out: str | Path, seed: int) -> bool:
    return old_checkpoint_zip(out, seed).is_file()


def buffer_sizes(model: BaseAlgorithm) -> dict[str, int]:
    """The number of transitions in each of the model's replay buffers, by name."""
    named = getattr(model, "_named_buffers", None)  # the package's hierarchies hold several
    buffers = named() if named is not None else {"replay_buffer": getattr(model, "replay_buffer", None)}
    return {name: int(buffer.size()) for name, buffer in buffers.items() if buffer is not None}


def _fsync(path: Path) -> None:
    # a process killed after os.replace keeps the renamed data; fsync makes it survive a power cut too
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_atomically(path: Path, text: str) -> None:
    temporary = _sibling(path, ".tmp")
    temporary.write_text(text)
    os.replace(temporary, path)


def save_checkpoint(
    model: BaseAlgorithm,
    out: Path,
    seed: int,
    batch: int,
    wall_time_s: float,
    rows: list[dict[str, Any]],
    planned_timesteps: int | None = None,
    protocol: BatchProtocol | None = None,
    fault: Callable[[str], None] | None = None,
) -> Path:
    """Write the model, its replay buffers and the run's state as one unit, ``OUT/checkpoint_seed<seed>/``.

    The folder is written aside as ``checkpoint_seed<seed>.tmp/`` (``state.json`` last), then swapped in
    with renames, each atomic: the old folder to ``checkpoint_seed<seed>.old/``, the new one into place,
    then the old one deleted. Killed at any point, the disk holds one complete checkpoint that
    :func:`recover_checkpoint` finds: before the first rename the old folder is in place (a ``.tmp``
    beside it is discarded); between the renames only ``.old`` (complete) and ``.tmp`` (complete too,
    but ``.old`` is taken, to keep the rule simple) exist; after the second the new folder is in place.

    :param model: the model after ``batch`` batches.
    :param out: the run's output folder.
    :param seed: the seed of the run.
    :param batch: the batches trained so far.
    :param wall_time_s: the run's wall-clock time so far (resumed runs continue from it).
    :param rows: the curve rows of batches ``1 .. batch``, stored so that resuming can rewrite the curve.
    :param planned_timesteps: the run's planned budget (``None``: a run that predates it).
    :param protocol: the protocol the run follows (recorded).
    :param fault: the fault hook (see :func:`train_cell`).
    :return: the checkpoint folder.
    """
    final = checkpoint_dir(out, seed)
    recover_checkpoint(out, seed)  # leftovers of an earlier kill, before they are reused
    temporary, aside = _sibling(final, ".tmp"), _sibling(final, ".old")
    shutil.rmtree(temporary, ignore_errors=True)
    temporary.mkdir(parents=True)
    model.save(temporary / MODEL_FILE)
    _fault("model", fault)
    written = [MODEL_FILE]
    if hasattr(model, "save_replay_buffer"):  # the tabular Q-learning has no buffer
        model.save_replay_buffer(temporary / BUFFERS_FILE)
        written.append(BUFFERS_FILE)
    _fault("buffers", fault)
    state = {
        "format": STATE_FORMAT,
        "seed": seed,
        "batch": batch,
        "num_timesteps": int(model.num_timesteps),
        "episodes": int(model._episode_num),
        "wall_time_s": float(wall_time_s),
        "buffer_sizes": buffer_sizes(model),
        "planned_timesteps": planned_timesteps,
        "protocol": None if protocol is None else asdict(protocol),
        "rows": rows,
    }
    (temporary / STATE_FILE).write_text(json.dumps(state))
    for name in (*written, STATE_FILE):
        _fsync(temporary / name)
    _fsync(temporary)
    _fault("state", fault)
    if final.exists():
        os.replace(final, aside)
        _fault("aside", fault)
    os.replace(temporary, final)
    _fsync(final.parent)
    _fault("renamed", fault)
    shutil.rmtree(aside, ignore_errors=True)
    return final


def recover_checkpoint(out: Path, seed: int) -> Path | None:
    """Put the last complete checkpoint of a seed in place after a kill during :func:`save_checkpoint`.

    :return: the checkpoint folder, or ``None`` when there is none (a ``.tmp`` folder alone is a first
        checkpoint that was never completed, and is discarded).
    """
    final = checkpoint_dir(out, seed)
    temporary, aside = _sibling(final, ".tmp"), _sibling(final, ".old")
    if not final.exists() and (aside / STATE_FILE).exists():
        os.replace(aside, final)  # killed between the two renames: the previous checkpoint is complete
    shutil.rmtree(temporary, ignore_errors=True)
    shutil.rmtree(aside, ignore_errors=True)
    return final if (final / STATE_FILE).exists() else None


def has_checkpoint(out: str | Path, seed: int) -> bool:
    """Whether a seed has a checkpoint a resumed run would continue from, without changing anything on
    disk: a complete ``checkpoint_seed<seed>/`` folder, one set aside by a kill between renames, or the
    old layout's zip (which a resume refuses, naming it).

    A fresh clone keeps a stopped run's curve but not its checkpoint (gitignored): that run starts again.
    """
    return read_state(out, seed) is not None or _old_layout(Path(out), seed)


def find_checkpoint_model(out: Path, seed: int) -> Path:
    """The model file of a seed's last complete checkpoint, without changing anything on disk: the
    folder's ``model.zip``, the one set aside by a kill between renames, or the old layout's zip.

    :raises FileNotFoundError: naming the folder, when there is none.
    """
    final = checkpoint_dir(out, seed)
    for folder in (final, _sibling(final, ".old")):
        if (folder / STATE_FILE).exists():
            return folder / MODEL_FILE
    if _old_layout(out, seed):
        return old_checkpoint_zip(out, seed)
    if final_model_path(out, seed).is_file():
        return final_model_path(out, seed)
    raise FileNotFoundError(
        f"no checkpoint of seed {seed} in {out}: expected {final / MODEL_FILE} (or a finished run's "
        f"{final_model_path(out, seed).name})"
    )


def load_checkpoint(
    folder: Path, algorithm: type[BaseAlgorithm], env: gym.Env | VecEnv
) -> tuple[BaseAlgorithm, dict[str, Any]]:
    """Load a checkpoint folder's model and buffers, and check them against its state.

    :raises RuntimeError: when the model's step or episode counter, or a buffer's size, differs from
        the state's (the files do not belong together).
    """
    state = json.loads((folder / STATE_FILE).read_text())
    if state.get("format") != STATE_FORMAT:
        raise RuntimeError(f"{folder / STATE_FILE}: unknown checkpoint format {state.get('format')!r}")
    model = algorithm.load(folder / MODEL_FILE, env=env)
    if (folder / BUFFERS_FILE).exists():
        model.load_replay_buffer(folder / BUFFERS_FILE)  # type: ignore[attr-defined]
    found = {"num_timesteps": int(model.num_timesteps), "episodes": int(model._episode_num)}
    found.update({f"buffer {name}": size for name, size in buffer_sizes(model).items()})
    expected = {"num_timesteps": int(state["num_timesteps"]), "episodes": int(state["episodes"])}
    expected.update({f"buffer {name}": int(size) for name, size in state["buffer_sizes"].items()})
    rows, batch = state["rows"], int(state["batch"])
    # batch 0: the one row of a run with max_batches 0 (the model tested as built)
    numbering = list(range(1, batch + 1)) if batch else [0]
    if found != expected or [row["batch"] for row in rows] != numbering:
        differences = ", ".join(
            f"{key}: {found.get(key)} loaded, {expected.get(key)} recorded"
            for key in sorted(set(found) | set(expected))
            if found.get(key) != expected.get(key)
        )
        raise RuntimeError(
            f"checkpoint {folder} is inconsistent ({differences or 'its rows do not number 1..batch'}): "
            "its files do not belong together. Delete the folder to start the seed again, or evaluate "
            f"{folder / MODEL_FILE} alone with --evaluate-only"
        )
    return model, state


def read_state(out: str | Path, seed: int) -> dict[str, Any] | None:
    """The ``state.json`` of a seed's last complete checkpoint (without changing anything on disk), or ``None``."""
    final = checkpoint_dir(Path(out), seed)
    for folder in (final, _sibling(final, ".old")):
        if (folder / STATE_FILE).exists():
            state: dict[str, Any] = json.loads((folder / STATE_FILE).read_text())
            return state
    return None


#: the algorithms whose finished runs also save ``final_model_seed<seed>.zip`` (the hierarchies, whose
#: actuators other runs start from: a few MB). Q-learning's tables grow with the maze squared (about
#: 150 MB at m = 19 with 2 goals), too large to keep beside every curve.
FINAL_MODEL_ALGORITHMS = algorithm_names(hierarchical=True)


def final_model_path(out: str | Path, seed: int) -> Path:
    """Where a finished run keeps its final model without buffers: ``OUT/final_model_seed<seed>.zip``."""
    return Path(out) / f"final_model_seed{seed}.zip"


def curve_finished(out: str | Path, seed: int, protocol: BatchProtocol) -> bool:
    """Whether the curve file in ``out`` reaches the end of ``protocol`` (all batches, the step budget, or
    the convergence streak).

    The curve files are what a repository keeps of a run (the checkpoints, with their replay buffers, are
    too large to commit), so a fresh clone knows a run is finished from its curve alone.
    """
    path = Path(out) / f"curve_seed{seed}.jsonl"
    if not path.is_file():
        return False
    rows: list[dict[str, Any]] = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:  # a partial last line: the run was killed while writing it
            break
    if not rows:
        return False
    last = rows[-1]
    return (
        int(last.get("batch", 0)) >= protocol.max_batches
        or int(last.get("timesteps", 0)) >= protocol.max_steps
        or protocol.converged(rows)
    )


def is_finished(out: str | Path, seed: int, protocol: BatchProtocol) -> bool:
    """Whether the run in ``out`` has run ``protocol`` to its end (all batches, the step budget, or the
    convergence streak): by
    its checkpoint or, where there is none (a fresh clone keeps the curves only), by its curve file."""
    state = read_state(out, seed)
    if state is None:
        return curve_finished(out, seed, protocol)
    return (
        int(state["batch"]) >= protocol.max_batches
        or int(state["num_timesteps"]) >= protocol.max_steps
        or protocol.converged(state.get("rows", []))
    )


__all__ = [
    "BUFFERS_FILE",
    "FINAL_MODEL_ALGORITHMS",
    "MODEL_FILE",
    "STATE_FILE",
    "STATE_FORMAT",
    "buffer_sizes",
    "checkpoint_dir",
    "curve_finished",
    "final_model_path",
    "find_checkpoint_model",
    "has_checkpoint",
    "is_finished",
    "load_checkpoint",
    "read_state",
    "recover_checkpoint",
    "save_checkpoint",
]


# ------------------------------------------------------------------------------ one run per folder
def _process_alive(pid: int) -> bool:
    """Whether process ``pid`` runs on this machine (signal 0 checks without sending anything)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # it runs, as another user
    return True


@contextmanager
def seed_lock(out: str | Path, seed: int) -> Iterator[Path]:
    """Hold ``OUT/.lock_seed<seed>`` while a run of ``seed`` writes into ``out``: a second run on the
    same folder and seed (a second ``--resume``, or a runner cell started twice) is refused while the
    first runs on this machine, so that two runs never interleave curve rows and checkpoints. A lock
    left by a run that was killed (its process gone) is taken over.

    :raises RuntimeError: naming the process that holds the folder.
    """
    path = Path(out) / f".lock_seed{seed}"
    owner = {"pid": os.getpid(), "host": socket.gethostname()}
    for _ in range(2):
        try:
            descriptor = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                holder = json.loads(path.read_text() or "{}")
            except (OSError, ValueError):
                holder = {}
            pid, host = holder.get("pid"), holder.get("host")
            if isinstance(pid, int) and host == owner["host"] and pid != owner["pid"] and _process_alive(pid):
                raise RuntimeError(
                    f"{out} is in use: seed {seed} is being trained there by process {pid} (lock {path}). Wait for "
                    "it to end or stop it; two runs on one folder would interleave their curves and checkpoints"
                ) from None
            # a killed run's lock, this process's own left by a crash, or another machine's (a checkout
            # moved or a machine renamed: its process cannot be checked from here)
            path.unlink(missing_ok=True)
            continue
        with os.fdopen(descriptor, "w") as handle:
            json.dump(owner, handle)
        break
    else:
        raise RuntimeError(f"could not take the lock {path}")
    try:
        yield path
    finally:
        path.unlink(missing_ok=True)
