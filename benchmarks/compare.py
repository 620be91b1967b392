"""Compare learning curves: success against training episodes with the spread over seeds, and a table.

Either reads existing runs (``--runs LABEL=PATH ...``) or trains them first (``--train``). The training is
a thin front of the experiment runner (``python -m sb3_hrlmg.reproduce``, docs/reproduce.md): the
arguments become an experiment with one group per ``--algo`` (``hrlmg``, ``hac``, ...), named after the
algorithm, and one cell per seed, run by :func:`sb3_hrlmg.reproduce.run_experiment`: batches of
``--batch-episodes`` training episodes, each followed by ``--test-episodes`` deterministic test episodes,
in the package's batch protocol (``sb3_hrlmg.protocol.train_cell``; checkpointed after every batch, so a
rerun skips the finished seeds and resumes the stopped ones). ``--out`` is the experiment's folder, in the
runner's layout (its ``OUT/EXPERIMENT``; the experiment is named after the folder):
``OUT/<algo>_s<seed>/curve_seed<seed>.jsonl`` and ``checkpoint_seed<seed>/``, and the runner's
``OUT/table.md`` and ``table.json``. The seeds of an algorithm are then one run of the comparison, with
the algorithm's name as its label (``HRL-MG``, ``HAC``, ``DDPG + HER``; a ``--runs`` label of that name
takes its place). Runs trained before this layout (``OUT/<algo>/curve_seed<k>.jsonl``) are read with
``--runs LABEL=OUT/<algo>``.

A ``--runs`` path is read by what it holds (``--format`` forces one for all), see
:func:`sb3_hrlmg.evaluation.read_curves`; every seed or run under it is one curve of its label:

* ``learning_curve.py`` output: a folder of ``curve_seed<k>.jsonl`` (or one such file);
* RL-Zoo logs: a run folder ``logs/<algo>/<env>_<n>/`` or a folder of them (``logs/<algo>/``, every
  run a seed): the evaluations of ``evaluations.npz`` (``successes``, the zoo's ``--eval-freq``;
  training episodes counted from the monitor files), else the training episodes' ``is_success`` of
  ``*.monitor.csv`` (the configs' ``monitor_kwargs``), 10 episodes per point;
* TensorBoard: an event file or a folder with ``events.out.tfevents.*`` below it (every folder of
  events a seed), the scalar ``--tb-tag`` (default: ``eval/success_rate``, else
  ``rollout/success_rate``) against its step; ``time/episodes`` gives the training episodes.

Zoo and TensorBoard points are evaluations (or windows), not ``learning_curve.py`` batches: the
"batch" columns number them. Where a run does not count training episodes, the x axis becomes
``timesteps``.

Written to ``--out`` as well: ``compare.png`` (mean over seeds, min-max band, seeds faintly),
``results.md`` (per run: final and best success, first batch at or above ``--threshold``; then per
seed) and ``results.json`` (the same numbers).

Examples::

    python benchmarks/compare.py --runs HRL-MG=results/point2 HAC=results/hac_point2 --out results/compare_point2
    python benchmarks/compare.py --runs zoo=logs/hrlmg tb=runs/point2 --x timesteps --out results/compare_logs
    python benchmarks/compare.py --train --algo hrlmg hac --env PointMultiGoal-v0 --n-goals 2 --seeds 0 1 2 \\
        --batch-episodes 50 --test-episodes 50 --max-batches 20 --out results/compare_point2
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import numpy as np

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.evaluation import CURVE_FORMATS, read_curves, read_learning_curves
from sb3_hrlmg.plotting import aggregate_curves, plot_learning_curves
from sb3_hrlmg.protocol import ALGORITHMS
from sb3_hrlmg.reproduce import BACKENDS, Experiment, cell_folder, parse_experiment, run_and_tabulate

ALGOS = ALGORITHMS
Curves = dict[str, list[dict[str, Any]]]


# ------------------------------------------------------------------- training (the runner)
def _json(text: str, option: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise SystemExit(f"{option} is not JSON: {error}") from error


def train_experiment(args: argparse.Namespace) -> Experiment:
    """The ``--train`` runs as a runner experiment named after ``--out``: a group per ``--algo`` (named
    after it), a cell per seed.

    :raises SystemExit: for an ``--env-kwargs`` or ``--hyperparams`` that is not JSON, or a field the
        runner refuses (naming the group and the field).
    """
    hyperparams = _json(args.hyperparams, "--hyperparams")
    env_kwargs = {"n_goals": args.n_goals, **_json(args.env_kwargs, "--env-kwargs")}
    groups = {}
    for algo in args.algo:
        # {"hac": {...}, ...}: per algorithm; otherwise the same arguments for every algorithm
        own = hyperparams.get(algo, {}) if set(hyperparams) <= set(ALGOS) else hyperparams
        groups[algo] = {"algo": algo, "hyperparams": own, "n_envs": args.n_envs}
    data = {
        "description": (
            f"compare.py --train: {', '.join(args.algo)} on {args.env} {json.dumps(env_kwargs)}, seeds "
            f"{list(args.seeds)}, {args.max_batches} batches of {args.batch_episodes} training episodes, "
            f"{args.test_episodes} deterministic test episodes after each."
        ),
        "defaults": {
            "env": args.env,
            "env_kwargs": env_kwargs,
            "seeds": list(args.seeds),
            "protocol": {
                "batch_episodes": args.batch_episodes,
                "test_episodes": args.test_episodes,
                "max_batches": args.max_batches,
                "max_steps": args.max_steps,
            },
        },
        "groups": groups,
    }
    try:
        return parse_experiment(args.out.resolve().name or "compare", data)
    except ValueError as error:
        raise SystemExit(f"error: {error}") from error


def train_runs(args: argparse.Namespace) -> dict[str, list[Path]]:
    """Train the ``--train`` runs through the runner into ``--out`` (the finished seeds skipped, the
    stopped ones resumed); returns each algorithm's label and its cells' folders, where the curves are.

    :raises SystemExit: when a cell failed.
    """
    experiment = train_experiment(args)
    cells = experiment.cells()
    failed = run_and_tabulate(experiment, cells, args.out, backend=args.backend, max_parallel=args.max_parallel)
    if failed:
        raise SystemExit(f"--train: {len(failed)} cell(s) failed: {', '.join(failed)}")
    # the runner's layout: OUT/<group>_s<seed>/curve_seed<seed>.jsonl, one seed per cell folder
    return {
        group.label: [cell_folder(args.out, cell) for cell in cells if cell.group == group.name]
        for group in experiment.groups
    }


def read_cells(folders: list[Path]) -> Curves:
    """The curves of a trained run: every cell folder's ``curve_seed<seed>.jsonl``, by seed label."""
    curves: Curves = {}
    for folder in folders:
        curves.update(read_learning_curves(folder))
    return curves


