"""Reading learning curves: one reader per file format, and :func:`read_curves` picking one by what a path holds.

* :func:`read_learning_curves`: the JSON-lines curves of the batch protocol (``curve_seed<k>.jsonl``, as
  ``python -m sb3_hrlmg.learning_curve`` and the experiment runner write them);
* :func:`read_zoo_curves`: the RL Zoo's logs (``evaluations.npz``, ``*.monitor.csv``);
* :func:`read_tensorboard_curves`: TensorBoard event files.

Every reader returns run or seed label -> rows with at least ``batch``, ``timesteps``,
``train_episodes`` (``None`` where the source does not count them) and ``success_rate``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np


def read_learning_curves(source: str | Path) -> dict[str, list[dict[str, Any]]]:
    """The rows of the batch protocol's curves: a folder of ``curve_seed<k>.jsonl`` or one such file.

    :return: seed label (``"seed0"``, ...) -> rows in file order; empty files are left out.
    """
    source = Path(source)
    files: Iterable[Path] = [source] if source.is_file() else sorted(source.glob("curve_seed*.jsonl"))
    curves: dict[str, list[dict[str, Any]]] = {}
    for path in files:
        rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
        if rows:
            curves[path.stem.removeprefix("curve_")] = rows
    return curves


#: TensorBoard tags tried in order when none is given: the evaluation's success rate (SB3's
#: EvalCallback), then the training episodes' (SB3's and the package's rollout logs)
SUCCESS_TAGS = ("eval/success_rate", "rollout/success_rate")
#: curve formats of :func:`read_curves`
CURVE_FORMATS = ("auto", "curve", "zoo", "tensorboard")
#: training episodes per row of a curve read from monitor files alone
MONITOR_WINDOW = 10


def _monitor_value(text: str) -> float | None:
    # the Monitor writes info values as Python prints them: numbers, and booleans as True / False
    if text in ("True", "False"):
        return float(text == "True")
    try:
        return float(text)
    except ValueError:
        return None


def _read_monitor(folder: Path) -> list[dict[str, float]]:
    """The episodes of a folder's ``*.monitor.csv`` files (SB3's Monitor), ordered by end time; the
    values that are not numbers (or booleans) are left out."""
    episodes: list[dict[str, float]] = []
    for path in sorted(folder.glob("*.monitor.csv")):
        lines = path.read_text().splitlines()
        for row in csv.DictReader(line for line in lines if not line.startswith("#")):
            values = {key: _monitor_value(text) for key, text in row.items() if key and text}
            episodes.append({key: value for key, value in values.items() if value is not None})
    episodes.sort(key=lambda episode: episode.get("t", 0.0))
    return episodes


def _zoo_run_curve(folder: Path) -> list[dict[str, Any]]:
    """One zoo run folder: a row per evaluation of ``evaluations.npz`` (with ``successes``), else a row
    per :data:`MONITOR_WINDOW` training episodes of the monitor files (with ``is_success``)."""
    episodes = _read_monitor(folder)
    ends = np.cumsum([episode.get("l", 0.0) for episode in episodes])  # steps at each episode's end
    evaluations = folder / "evaluations.npz"
    if evaluations.is_file():
        with np.load(evaluations) as data:
            if "successes" in data and len(data["successes"]):
                rows = []
                for index, (steps, successes) in enumerate(zip(data["timesteps"], data["successes"], strict=True)):
                    finished = int(np.searchsorted(ends, steps, side="right")) if episodes else None
                    rows.append(
                        {
                            "batch": index + 1,
                            "timesteps": int(steps),
                            "train_episodes": finished,
                            "success_rate": float(np.mean(successes)),
                            "ep_len": float(np.mean(data["ep_lengths"][index])) if "ep_lengths" in data else math.nan,
                        }
                    )
                return rows
    if episodes and "is_success" in episodes[0]:
        rows = []
        for index, start in enumerate(range(0, len(episodes) - MONITOR_WINDOW + 1, MONITOR_WINDOW)):
            window = episodes[start : start + MONITOR_WINDOW]
            rows.append(
                {
                    "batch": index + 1,
                    "timesteps": int(ends[start + MONITOR_WINDOW - 1]),
                    "train_episodes": start + MONITOR_WINDOW,
                    "success_rate": float(np.mean([episode["is_success"] for episode in window])),
                    "ep_len": float(np.mean([episode["l"] for episode in window])),
                    "wall_time_s": float(window[-1].get("t", math.nan)),
                }
            )
        return rows
    return []


def read_zoo_curves(source: str | Path) -> dict[str, list[dict[str, Any]]]:
    """Success curves of RL-Zoo runs: one run folder (``logs/<algo>/<env>_<n>/``) or a folder of them.

    Each run's rows come from its ``evaluations.npz`` when it holds ``successes`` (the zoo's
    evaluations; ``train_episodes`` counted from the monitor files when present), else from the
    training episodes of its ``*.monitor.csv`` files when they log ``is_success`` (the configs'
    ``monitor_kwargs``), :data:`MONITOR_WINDOW` episodes per row.

    :return: run folder name (``"PointMultiGoal-v0_1"``, ...) -> rows with ``batch``, ``timesteps``,
        ``train_episodes``, ``success_rate``; runs without success data are left out.
    """
    source = Path(source)
    folders = [source] if _is_zoo_run(source) else sorted(f for f in source.iterdir() if _is_zoo_run(f))
    curves = {folder.name: _zoo_run_curve(folder) for folder in folders}
    return {name: rows for name, rows in curves.items() if rows}


def _is_zoo_run(folder: Path) -> bool:
    return folder.is_dir() and ((folder / "evaluations.npz").is_file() or any(folder.glob("*.monitor.csv")))


def _event_folders(source: Path) -> list[Path]:
    if source.is_file():
        return [source.parent]
    return sorted({path.parent for path in source.rglob("events.out.tfevents.*")})


def read_tensorboard_curves(source: str | Path, tag: str | None = None) -> dict[str, list[dict[str, Any]]]:
    """Success curves from TensorBoard event files: one event file, or every folder under ``source``
    that holds some (one run, e.g. a seed, per folder).

    :param tag: the scalar tag of the success rate; ``None``: the first of :data:`SUCCESS_TAGS` that a
        run has. ``time/episodes`` at the same step, when logged, gives ``train_episodes``.
    :return: run folder (relative to ``source``) -> rows with ``batch``, ``timesteps``,
        ``train_episodes`` (or ``None``), ``success_rate`` and ``wall_time_s``.
    :raises ValueError: when a run has none of the tags.
    """
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    source = Path(source)
    base = source.parent if source.is_file() else source
    curves: dict[str, list[dict[str, Any]]] = {}
    for folder in _event_folders(source):
        accumulator = EventAccumulator(str(folder), size_guidance={"scalars": 0})
        accumulator.Reload()
        tags = set(accumulator.Tags().get("scalars", []))
        chosen = tag if tag is not None else next((t for t in SUCCESS_TAGS if t in tags), None)
        if chosen is None or chosen not in tags:
            wanted = tag or " or ".join(SUCCESS_TAGS)
            raise ValueError(f"{folder}: no scalar {wanted} (it logs {sorted(tags)}); choose one with --tb-tag")
        events = accumulator.Scalars(chosen)
        episodes = (
            {event.step: int(event.value) for event in accumulator.Scalars("time/episodes")}
            if "time/episodes" in tags
            else {}
        )
        start = events[0].wall_time if events else 0.0
        name = str(folder.relative_to(base)) if folder != base else folder.name
        curves[name] = [
            {
                "batch": index + 1,
                "timesteps": int(event.step),
                "train_episodes": episodes.get(event.step),
                "success_rate": float(event.value),
                "wall_time_s": round(float(event.wall_time - start), 1),
            }
            for index, event in enumerate(events)
        ]
    return {name: rows for name, rows in curves.items() if rows}


def curve_format(source: str | Path) -> str:
    """What a path holds: ``"curve"`` (``curve_seed*.jsonl``), ``"zoo"`` (``evaluations.npz`` or
    ``*.monitor.csv``, in it or in its subfolders) or ``"tensorboard"`` (``events.out.tfevents.*``
    anywhere below it).

    :raises ValueError: when it holds none of them.
    """
    source = Path(source)
    if source.is_file():
        if source.name.startswith("curve_seed") and source.suffix == ".jsonl":
            return "curve"
        if source.name.startswith("events.out.tfevents."):
            return "tensorboard"
    elif source.is_dir():
        if any(source.glob("curve_seed*.jsonl")):
            return "curve"
        if _is_zoo_run(source) or any(_is_zoo_run(folder) for folder in source.iterdir()):
            return "zoo"
        if any(source.rglob("events.out.tfevents.*")):
            return "tensorboard"
    raise ValueError(
        f"{source}: not a learning-curve output (curve_seed*.jsonl), an RL-Zoo run (evaluations.npz, "
        "*.monitor.csv, e.g. logs/<algo>/<env>_<n>/) or TensorBoard events (events.out.tfevents.*)"
    )


def read_curves(source: str | Path, kind: str = "auto", tag: str | None = None) -> dict[str, list[dict[str, Any]]]:
    """The success curves at ``source``, read as ``kind`` (one of :data:`CURVE_FORMATS`; ``"auto"``:
    :func:`curve_format`).

    :param tag: the TensorBoard tag (``kind`` ``"tensorboard"`` only).
    :return: run or seed label -> rows with at least ``batch``, ``timesteps``, ``train_episodes``
        (``None`` where the source does not count them) and ``success_rate``.
    """
    if kind not in CURVE_FORMATS:
        raise ValueError(f"unknown curve format {kind!r}: choose one of {', '.join(CURVE_FORMATS)}")
    kind = curve_format(source) if kind == "auto" else kind
    if kind == "curve":
        return read_learning_curves(source)
    if kind == "zoo":
        return read_zoo_curves(source)
    return read_tensorboard_curves(source, tag)


__all__ = [
    "CURVE_FORMATS",
    "MONITOR_WINDOW",
    "SUCCESS_TAGS",
    "curve_format",
    "read_curves",
    "read_learning_curves",
    "read_tensorboard_curves",
    "read_zoo_curves",
]
