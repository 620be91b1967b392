"""Train the package's algorithms with the RL Zoo's trainer.

    python -m sb3_hrlmg.train --algo hrlmg --env PointMultiGoal-v0 [-conf FILE] [zoo flags...]

This registers the package's environments and algorithms (``hrlmg``, ``hac``, ``ddpg_her``,
``qlearning``) with ``rl_zoo3``, fills in ``-conf zoo_configs/<algo>.yml`` when it is not given (for
stock ``ddpg`` and ``dqn`` on the package's environments: ``ddpg_her.yml``, the DDPG + HER baseline),
and hands the command line to ``rl_zoo3.train.train()``: every zoo flag works (``-n``, ``--seed``,
``-f``, ``--tensorboard-log``, ``--eval-freq``, ``--save-freq``, ``-params``, ``--env-kwargs``,
``-optimize`` with ``--n-trials``, ``--storage``, ``--sampler``, ...) and the runs land in the zoo's
layout, ``<log folder>/<algo>/<env>_<n>/``. ``--algo`` defaults to ``hrlmg``.

A step budget (``-n``, else the config's ``n_timesteps``) at or below the algorithm's
``learning_starts`` (``-params``, else the config, else the constructor's default) would train
nothing: training warns (:class:`NoTrainingWarning`), and ``-optimize``, whose trials would all score
the untrained policy, refuses to start.
"""

from __future__ import annotations

import argparse
import inspect
import sys
import warnings
from pathlib import Path
from typing import Any

import yaml

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.defaults import environment_defaults
from sb3_hrlmg.zoo import ALGORITHMS, AlgorithmNotAvailableError, default_config, get_algorithm, register_with_zoo

#: the stock SB3 algorithms whose entries for the package's environments are in :data:`BASELINE_CONFIG`
BASELINE_ALGORITHMS = ("ddpg", "dqn")
#: the zoo config of the stock DDPG + HER baseline (``zoo_configs/ddpg_her.yml``, installed with the package)
BASELINE_CONFIG = "ddpg_her"


def _config_entries(config: Path) -> set[str]:
    """The environment ids a zoo config file has entries for."""
    data = yaml.safe_load(config.read_text()) or {}
    return set(data) if isinstance(data, dict) else set()


#: the algorithm used when ``--algo`` is not given (the zoo's own default, ppo, has no config here)
DEFAULT_ALGO = "hrlmg"


class NoTrainingWarning(UserWarning):
    """A zoo run whose step budget ends before the algorithm's ``learning_starts``: it trains nothing."""


def prepare_argv(argv: list[str], default_algo: str = DEFAULT_ALGO) -> list[str]:
    """Register the package with the zoo and complete a training command line.

    :param argv: the arguments after the program name.
    :param default_algo: inserted as ``--algo`` when the command line has none.
    :return: the arguments for ``rl_zoo3.train.train()``, with ``--algo`` and, for the package's
        algorithms, ``-conf`` filled in.
    :raises AlgorithmNotAvailableError: for one of the package's algorithms that cannot be imported.
    :raises FileNotFoundError: when no ``-conf`` is given and the default config is not found.
    :raises ModuleNotFoundError: for ``-optimize`` without pandas.
    :raises ValueError: for ``-optimize`` with ``-n`` at or below ``learning_starts``.
    """
    register_with_zoo()
    from rl_zoo3.utils import StoreDict

    peek = argparse.ArgumentParser(add_help=False)
    peek.add_argument("--algo", default=None)
    peek.add_argument("--env", default=None)
    peek.add_argument("-conf", "--conf-file", default=None)
    peek.add_argument("-optimize", "--optimize-hyperparameters", action="store_true")
    peek.add_argument("-n", "--n-timesteps", type=int, default=-1)
    peek.add_argument("-params", "--hyperparams", type=str, nargs="+", action=StoreDict, default=None)
    peek.add_argument("--env-kwargs", type=str, nargs="+", action=StoreDict, default=None)
    known, _ = peek.parse_known_args(argv)
    if known.optimize_hyperparameters:
        _check_optimize_dependencies()
    argv = list(argv)
    algo = known.algo
    if algo is None:
        algo = default_algo
        argv = ["--algo", algo, *argv]
    if algo not in ALGORITHMS:
        # a stock zoo algorithm (or a typo, which the zoo's parser reports); DDPG and DQN on one of the
        # package's environments take the installed DDPG + HER entries, the same from a wheel as from a checkout
        baseline = default_config(BASELINE_CONFIG) if algo in BASELINE_ALGORITHMS else None
        if known.conf_file is None and baseline is not None and known.env in _config_entries(baseline):
            argv += ["-conf", str(baseline)]
        return argv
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
    else:
        config = Path(known.conf_file)
    if known.env is not None:
        _check_learning_starts(algo, known.env, config, known.n_timesteps, known.hyperparams or {}, known)
    return argv