# ------------------------------------------------------------------- tables
def first_at_or_above(rows: list[dict[str, Any]], threshold: float) -> dict[str, Any] | None:
    return next((row for row in rows if float(row["success_rate"]) >= threshold), None)


def run_statistics(curves: Curves, threshold: float) -> dict[str, Any]:
    """Per run and per seed: final and best success, first batch at or above ``threshold``."""
    seeds = {}
    for seed, rows in curves.items():
        best = max(rows, key=lambda row: float(row["success_rate"]))
        first = first_at_or_above(rows, threshold)
        seeds[seed] = {
            "batches": len(rows),
            "train_episodes": _count(rows[-1].get("train_episodes")),
            "timesteps": int(rows[-1]["timesteps"]),
            "wall_time_s": float(rows[-1].get("wall_time_s", float("nan"))),
            "final_success": float(rows[-1]["success_rate"]),
            "best_success": float(best["success_rate"]),
            "best_batch": int(best["batch"]),
            "first_batch_above": None if first is None else int(first["batch"]),
            "first_episodes_above": None if first is None else _count(first.get("train_episodes")),
        }
    finals = np.array([s["final_success"] for s in seeds.values()])
    by_batch = aggregate_curves(curves, "success_rate", "batch")
    mean_curve = by_batch["mean"]
    crossing = np.flatnonzero(mean_curve >= threshold)
    best_index = int(np.argmax(mean_curve))
    return {
        "n_seeds": len(seeds),
        "batches": int(by_batch["x"][-1]),
        "final_success_mean": float(finals.mean()),
        "final_success_std": float(finals.std()),
        "best_success_mean_curve": float(mean_curve[best_index]),
        "best_batch_mean_curve": int(by_batch["x"][best_index]),
        "best_success_per_seed_mean": float(np.mean([s["best_success"] for s in seeds.values()])),
        "first_batch_above_mean_curve": int(by_batch["x"][crossing[0]]) if len(crossing) else None,
        "seeds": seeds,
    }


