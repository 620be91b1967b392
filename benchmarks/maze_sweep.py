"""HRL-MG against tabular Q-learning on the maze for several difficulties m (the paper's Fig. 4 protocol),
as a thin front of the experiment runner (``python -m sb3_hrlmg.reproduce``, ``docs/reproduce.md``).

The sweep builds an experiment from its arguments, one group per (algorithm, m), named ``<algo>_m<m>``,
with one cell per seed, and runs it with :func:`sb3_hrlmg.reproduce.run_experiment`. Every cell trains a
fresh model on ``Maze2DMultiGoal-v0`` with 2 goals in the package's batch protocol
(``sb3_hrlmg.protocol.train_cell``: ``--eval-episodes`` deterministic test episodes after every
``--batch-episodes`` training episodes, a checkpoint after each) until its step budget: ``--steps``
primitive steps for the 49 free cells of m = 0, times (free cells / 49) for larger mazes, so both
algorithms get the same budget per cell (:func:`sb3_hrlmg.reproduce.maze_step_budget`, the rule behind
``fig4.yml``'s budgets). The test episodes after the last batch are a cell's result (the paper: 20
episodes per m, 4 seeds). ``--hyperparams``, ``--n-envs`` and ``--converged-success`` (the protocol's
convergence stop) apply to the HRL-MG groups;
``--qlearning-n-envs K`` trains Q-learning with K agents side by side in numpy (``QLearning(n_agents=K)``,
much faster per step; with large budgets give Q-learning a larger ``--qlearning-batch-episodes``, since K agents
finish episodes K times as fast and the test episodes run through the real environment).

``--out`` is the experiment's folder, in the runner's layout (the ``OUT/EXPERIMENT`` of ``python -m
sb3_hrlmg.reproduce``; the experiment is named after the folder): ``<algo>_m<m>_s<seed>/`` per cell
(``curve_seed<seed>.jsonl``, ``checkpoint_seed<seed>/``), and ``table.md`` and ``table.json`` (per group,
mean ± std over seeds of the final test metrics), printed at the end. A rerun skips the finished cells and
resumes the stopped ones from their last batch. The cells run in local worker processes, one at a time
unless ``--max-parallel`` says more (``--backend``: the runner's)::

    python benchmarks/maze_sweep.py --m 0 1 2 3 --seeds 0 1 --algos hrlmg qlearning \\
        --steps hrlmg=40000 qlearning=400000 --out results/maze_sweep

(Sweeps of the earlier loop, ``OUT/sweep.jsonl`` and ``OUT/sweep.md``, are not read or resumed.)
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.reproduce import BACKENDS, Experiment, dry_run_text, maze_step_budget, parse_experiment, run_and_tabulate

#: the algorithms of the sweep (keys of ``sb3_hrlmg.protocol.ALGORITHMS``)
ALGORITHMS = ("hrlmg", "qlearning")
ENV_ID = "Maze2DMultiGoal-v0"
N_GOALS = 2
#: an upper bound only, as in fig4.yml: the step budget ends every cell
MAX_BATCHES = 100_000


def parse_budgets(items: Sequence[str]) -> dict[str, int]:
    """``ALGO=STEPS`` entries as ``{algo: steps at m = 0}``.

    :raises SystemExit: for an entry of another form, or an algorithm the sweep does not run.
    """
    budgets: dict[str, int] = {}
    for item in items:
        name, _, value = item.partition("=")
        if name not in ALGORITHMS or not value.isdigit() or int(value) < 1:
            raise SystemExit(f"--steps entries are ALGO=STEPS with ALGO in {list(ALGORITHMS)}, got {item!r}")
        budgets[name] = int(value)
    return budgets


def experiment_name(out: Path) -> str:
    """The experiment's name: the output folder's (the runner's ``OUT/EXPERIMENT``)."""
    return out.resolve().name or "maze_sweep"


def sweep_experiment(args: argparse.Namespace) -> Experiment:
    """The sweep as a runner experiment: groups ``<algo>_m<m>`` in the order of ``--m``, then ``--algos``
    (the algorithms compared at one m are neighbours in the table), each with the seeds and its step budget.

    :raises SystemExit: for a ``--steps`` or ``--hyperparams`` that cannot be read.
    :raises ValueError: from :func:`sb3_hrlmg.reproduce.parse_experiment`, naming the group and field.
    """
    budgets = parse_budgets(args.steps)
    missing = [algo for algo in args.algos if algo not in budgets]
    if missing:
        raise SystemExit(f"--steps has no budget for {missing}")
    try:
        hyperparams = json.loads(args.hyperparams)
    except json.JSONDecodeError as error:
        raise SystemExit(f"--hyperparams is not JSON: {error}") from error
    try:
        extra_env_kwargs = json.loads(args.env_kwargs)
    except json.JSONDecodeError as error:
        raise SystemExit(f"--env-kwargs is not JSON: {error}") from error
    if not isinstance(extra_env_kwargs, dict) or {"m", "n_goals"} & set(extra_env_kwargs):
        raise SystemExit(
            f"--env-kwargs must be a JSON dict without m and n_goals (set by the sweep), got {args.env_kwargs}"
        )
    groups: dict[str, dict[str, Any]] = {}
    for m in args.m:
        env_kwargs = {"m": m, "n_goals": N_GOALS, **extra_env_kwargs}
        for algo in args.algos:
            group: dict[str, Any] = {
                "algo": algo,
                "env_kwargs": env_kwargs,
                "protocol": {"max_steps": maze_step_budget(budgets[algo], env_kwargs)},
            }
            if algo == "hrlmg":
                group.update(hyperparams=hyperparams, n_envs=args.n_envs)
                if args.converged_success is not None:
                    group["protocol"]["converged_success"] = args.converged_success
            elif algo == "qlearning":
                group.update(n_envs=args.qlearning_n_envs)
                if args.qlearning_batch_episodes is not None:
                    group["protocol"]["batch_episodes"] = args.qlearning_batch_episodes
            groups[f"{algo}_m{m}"] = group
    steps = ", ".join(f"{algo} {budgets[algo]:,}" for algo in args.algos)
    description = (
        f"Maze sweep (benchmarks/maze_sweep.py): {', '.join(args.algos)} on {ENV_ID} with {N_GOALS} goals for m in "
        f"{list(args.m)}, seeds {list(args.seeds)}, steps per 49 free cells: {steps}; {args.eval_episodes} "
        f"deterministic test episodes after every {args.batch_episodes} training episodes"
        + (
            f"; Q-learning with {args.qlearning_n_envs} agents side by side."
            if "qlearning" in args.algos and args.qlearning_n_envs > 1
            else "."
        )
    )
    data = {
        "description": description,
        "defaults": {
            "env": ENV_ID,
            "seeds": list(args.seeds),
            "protocol": {
                "batch_episodes": args.batch_episodes,
                "test_episodes": args.eval_episodes,
                "max_batches": MAX_BATCHES,
            },
        },
        "groups": groups,
    }
    return parse_experiment(experiment_name(args.out), data)


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--m", type=int, nargs="+", default=[0, 1, 2], help="maze difficulties (n = 11 + 2 m)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--algos", nargs="+", choices=ALGORITHMS, default=list(ALGORITHMS))
    parser.add_argument("--steps", nargs="+", default=["hrlmg=40000", "qlearning=400000"], help="ALGO=STEPS at m = 0")
    parser.add_argument("--eval-episodes", type=int, default=20, help="deterministic test episodes per batch")
    parser.add_argument("--batch-episodes", type=int, default=100, help="training episodes between tests")
    parser.add_argument("--hyperparams", default="{}", help="JSON dict of HRLMG constructor arguments")
    parser.add_argument(
        "--env-kwargs",
        default="{}",
        help='JSON dict of further maze keywords, e.g. \'{"layout": "obstacles", "obstacle_density": 0.2}\'',
    )
    parser.add_argument("--n-envs", type=int, default=1, help="HRL-MG's training environments (a DummyVecEnv)")
    parser.add_argument(
        "--qlearning-n-envs",
        type=int,
        default=1,
        help="Q-learning's agents side by side on the maze's layout in numpy (QLearning's n_agents; default 1: "
        "the environment stepped in Python)",
    )
    parser.add_argument(
        "--qlearning-batch-episodes",
        type=int,
        default=None,
        help="Q-learning's training episodes between tests (default: --batch-episodes; many agents finish "
        "episodes many times as fast)",
    )
    parser.add_argument(
        "--converged-success",
        type=float,
        default=None,
        help="HRL-MG's cells also end once 5 test batches in a row reach this success rate (default: never)",
    )
    parser.add_argument("--out", type=Path, required=True, help="the experiment's folder (cells, table.md)")
    parser.add_argument(
        "--backend", choices=BACKENDS, default="processes", help="how the runner runs the cells (default: processes)"
    )
    parser.add_argument("--max-parallel", type=int, default=1, help="cells at once (default 1)")
    parser.add_argument("--dry-run", action="store_true", help="list the cells and their estimated cost, run nothing")
    parser.add_argument("--quiet", action="store_true", help="print only the table's path")
    args = parser.parse_args(argv)
    for name in ("eval_episodes", "batch_episodes", "max_parallel", "qlearning_n_envs", "qlearning_batch_episodes"):
        least = 0 if name == "eval_episodes" else 1
        if getattr(args, name) is not None and getattr(args, name) < least:
            parser.error(f"--{name.replace('_', '-')} must be >= {least}, got {getattr(args, name)}")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """The sweep; returns the exit status (1 when a cell failed)."""
    args = parse_args(argv)
    try:
        experiment = sweep_experiment(args)
    except ValueError as error:
        raise SystemExit(f"error: {error}") from error
    cells = experiment.cells()
    if args.dry_run:
        print(dry_run_text(experiment, cells, args.out, args.max_parallel), end="")
        return 0
    failed = run_and_tabulate(
        experiment, cells, args.out, quiet=args.quiet, backend=args.backend, max_parallel=args.max_parallel
    )
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
