"""Run the paper's experiments as grids of cells: ``python -m sb3_hrlmg.reproduce EXPERIMENT [EXPERIMENT ...]``.

An experiment is a YAML grid shipped with the package (``sb3_hrlmg/experiments/configs/<name>.yml``, listed
below) or any file of the same layout (see :mod:`sb3_hrlmg.experiments.spec`): groups of settings, one
row of the table each, with one cell per seed.

Every cell (``<group>_s<seed>``) is trained in the package's batch protocol
(:func:`sb3_hrlmg.experiments.protocol.train_cell`) into ``OUT/EXPERIMENT/<cell>/``
(``curve_seed<seed>.jsonl``, ``checkpoint_seed<seed>/``) as one Ray task in its own worker process
(``num_cpus=1``, ``max_calls=1``), at most ``--max-parallel`` at once (``--backend processes``: a local
process pool instead; ``inline``: one cell after another in this process). Re-running the command skips
the finished cells and resumes the stopped ones from their last batch checkpoint. A cell with
``actuator_from`` starts once its source cell has finished, from its final checkpoint's model. A cell of
a group with ``adopt`` is not trained: the finished run of its seed in that folder is checked against
the cell's settings and copied into the cell's folder with ``adopted_seed<seed>.json`` naming its source
(:mod:`sb3_hrlmg.experiments.adoption`); ``--no-adopt`` trains those cells instead. At the end
``OUT/EXPERIMENT/table.md`` and ``table.json`` hold, per group, the mean ± std over seeds of the final
batch's test metrics beside the paper's numbers, and the steps and wall-clock each cell cost;
``curves.png`` draws each group's test success per batch (mean over seeds, their range, each seed).
``--figure-m FIG.png`` also draws the paper's Fig. 4 from the tables, test success against the maze's
size m, one panel per experiment (``fig4_room fig4 --table-only --figure-m FIG.png``).

``ray.init()`` without an address starts a local instance (the default); ``--address auto`` joins the
cluster of this machine, ``--address ray://host:10001`` a remote one (then ``OUT`` must be a folder every
node sees, and every node needs the package installed). ``--dry-run`` lists the cells and their
estimated cost without running anything (:mod:`sb3_hrlmg.experiments.estimate`). See ``docs/reproduce.md``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sb3_hrlmg.experiments.backends import BACKENDS, run_experiment
from sb3_hrlmg.experiments.estimate import dry_run_text
from sb3_hrlmg.experiments.spec import (
    Cell,
    Experiment,
    experiment_names,
    load_experiment,
    with_protocol,
    without_adoption,
)
from sb3_hrlmg.experiments.tables import write_table

#: where the cells go unless ``--out`` says otherwise: ``OUT/EXPERIMENT/<cell>/``
DEFAULT_OUT = Path("results/reproduce")


def run_and_tabulate(
    experiment: Experiment,
    cells: Sequence[Cell],
    root: str | Path,
    *,
    quiet: bool = False,
    table_cells: Sequence[Cell] | None = None,
    **options: Any,
) -> dict[str, str]:
    """Run the cells (:func:`~sb3_hrlmg.experiments.backends.run_experiment`), then write the table
    (:func:`~sb3_hrlmg.experiments.tables.write_table`) and print it with its path, and each failed cell
    on stderr.

    :param experiment: the experiment.
    :param cells: the cells to run, in running order.
    :param root: ``OUT/EXPERIMENT``.
    :param quiet: print only the table's path (and the failures).
    :param table_cells: the cells the table covers (default: ``cells``). The command passes the whole
        grid, so that running a few cells (``--only``) does not shrink the experiment's table to them.
    :param options: ``run_experiment``'s keyword arguments (``backend``, ``max_parallel``, ...).
    :return: the errors of the cells that failed, by name.
    """
    _, failed = run_experiment(experiment, cells, root, verbose=not quiet, **options)
    markdown, data = write_table(experiment, cells if table_cells is None else table_cells, root)
    if not quiet:
        print(markdown.read_text())
    print(f"table: {markdown} ({data})")
    for name, message in failed.items():
        print(f"cell {name} failed: {message}", file=sys.stderr)
    return failed


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    names = experiment_names()
    parser = argparse.ArgumentParser(
        prog="python -m sb3_hrlmg.reproduce",
        description=f"{__doc__}\nThe experiments shipped with the package: {', '.join(names)}.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "experiment",
        nargs="+",
        help=f"an experiment's name ({', '.join(names)}) or a .yml file; several run one after another",
    )
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="cells go to OUT/EXPERIMENT/<cell>/")
    parser.add_argument("--dry-run", action="store_true", help="list the cells and their estimated cost, run nothing")
    parser.add_argument(
        "--table-only",
        action="store_true",
        help="write OUT/EXPERIMENT/table.md and table.json from the cells on disk (finished or not), run nothing",
    )
    parser.add_argument(
        "--figure-m",
        type=Path,
        default=None,
        metavar="FIG",
        help="also draw test success against the maze's size m (the paper's Fig. 4) from the experiments' "
        "tables into FIG, one panel per experiment",
    )
    parser.add_argument(
        "--address", default=None, help="Ray cluster: auto or ray://host:port (default: a local instance)"
    )
    parser.add_argument("--max-parallel", type=int, default=None, help="cells at once (default: the CPUs Ray sees)")
    parser.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray instance (default: all)")
    parser.add_argument("--ray-temp-dir", default=None, help="session folder of the local Ray instance")
    parser.add_argument(
        "--only", nargs="+", default=None, metavar="NAME", help="groups or cells to run (and their sources)"
    )
    parser.add_argument("--max-batches", type=int, default=None, help="override every cell's protocol.max_batches")
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="ray",
        help="ray: Ray tasks (default); processes: a local process pool, one process per cell (no Ray needed); "
        "inline: one cell after another in this process",
    )
    parser.add_argument(
        "--no-adopt", action="store_true", help="train the cells of groups with adopt instead of copying their runs"
    )
    parser.add_argument("--quiet", action="store_true", help="print only the table's path")
    args = parser.parse_args(argv)
    for name in ("max_parallel", "num_cpus", "max_batches"):
        value = getattr(args, name)
        if value is not None and value < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {value}")
    if args.figure_m is not None and args.dry_run:
        parser.error("--figure-m draws the tables: not with --dry-run")
    return args


def run_one(args: argparse.Namespace, name: str) -> tuple[int, Path | None]:
    """The command for one experiment: its exit status and, where written, its ``table.json``."""
    try:
        experiment = load_experiment(name)
        cells = experiment.select(args.only)
    except ValueError as error:
        raise SystemExit(f"error: {error}") from error
    overrides = {} if args.max_batches is None else {"max_batches": args.max_batches}
    cells = with_protocol(cells, **overrides)
    # the table is the whole experiment's: --only chooses what runs, not what the table shows
    table_cells = with_protocol(experiment.cells(), **overrides)
    if args.no_adopt:
        cells, table_cells = without_adoption(cells), without_adoption(table_cells)
    root = args.out / experiment.name
    if args.dry_run:
        parallel = args.max_parallel or args.num_cpus or os.cpu_count() or 1
        print(dry_run_text(experiment, cells, root, parallel), end="")
        return 0, None
    if args.table_only:
        markdown, data = write_table(experiment, table_cells, root)
        print(markdown) if args.quiet else print(markdown.read_text(), end="")
        return 0, data
    failed = run_and_tabulate(
        experiment,
        cells,
        root,
        quiet=args.quiet,
        address=args.address,
        max_parallel=args.max_parallel,
        num_cpus=args.num_cpus,
        ray_temp_dir=args.ray_temp_dir,
        backend=args.backend,
        table_cells=table_cells,
    )
    return (1 if failed else 0), root / "table.json"


def main(argv: Sequence[str] | None = None) -> int:
    """The command; returns the exit status (1 when a cell failed)."""
    args = parse_args(argv)
    statuses, tables = [], []
    for name in args.experiment:
        status, table = run_one(args, name)
        statuses.append(status)
        if table is not None:
            tables.append(table)
    if args.figure_m is not None and tables:
        from sb3_hrlmg.analysis.plotting import plot_success_against_m  # matplotlib: only for the figure

        figure = plot_success_against_m([json.loads(path.read_text()) for path in tables], args.figure_m)
        print(f"figure: {figure}")
    return max(statuses)


if __name__ == "__main__":
    sys.exit(main())
