"""What the diagnoses share: the model loader, the flags that repeat, and the JSON they write.

Every diagnosis that reads a trained model loads it with :func:`load_hierarchy` (through
:func:`sb3_hrlmg.load`, which reads the class from the file) and takes the same flags for it
(:func:`add_model_arguments`); the environment, episode and output flags repeat the same way.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any, cast

from sb3_hrlmg.hierarchy.algorithm import HierarchicalAlgorithm
from sb3_hrlmg.registry import algorithm_names, entry_of, get_algorithm, load


def json_object(text: str) -> dict[str, Any]:
    """A flag's JSON object (``'{"m": 5}'``) as a dict; argparse reports anything else as a usage error."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        value = None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"expected a JSON object such as '{{\"m\": 5}}', got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 (argparse reports anything else)."""
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def add_model_arguments(
    parser: argparse.ArgumentParser, model_help: str = "a saved HRL-MG or HAC model (.zip)"
) -> None:
    """``--model``, ``--algo`` and ``--load-kwargs``: what :func:`load_hierarchy` takes."""
    parser.add_argument("--model", required=True, help=f"{model_help}, or a checkpoint folder holding model.zip")
    parser.add_argument(
        "--algo",
        choices=algorithm_names(hierarchical=True),
        default=None,
        help="load with this algorithm's class (default: the class that saved the file, read from it)",
    )
    parser.add_argument(
        "--load-kwargs",
        type=json_object,
        default="{}",
        help="JSON dict of settings to override at load, e.g. '{\"null_subgoal_redraws\": 10}'",
    )


def add_env_arguments(
    parser: argparse.ArgumentParser, env: str | None = "AntMultiGoal-v0", n_goals: int | None = 2
) -> None:
    """``--env`` (required where ``env`` is ``None``), ``--n-goals`` (left out where ``n_goals`` is
    ``None``) and ``--env-kwargs``."""
    if env is None:
        parser.add_argument("--env", required=True, help="the environment id")
    else:
        parser.add_argument("--env", default=env, help="the environment id")
    if n_goals is not None:
        parser.add_argument("--n-goals", type=int, default=n_goals, help="goals per episode")
    add_env_kwargs_argument(parser)


def add_env_kwargs_argument(parser: argparse.ArgumentParser, help: str = "") -> None:
    """``--env-kwargs``, a JSON dict of the environment's further keyword arguments."""
    parser.add_argument(
        "--env-kwargs",
        type=json_object,
        default="{}",
        help=help
        or 'JSON dict of the environment\'s keyword arguments, e.g. the maze\'s \'{"m": 5, "layout": "room"}\'',
    )


def add_episode_arguments(
    parser: argparse.ArgumentParser,
    episodes: int,
    seed: int = 30_000,
    episodes_help: str = "deterministic test episodes",
    seed_help: str = "seed of the first episode's reset (then +1 each)",
) -> None:
    """``--episodes`` and ``--seed``."""
    parser.add_argument("--episodes", type=int, default=episodes, help=episodes_help)
    parser.add_argument("--seed", type=int, default=seed, help=seed_help)


def add_json_argument(parser: argparse.ArgumentParser, help: str = "write the results here as JSON") -> None:
    """``--json PATH``."""
    parser.add_argument("--json", default=None, help=help)


def load_hierarchy(path: str | Path, algo: str | None = None, **overrides: Any) -> HierarchicalAlgorithm:
    """A saved goal hierarchy (HRL-MG or HAC), as the class that saved it.

    :param path: the model's ``.zip``, or a checkpoint folder holding ``model.zip``.
    :param algo: a registered algorithm's name to load with (old commands name it); ``None``: the class
        :func:`sb3_hrlmg.load` reads from the file.
    :param overrides: settings to override at load (the class's ``load`` keyword arguments).
    """
    if os.path.isdir(path):
        path = os.path.join(path, "model.zip")
    model = get_algorithm(algo).cls.load(path, **overrides) if algo is not None else load(path, **overrides)
    entry = entry_of(model)
    if entry is None or not entry.hierarchical:
        raise ValueError(
            f"{path} holds a {type(model).__name__} model; the diagnoses read a goal hierarchy "
            f"({', '.join(get_algorithm(name).label for name in algorithm_names(hierarchical=True))})"
        )
    return cast(HierarchicalAlgorithm, model)


def recorded_args(args: argparse.Namespace) -> dict[str, Any]:
    """The parsed flags, as a results file records them beside its numbers."""
    return dict(vars(args))


def write_json(path: str | Path, payload: Any) -> None:
    """Write ``payload`` to ``path`` as indented JSON (its folder created)."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(payload, indent=2) + "\n")
