"""Learning curves in the paper's protocol: ``python -m sb3_hrlmg.learning_curve --env ENV --out OUT``.

A command-line front of :func:`sb3_hrlmg.experiments.protocol.train_cell`, which holds the protocol: after
every batch of ``--batch-episodes`` training episodes the model is evaluated deterministically on
``--test-episodes`` episodes of a separate environment; one JSON line per batch is appended to
``OUT/curve_seed<seed>.jsonl`` (success rate, goals reached and their fraction, episode and path length,
``fell_over_rate`` on the Ant, the nearest-first order rates, primitive steps, the planned budget,
wall-clock time, peak memory, and the commit, hyperparameters and arguments of the run), and the run is
checkpointed, so a stopped run resumes with ``--resume`` where it stopped.

The checkpoint of a seed is one folder, ``OUT/checkpoint_seed<seed>/``, replaced as a whole after every
batch (see :mod:`sb3_hrlmg.experiments.checkpoints`): ``model.zip`` (the model, loadable by
``sb3_hrlmg.load``), ``buffers.pkl`` (its replay buffers) and ``state.json`` (the batch number, the step
and episode counters, the wall-clock offset, the buffer sizes, the planned budget and the curve rows up
to that batch). A run killed at any point resumes from the last complete checkpoint: the curve file is
rewritten from the checkpoint's rows, and the model's counters and buffer sizes are checked against its
state. Grids of such runs (several algorithms, environments, seeds) are run by ``python -m
sb3_hrlmg.reproduce`` (docs/reproduce.md).

Example::

    python -m sb3_hrlmg.learning_curve --env PointMultiGoal-v0 --n-goals 2 --seeds 0 1 2 \\
        --max-steps 300000 --batch-episodes 50 --test-episodes 50 --out runs/point2
    python -m sb3_hrlmg.learning_curve --env PointMultiGoal-v0 --n-goals 2 --seeds 0 --out runs/point2 \\
        --evaluate-only 50          # re-evaluate runs/point2/checkpoint_seed0/model.zip
"""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from stable_baselines3.common.monitor import Monitor

from sb3_hrlmg.experiments.checkpoints import find_checkpoint_model
from sb3_hrlmg.experiments.protocol import evaluate, make_env, train_cell
from sb3_hrlmg.experiments.spec import BatchProtocol
from sb3_hrlmg.registry import ALGORITHMS, get_algorithm

#: called with the name of each point between the writes of a checkpoint (see
#: :data:`sb3_hrlmg.experiments.checkpoints.fault_hook`): the tests raise there to simulate a run killed at that point
fault_hook: Callable[[str], None] | None = None


def _fault(point: str) -> None:
    if fault_hook is not None:
        fault_hook(point)


def protocol_of(args: argparse.Namespace) -> BatchProtocol:
    """The batch protocol of the command line."""
    return BatchProtocol(
        batch_episodes=args.batch_episodes,
        test_episodes=args.test_episodes,
        max_batches=args.max_batches,
        max_steps=args.max_steps,
        converged_success=args.converged_success,
        converged_batches=args.converged_batches,
    )


def run_seed(args: argparse.Namespace, seed: int, hyperparams: dict[str, Any]) -> Path:
    """Train one seed in batches with the evaluation after each; returns the curve file."""
    return train_cell(
        args.algo,
        args.env,
        {"n_goals": args.n_goals, **json.loads(args.env_kwargs)},
        hyperparams,
        seed,
        protocol_of(args),
        args.out,
        resume=args.resume,
        tensorboard_log=args.tensorboard_log,
        run_args=vars(args),
        fault=_fault,
        n_envs=args.n_envs,
        train_env_kwargs=json.loads(args.train_env_kwargs),
    )


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_hrlmg.learning_curve",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--algo", choices=list(ALGORITHMS), default="hrlmg")
    parser.add_argument("--env", default="PointMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of extra environment kwargs")
    parser.add_argument(
        "--train-env-kwargs",
        default="{}",
        help="JSON dict of kwargs of the training environments only, e.g. '{\"terminate_on_fall\": true}'",
    )
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--batch-episodes", type=int, default=100, help="training episodes per batch")
    parser.add_argument("--test-episodes", type=int, default=50, help="deterministic test episodes per batch")
    parser.add_argument("--max-batches", type=int, default=20)
    parser.add_argument("--max-steps", type=int, default=10**9, help="stop after this many primitive steps")
    parser.add_argument(
        "--converged-success",
        type=float,
        default=None,
        help="also stop once --converged-batches test batches in a row reach this success rate (default: never)",
    )
    parser.add_argument("--converged-batches", type=int, default=5, help="the streak of --converged-success")
    parser.add_argument(
        "--n-envs", type=int, default=1, help="training environments (a DummyVecEnv of them when more than one)"
    )
    parser.add_argument("--hyperparams", default="{}", help="JSON dict of constructor arguments")
    parser.add_argument("--tensorboard-log", default=None)
    parser.add_argument("--out", required=True)
    parser.add_argument("--resume", action="store_true", help="continue from the checkpoints in --out")
    parser.add_argument(
        "--evaluate-only",
        type=int,
        default=0,
        metavar="N",
        help="only evaluate the checkpoints in --out on N deterministic episodes and print the result",
    )
    parser.add_argument(
        "--load-kwargs",
        default="{}",
        help="JSON dict of attributes to override when --evaluate-only loads, e.g. '{\"reachable_subgoals\": false}'",
    )
    return parser.parse_args(argv)


def main(argv: list[str] | None = None) -> None:
    """The command: train (or with ``--evaluate-only`` evaluate) every seed of ``--seeds`` in turn."""
    args = parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    for seed in args.seeds:
        if args.evaluate_only:
            env = Monitor(make_env(args.algo, args.env, {"n_goals": args.n_goals, **json.loads(args.env_kwargs)}))
            env.reset(seed=20_000 + seed)
            model = get_algorithm(args.algo).cls.load(
                find_checkpoint_model(Path(args.out), seed), env=env, **json.loads(args.load_kwargs)
            )
            print(f"seed {seed}: " + json.dumps(evaluate(model, env, args.evaluate_only)), flush=True)
        else:
            run_seed(args, seed, json.loads(args.hyperparams))


if __name__ == "__main__":
    main()