def _check_learning_starts(
    algo: str, env_id: str, config: Path, n_timesteps: int, params: dict[str, Any], known: argparse.Namespace
) -> None:
    """Warn (training) or refuse (``-optimize``) a step budget at or below ``learning_starts``.

    :param algo: one of the package's algorithms.
    :param env_id: the ``--env`` of the command line.
    :param config: the ``-conf`` file (YAML; other kinds are not read).
    :param n_timesteps: ``-n`` (``<= 0``: the config's ``n_timesteps``).
    :param params: the ``-params`` overrides.
    :param known: the peeked command line (``optimize_hyperparameters``).
    :raises ValueError: for ``-optimize`` with such a budget.
    """
    if config.suffix not in (".yml", ".yaml") or not config.is_file():
        return  # a Python config or a missing file: the zoo reads (or reports) it
    entries = yaml.load(config.read_text(), Loader=yaml.UnsafeLoader) or {}
    entry = entries.get(env_id, entries.get("default")) if isinstance(entries, dict) else None
    if not isinstance(entry, dict):
        return  # no entry: the zoo says so
    budget = n_timesteps if n_timesteps > 0 else int(float(entry.get("n_timesteps", 0)))
    if "learning_starts" in params:
        starts, source = params["learning_starts"], "-params"
    elif "learning_starts" in entry:
        starts, source = entry["learning_starts"], str(config)
    else:
        # the class itself: the zoo adapter's signature is (*args, **kwargs)
        algorithm_class = ALGORITHMS[algo].load()
        default = inspect.signature(algorithm_class).parameters.get("learning_starts")
        if default is None:
            return  # the algorithm has no learning_starts (Q-learning learns from the first step)
        starts = default.default
        if starts is None:  # resolved per environment (sb3_hrlmg.defaults), per goal where it says so
            # the goal count of the command line's --env-kwargs, else the entry's (every shipped entry
            # names one), else 1: the smallest per-goal value, so no warning where none is due
            env_kwargs = {**(entry.get("env_kwargs") or {}), **(getattr(known, "env_kwargs", None) or {})}
            n_goals = int(env_kwargs.get("n_goals", 1))
            starts = environment_defaults(algorithm_class.__name__, env_id, n_goals).get("learning_starts")
        if not isinstance(starts, int | float):
            return
        source = f"the default of {algo}"
    if budget <= 0 or budget > int(starts):
        return
    budget_source = "-n" if n_timesteps > 0 else f"n_timesteps of {config}"
    message = (
        f"{budget_source} = {budget} steps is at or below learning_starts = {int(starts)} ({source}): {algo} "
        f"collects learning_starts steps before it trains, so this run would train nothing. Give -n above "
        f"{int(starts)}, or lower learning_starts with -params learning_starts:<steps>"
    )
    if known.optimize_hyperparameters:
        raise ValueError(f"-optimize refused: {message} (every trial would score the untrained policy)")
    warnings.warn(message, NoTrainingWarning, stacklevel=3)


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
    except (AlgorithmNotAvailableError, FileNotFoundError, ModuleNotFoundError, ValueError) as error:
        sys.exit(f"sb3_hrlmg.train: error: {error}")

    from rl_zoo3.train import train

    # the zoo's trainer reads sys.argv itself
    sys.argv = [sys.argv[0], *args]
    train()


if __name__ == "__main__":
    main()
