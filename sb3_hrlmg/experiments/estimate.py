"""What the cells of a run cost, for ``python -m sb3_hrlmg.reproduce --dry-run``.

A new cell's wall-clock is its step bound at the measured speed of its algorithm on its environment,
read from ``speeds.yml`` beside this module (a data file: the table and how it was measured); a stopped
cell's is its remaining steps at the speed of its own last batches.
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from sb3_hrlmg.experiments.checkpoints import has_checkpoint, is_finished
from sb3_hrlmg.experiments.protocol import cell_rows, env_step_limit
from sb3_hrlmg.experiments.spec import Cell, Experiment, cell_folder


@dataclass(frozen=True)
class SpeedTable:
    """The measured training speeds of ``speeds.yml``, primitive steps per wall-clock second of one cell.

    :param default: the speed of an (algorithm, environment id) pair the table does not list.
    :param steps_per_second: (algorithm, environment id) -> speed of one run, counted over all its
        environments.
    :param agent_steps_per_second: (algorithm, environment id) -> ``(agents, speed)`` for learners whose
        ``n_envs`` are agents side by side in numpy: a cell with at least that many agents runs at that speed.
    """

    default: float
    steps_per_second: Mapping[tuple[str, str], float]
    agent_steps_per_second: Mapping[tuple[str, str], tuple[int, float]]


@functools.cache
def measured_speeds() -> SpeedTable:
    """The :class:`SpeedTable` of the package's ``experiments/speeds.yml`` (read once)."""
    import yaml

    data = yaml.safe_load(resources.files("sb3_hrlmg.experiments").joinpath("speeds.yml").read_text())
    return SpeedTable(
        default=float(data["default"]),
        steps_per_second={
            (algo, env_id): float(speed)
            for algo, speeds in data["steps_per_second"].items()
            for env_id, speed in speeds.items()
        },
        agent_steps_per_second={
            (algo, env_id): (int(entry["agents"]), float(entry["steps_per_second"]))
            for algo, entries in data["agent_steps_per_second"].items()
            for env_id, entry in entries.items()
        },
    )


def speed_key(env_id: str, name: str, value: Any) -> str:
    """The ``speeds.yml`` key of ``env_id`` made with the keyword ``name=value``, e.g.
    ``sb3_hrlmg/AntMaze_UMaze-v5[frame_skip=30]``: an entry for settings that change the speed of a step."""
    return f"{env_id}[{name}={json.dumps(value)}]"


def steps_per_second(algo: str, env_id: str, n_envs: int = 1, env_kwargs: Mapping[str, Any] | None = None) -> float:
    """The ``--dry-run`` speed estimate of one cell, primitive steps per second over all its ``n_envs``.

    Environments stepped together (a DummyVecEnv) are taken to run at the one-environment speed of
    :func:`measured_speeds`; agents side by side in numpy at the speed measured with that many agents. An
    entry for one of the cell's ``env_kwargs`` (:func:`speed_key`: the ant maze's ``frame_skip``, which
    sets the physics per step) comes before the environment's own.
    """
    speeds = measured_speeds()
    vectorised = speeds.agent_steps_per_second.get((algo, env_id))
    if vectorised is not None and n_envs >= vectorised[0]:
        return vectorised[1]
    for name, value in sorted((env_kwargs or {}).items()):
        speed = speeds.steps_per_second.get((algo, speed_key(env_id, name, value)))
        if speed is not None:
            return speed
    return speeds.steps_per_second.get((algo, env_id), speeds.default)


@dataclass(frozen=True)
class CellEstimate:
    """What a cell costs at most.

    :param cell: the cell.
    :param step_limit: its episodes' step limit.
    :param train_steps: training steps at most (``protocol.step_bound`` on the cell's ``n_envs``
        environments, counted over all of them).
    :param test_steps: test steps at most (batches x test episodes x step limit).
    :param seconds: a rough wall-clock time of what is left: a new cell's ``train_steps`` over
        :func:`steps_per_second` (an estimate that assumes a cell steps as fast on ``n_envs`` environments
        as on one, counted over all of them, and Q-learning's agents at their measured speed); a stopped
        cell's remaining steps at the speed of its own last batches (:func:`measured_steps_per_second`),
        and a restarting cell's whole ``train_steps`` at that speed.
    :param status: ``new``, ``stopped at batch k``, ``restarts (curve to batch k, no checkpoint)`` (a
        stopped cell's curve without its checkpoint, as on a fresh clone) or ``finished``.
    """

    cell: Cell
    step_limit: int
    train_steps: int
    test_steps: int
    seconds: float
    status: str


#: batches at the end of a stopped cell whose speed estimates the rest of it
RECENT_BATCHES = 3


