"""Train the package's algorithms with the RL Zoo's trainer.

    python -m sb3_hrlmg.train --algo hrlmg --env PointMultiGoal-v0 [-conf FILE] [zoo flags...]

This registers the package's environments and algorithms (``hrlmg``, ``hac``, ``ddpg_her``,
``qlearning``) with ``rl_zoo3``, fills in ``-conf zoo_configs/<algo>.yml`` when it is not given,
and hands the command line to ``rl_zoo3.train.train()``: every zoo flag works (``-n``, ``--seed``,
``-f``, ``--tensorboard-log``, ``--eval-freq``, ``--save-freq``, ``-params``, ``--env-kwargs``,
``-optimize`` with ``--n-trials``, ``--storage``, ``--sampler``, ...) and the runs land in the zoo's
layout, ``<log folder>/<algo>/<env>_<n>/``. ``--algo`` defaults to ``hrlmg``.
"""

from __future__ import annotations

import argparse
import sys

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.zoo import ALGORITHMS, AlgorithmNotAvailableError, default_config, get_algorithm, register_with_zoo

#: the algorithm used when ``--algo`` is not given (the zoo's own default, ppo, has no config here)
DEFAULT_ALGO = "hrlmg"


def prepare_argv(argv: list[str], default_algo: str = DEFAULT_ALGO) -> list[str]:
    """Register the package with the zoo and complete a training command line.

    :param argv: the arguments after the program name.
    :param default_algo: inserted as ``--algo`` when the command line has none.
    :return: the arguments for ``rl_zoo3.train.train()``, with ``--algo`` and, for the package's
        algorithms, ``-conf`` filled in.
    :raises AlgorithmNotAvailableError: for one of the package's algorithms that cannot be imported.
    :raises FileNotFoundError: when no ``-conf`` is given and the default config is not found.
    :raises ModuleNotFoundError: for ``-optimize`` without pandas.
    """
    register_with_zoo()
    peek = argparse.ArgumentParser(add_help=False)
    peek.add_argument("--algo", default=None)
    peek.add_argument("-conf", "--conf-file", default=None)
    peek.add_argument("-optimize", "--optimize-hyperparameters", action="store_true")
    known, _ = peek.parse_known_args(argv)
    if known.optimize_hyperparameters:
        _check_optimize_dependencies()
    argv = list(argv)
    algo = known.algo
    if algo is None:
        algo = default_algo
        argv = ["--algo", algo, *argv]
    if algo not in ALGORITHMS:
        return argv  # a stock zoo algorithm (or a typo, which the zoo's parser reports)
    get_algorithm(algo)
    if known.conf_file is None:
        config = default_config(algo)
        if config is None:
            raise FileNotFoundError(
                f"no zoo config for {algo!r}: zoo_configs/{algo}.yml is neither installed with the package "
                "(sb3_hrlmg.zoo_configs), nor beside it (a source checkout), nor in the current folder; "
                "reinstall the package or pass a config with -conf FILE"
            )
        argv += ["-conf", str(config)]
    return argv


def _check_optimize_dependencies() -> None:
    # rl_zoo3 2.9.2 writes its optimisation report with optuna's trials_dataframe(), which needs
    # pandas, a package rl_zoo3 does not declare: fail before the trials rather than after them
    try:
        import pandas  # noqa: F401
    except ImportError as error:
        raise ModuleNotFoundError(
            "-optimize needs pandas (the zoo writes its report with optuna's trials_dataframe): pip install pandas"
        ) from error


def main(argv: list[str] | None = None) -> None:
    """Run ``rl_zoo3``'s trainer on a completed command line (``sys.argv[1:]`` by default)."""
    try:
        args = prepare_argv(sys.argv[1:] if argv is None else argv)
    except (AlgorithmNotAvailableError, FileNotFoundError, ModuleNotFoundError) as error:
        sys.exit(f"sb3_hrlmg.train: error: {error}")

    from rl_zoo3.train import train

    # the zoo's trainer reads sys.argv itself
    sys.argv = [sys.argv[0], *args]
    train()


if __name__ == "__main__":
    main()
