"""Learning curves side by side at equal steps: each run's mean test metrics per window of primitive steps.

A lever is screened against a baseline before its budget is spent: one test batch of 20 episodes has a
standard error of about 0.1 near 0.5, so single batches at the same step say little, while the mean of the
batches in a window of steps (10 or so) compares runs that stopped at different points. Each run is a
folder of ``curve_seed<k>.jsonl`` (a cell of ``python -m sb3_hrlmg.reproduce``) or one such file; every
seed in a folder is its own row. Per row and window ``[k w, (k + 1) w)`` of ``timesteps`` (the batch
protocol's primitive steps when the test batch ran): the mean of ``--metric`` over the window's test batches,
and their number in brackets; ``-`` where the run had none there. Also each run's last step, and the mean
over all its batches of ``fell_over_rate`` where the curve records falls::

    python -m sb3_hrlmg.diagnose windows results/reproduce/robotics/hrlmg_antmaze_umaze_n1_fs15_s0 \\
        results/reproduce/robotics/hrlmg_antmaze_umaze_n1_fs15_t25_s0 --window 100000 --upto 500000
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sb3_hrlmg.analysis.curves import read_learning_curves
from sb3_hrlmg.diagnose.common import UsageError, add_json_argument, positive_int, recorded_args, write_json


def window_means(
    rows: Sequence[dict[str, Any]], window: int, upto: int, metric: str = "success_rate"
) -> list[tuple[float, int] | None]:
    """The mean of ``metric`` over the rows whose ``timesteps`` fall in each window ``[k window, (k+1) window)``
    below ``upto``, with the rows' count; ``None`` for a window without rows.

    :raises UsageError: for a row without ``metric`` (a curve that does not record it).
    """
    if window < 1 or upto < window:
        raise UsageError(f"window must be >= 1 and upto >= window, got window={window}, upto={upto}")
    n_windows = math.ceil(upto / window)
    sums = [0.0] * n_windows
    counts = [0] * n_windows
    for row in rows:
        if metric not in row:
            raise UsageError(f"a curve row at batch {row.get('batch')} has no {metric!r}; its keys: {sorted(row)}")
        index = int(row["timesteps"]) // window
        if index < n_windows:
            sums[index] += float(row[metric])
            counts[index] += 1
    return [(total / count, count) if count else None for total, count in zip(sums, counts, strict=True)]


def run_report(source: Path, window: int, upto: int, metric: str) -> list[dict[str, Any]]:
    """One entry per seed of the run at ``source``: its window means, last step and mean falls."""
    curves = read_learning_curves(source)
    if not curves:
        raise UsageError(f"{source} holds no curve_seed<k>.jsonl rows")
    entries = []
    for seed_label, rows in curves.items():
        falls = [float(row["fell_over_rate"]) for row in rows if "fell_over_rate" in row]
        entries.append(
            {
                "run": source.name if source.is_dir() else source.parent.name,
                "seed": seed_label,
                "windows": window_means(rows, window, upto, metric),
                "last_batch": int(rows[-1]["batch"]),
                "last_timesteps": int(rows[-1]["timesteps"]),
                "mean_fell_over_rate": sum(falls) / len(falls) if falls else None,
            }
        )
    return entries


def markdown(entries: Sequence[dict[str, Any]], window: int, metric: str) -> str:
    """The entries as one markdown table, a column per window."""
    n_windows = len(entries[0]["windows"])
    spans = [f"{k * window / 1e6:g}-{(k + 1) * window / 1e6:g}M" for k in range(n_windows)]
    lines = [
        f"mean {metric} of the test batches per window of primitive steps (batches in brackets)",
        "",
        "| run | seed | " + " | ".join(spans) + " | last batch (steps) | falls, mean over batches |",
        "|---|---|" + "---:|" * n_windows + "---:|---:|",
    ]
    for entry in entries:
        cells = ["-" if w is None else f"{w[0]:.2f} ({w[1]})" for w in entry["windows"]]
        falls = entry["mean_fell_over_rate"]
        lines.append(
            f"| {entry['run']} | {entry['seed']} | "
            + " | ".join(cells)
            + f" | {entry['last_batch']} ({entry['last_timesteps']:,}) | {'-' if falls is None else f'{falls:.2f}'} |"
        )
    return "\n".join(lines)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("runs", nargs="+", help="cell folders (curve_seed<k>.jsonl) or curve files")
    parser.add_argument("--window", type=positive_int, default=100_000, help="primitive steps per window, >= 1")
    parser.add_argument("--upto", type=positive_int, default=500_000, help="the last window's end, >= --window")
    parser.add_argument("--metric", default="success_rate", help="the curve rows' key to average")
    add_json_argument(parser, "write the table's numbers here")


def run(args: argparse.Namespace) -> None:
    sources = [Path(run) for run in args.runs]
    for source in sources:
        if not source.exists():
            raise UsageError(f"{source} does not exist")
    entries = [entry for source in sources for entry in run_report(source, args.window, args.upto, args.metric)]
    if args.json is not None:
        write_json(args.json, {"args": recorded_args(args), "rows": entries})
    print(markdown(entries, args.window, args.metric))