def measured_steps_per_second(rows: Sequence[Mapping[str, Any]]) -> float | None:
    """A stopped cell's training speed over its last :data:`RECENT_BATCHES` batches, primitive steps per
    wall-clock second, tests included (``None`` without a usable interval).

    Its recent batches, not its mean: episodes shorten as a cell learns, and the per-episode updates then
    cost more per step (on the m = 0 maze 203 steps/s over batches 7-9 against the table's 875).
    """
    if not rows:
        return None
    first = rows[-RECENT_BATCHES - 1] if len(rows) > RECENT_BATCHES else None
    start_steps, start_time = (first["timesteps"], first["wall_time_s"]) if first else (0, 0.0)
    steps, seconds = rows[-1]["timesteps"] - start_steps, rows[-1]["wall_time_s"] - start_time
    return steps / seconds if steps > 0 and seconds > 0 else None


def estimate(cell: Cell, root: str | Path) -> CellEstimate:
    """The :class:`CellEstimate` of a cell (its status read from ``ROOT/<cell name>``)."""
    limit = env_step_limit(cell.env_id, cell.env_kwargs)
    train = cell.protocol.step_bound(limit, cell.n_envs)
    batches = min(cell.protocol.max_batches, math.ceil(train / (cell.protocol.batch_episodes * limit)))
    # max_batches 0: the one test row of the model as built
    test = (batches if cell.protocol.max_batches else 1) * cell.protocol.test_episodes * limit
    rate = steps_per_second(cell.algo, cell.env_id, cell.n_envs, cell.env_kwargs)
    rows = cell_rows(root, cell)
    restarts = bool(rows) and not has_checkpoint(cell_folder(root, cell), cell.seed)
    if is_finished(cell_folder(root, cell), cell.seed, cell.protocol):
        status = "finished"
    elif cell.adopt is not None:  # copied, not trained
        return CellEstimate(cell, limit, 0, 0, 0.0, f"adopt from {cell.adopt}")
    elif restarts:
        # a fresh clone keeps a stopped cell's curve, not its checkpoint: the cell starts again, and its
        # old batches' speed is the best guess of the new run's
        status = f"restarts (curve to batch {len(rows)}, no checkpoint)"
    else:
        status = f"stopped at batch {len(rows)}" if rows else "new"
    measured = None if status == "finished" else measured_steps_per_second(rows)
    if measured is not None:
        remaining = train if restarts else max(0, train - int(rows[-1]["timesteps"]))
        status += f", at {measured:,.0f} steps/s"
        return CellEstimate(cell, limit, train, test, remaining / measured, status)
    # a cell that only tests (max_batches 0) costs its test episodes
    return CellEstimate(cell, limit, train, test, (train or (0 if cell.protocol.max_batches else test)) / rate, status)


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 360 else f"{seconds / 60:.1f} min"


def dry_run_text(experiment: Experiment, cells: Sequence[Cell], root: str | Path, max_parallel: int) -> str:
    """The cells of a run with their estimated cost, as markdown."""
    estimates = [estimate(cell, root) for cell in cells]
    lines = [
        f"# {experiment.name}: {len(cells)} cells (dry run, nothing trained)",
        "",
        experiment.description,
        "",
        "| cell | algorithm | env | env kwargs | seed | envs | batches x episodes (tests) | step limit "
        "| training steps ≤ | test steps ≤ | est. wall-clock | starts from | status |",
        "|---|---|---|---|---:|---:|---|---:|---:|---:|---:|---|---|",
    ]
    for e in estimates:
        p = e.cell.protocol
        budget = f", ≤ {p.max_steps:,} steps" if p.max_steps < 10**9 else ""
        training = f" (training: {json.dumps(dict(e.cell.train_env_kwargs))})" if e.cell.train_env_kwargs else ""
        lines.append(
            f"| {e.cell.name} | {e.cell.algo} | {e.cell.env_id} | {json.dumps(dict(e.cell.env_kwargs))}{training} "
            f"| {e.cell.seed} | {e.cell.n_envs} "
            f"| {p.max_batches} x {p.batch_episodes} ({p.test_episodes}){budget} | {e.step_limit:,} "
            f"| {e.train_steps:,} | {e.test_steps:,} | {_hours(e.seconds)} | {e.cell.actuator_from or '-'} "
            f"| {e.status} |"
        )
    todo = [e for e in estimates if e.status != "finished"]
    total = sum(e.seconds for e in todo)
    lines += [
        "",
        f"To run: {len(todo)} of {len(estimates)} cells, ≤ {sum(e.train_steps for e in todo):,} training steps, "
        f"about {_hours(total)} of one process, about {_hours(total / max(1, min(max_parallel, len(todo) or 1)))} "
        f"with {max_parallel} at once (upper bounds: episodes that succeed end early; a stopped cell's wall-clock "
        "is its remaining steps at the speed of its last batches (a restarting one's, all its steps), a new "
        "cell's uses the rough steps-per-second estimates of sb3_hrlmg/experiments/speeds.yml, which assume "
        "a cell on n_envs environments makes as many steps per second, counted over all of them, as on one, "
        "and Q-learning's n_envs agents their measured speed).",
    ]
    return "\n".join(lines) + "\n"


__all__ = [
    "RECENT_BATCHES",
    "CellEstimate",
    "SpeedTable",
    "dry_run_text",
    "estimate",
    "measured_speeds",
    "measured_steps_per_second",
    "speed_key",
    "steps_per_second",
]