def _count(value: Any) -> int | None:
    # zoo and TensorBoard runs may not count training episodes
    return None if value is None else int(value)


def _never(value: Any) -> str:
    return "never" if value is None else f"{value:,}"


def _unknown(value: Any) -> str:
    return "n/a" if value is None else f"{value:,}"


def markdown_table(stats: dict[str, dict[str, Any]], threshold: float) -> str:
    pct = f"{threshold:.0%}"
    lines = [
        f"| run | seeds | batches | final success (mean ± std) | best success, mean curve (batch) "
        f"| mean of per-seed best | first batch ≥ {pct}, mean curve | first batch ≥ {pct}, per seed |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for label, run in stats.items():
        per_seed = ", ".join(
            f"{seed.removeprefix('seed')}: {_never(s['first_batch_above'])}" for seed, s in run["seeds"].items()
        )
        lines.append(
            f"| {label} | {run['n_seeds']} | {run['batches']} "
            f"| {run['final_success_mean']:.2f} ± {run['final_success_std']:.2f} "
            f"| {run['best_success_mean_curve']:.2f} ({run['best_batch_mean_curve']}) "
            f"| {run['best_success_per_seed_mean']:.2f} | {_never(run['first_batch_above_mean_curve'])} | {per_seed} |"
        )
    lines += [
        "",
        f"| run | seed | batches | train episodes | primitive steps | final success | best success (batch) "
        f"| first ≥ {pct}: batch (train episodes) | wall time (s) |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for label, run in stats.items():
        for seed, s in run["seeds"].items():
            first = (
                "never"
                if s["first_batch_above"] is None
                else f"{s['first_batch_above']} ({_unknown(s['first_episodes_above'])})"
            )
            lines.append(
                f"| {label} | {seed.removeprefix('seed')} | {s['batches']} | {_unknown(s['train_episodes'])} "
                f"| {s['timesteps']:,} | {s['final_success']:.2f} | {s['best_success']:.2f} ({s['best_batch']}) "
                f"| {first} | {s['wall_time_s']:.0f} |"
            )
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------- command line
def parse_runs(specs: list[str]) -> dict[str, Path]:
    runs = {}
    for spec in specs:
        label, sep, folder = spec.partition("=")
        if not sep or not label or not folder:
            raise SystemExit(f"--runs takes LABEL=PATH, got {spec!r}")
        runs[label] = Path(folder)
    return runs


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument(
        "--runs",
        nargs="+",
        default=[],
        metavar="LABEL=PATH",
        help="learning_curve.py folders, RL-Zoo logs or TensorBoard logs (see above)",
    )
    parser.add_argument("--format", choices=CURVE_FORMATS, default="auto", help="how to read every --runs path")
    parser.add_argument("--tb-tag", default=None, help="TensorBoard scalar of the success rate")
    parser.add_argument(
        "--train", action="store_true", help="train the --algo runs first, through the runner (OUT/<algo>_s<seed>)"
    )
    parser.add_argument("--algo", nargs="+", choices=sorted(ALGOS), default=["hrlmg"], help="algorithms to train")
    parser.add_argument("--env", default="PointMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of extra environment kwargs")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--batch-episodes", type=int, default=100, help="training episodes per batch")
    parser.add_argument("--test-episodes", type=int, default=50, help="deterministic test episodes per batch")
    parser.add_argument("--max-batches", type=int, default=20)
    parser.add_argument("--max-steps", type=int, default=10**9, help="stop a seed after this many primitive steps")
    parser.add_argument("--hyperparams", default="{}", help='JSON: constructor arguments, or {"hac": {...}, ...}')
    parser.add_argument("--n-envs", type=int, default=1, help="training environments (hrlmg and hac; a DummyVecEnv)")
    parser.add_argument(
        "--backend", choices=BACKENDS, default="processes", help="how the runner trains (default: processes)"
    )
    parser.add_argument("--max-parallel", type=int, default=1, help="seeds trained at once (default 1)")
    parser.add_argument("--threshold", type=float, default=0.9, help="success rate of the first-crossing column")
    parser.add_argument("--band", choices=["minmax", "std"], default="minmax", help="the seed spread drawn")
    parser.add_argument("--x", default="train_episodes", help="curve column on the x axis")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args(argv)
    if not args.runs and not args.train:
        parser.error("give --runs LABEL=PATH ... and/or --train")
    if args.max_parallel < 1:
        parser.error(f"--max-parallel must be >= 1, got {args.max_parallel}")
    return args


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    args.out.mkdir(parents=True, exist_ok=True)
    runs = parse_runs(args.runs)
    # a --runs label wins over the trained run of the same name
    trained = {label: folders for label, folders in train_runs(args).items() if label not in runs} if args.train else {}

    curves: dict[str, Curves] = {}
    for label, folder in runs.items():
        try:
            read = read_curves(folder, args.format, args.tb_tag)
        except (ValueError, OSError) as error:
            raise SystemExit(f"run {label}: {error}") from error
        if not read:
            raise SystemExit(f"run {label}: no success rates in {folder} (read as {args.format})")
        curves[label] = read
    for label, folders in trained.items():
        curves[label] = read_cells(folders)
        if not curves[label]:
            raise SystemExit(f"run {label}: no curve_seed*.jsonl in {', '.join(map(str, folders))}")
    stats = {label: run_statistics(run, args.threshold) for label, run in curves.items()}

    x = args.x
    if any(row.get(x) is None for run in curves.values() for rows in run.values() for row in rows):
        print(f"some runs do not record {x}: plotting against timesteps")
        x = "timesteps"
    figure = plot_learning_curves(curves, args.out / "compare.png", band=args.band, x=x)
    table = markdown_table(stats, args.threshold)
    sources = "\n".join(
        [f"- {label}: `{folder}`" for label, folder in runs.items()]
        + [f"- {label}: " + ", ".join(f"`{folder}`" for folder in folders) for label, folders in trained.items()]
    )
    (args.out / "results.md").write_text(
        f"# Learning curves\n\n![success rate]({figure.name})\n\n"
        f"Deterministic test episodes after every batch of training episodes; mean over seeds, "
        f"{'min-max' if args.band == 'minmax' else 'one standard deviation'} band.\n\n{table}\nRuns:\n\n{sources}\n"
    )
    (args.out / "results.json").write_text(
        json.dumps(
            {
                # a --runs label's path; a trained run's cell folders
                "sources": {
                    **{label: str(folder) for label, folder in runs.items()},
                    **{label: [str(folder) for folder in folders] for label, folders in trained.items()},
                },
                "runs": stats,
            },
            indent=1,
        )
    )
    print(table)
    print(f"plot: {figure}\ntable: {args.out / 'results.md'}")
    return stats


if __name__ == "__main__":
    main()
