"""Adopting runs made outside the runner: a cell takes a finished run of its settings instead of training it.

A group with ``adopt: FOLDER`` (see :mod:`sb3_hrlmg.experiments.spec`) takes, per seed, the run in
``FOLDER`` (``curve_seed<seed>.jsonl`` and, where it exists, ``final_model_seed<seed>.zip``, as ``python
-m sb3_hrlmg.learning_curve`` or the runner writes them): :func:`adoption_mismatches` checks every
curve row's recorded settings (algorithm, environment and its kwargs, protocol, and every resolved
hyperparameter) against the cell's, and :func:`adopt_cell` copies the run into the cell's folder with
``adopted_seed<seed>.json`` naming its source. From then on the cell folder holds the run: the grid
no longer needs the source folder, and the cell is a finished cell like any other.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from sb3_hrlmg.common.compat import LEGACY_SETTING_VALUES
from sb3_hrlmg.experiments.checkpoints import curve_finished, final_model_path
from sb3_hrlmg.experiments.protocol import (
    cell_result,
    git_commit,
    make_model,
    make_training_env,
    resolved_hyperparameters,
)
from sb3_hrlmg.experiments.spec import BatchProtocol, Cell, CellResult, cell_folder, takes_argument

#: the protocol's fields as ``python -m sb3_hrlmg.learning_curve``'s arguments (and so its rows' run_args) name them
PROTOCOL_ARGUMENTS = (
    "batch_episodes", "test_episodes", "max_batches", "max_steps", "converged_success", "converged_batches",
)  # fmt: skip


#: settings that change a run's speed and none of its numbers (tested bit for bit): a run made with any value
#: is the cell's (the runner sets ``training_threads`` by the cells it trains at once)
SPEED_ONLY_SETTINGS = frozenset({"training_threads"})


def recorded_settings(row: Mapping[str, Any]) -> dict[str, Any]:
    """What a curve row says its run was asked for: algorithm, environment, kwargs, environments and
    protocol, from its ``run_args`` as the runner (a cell's fields) or ``python -m sb3_hrlmg.learning_curve``
    (its command-line arguments, JSON strings for the dicts) records them.

    :raises ValueError: for a row without ``run_args`` of either layout.
    """
    args = row.get("run_args")
    if not isinstance(args, Mapping) or "algo" not in args:
        raise ValueError("the curve row has no run_args naming its algorithm")

    def as_dict(value: Any) -> dict[str, Any]:
        return dict(json.loads(value) if isinstance(value, str) else (value or {}))

    if "protocol" in args:  # the runner's rows: the cell's fields
        recorded = dict(args["protocol"])
        env_id, env_kwargs = args["env_id"], as_dict(args["env_kwargs"])
    else:  # the learning_curve command's rows: its arguments
        recorded = {name: args[name] for name in PROTOCOL_ARGUMENTS if name in args}
        env_id, env_kwargs = args["env"], as_dict(args.get("env_kwargs"))
        if args.get("n_goals") is not None:
            env_kwargs = {"n_goals": args["n_goals"], **env_kwargs}
    return {
        "algo": args["algo"],
        "env": env_id,
        "env_kwargs": env_kwargs,
        "train_env_kwargs": as_dict(args.get("train_env_kwargs")),
        "n_envs": int(args.get("n_envs", 1)),
        # the fields a row predates at their defaults: it ran so
        "protocol": asdict(BatchProtocol(**recorded)),
    }


def cell_hyperparameters(cell: Cell) -> dict[str, Any]:
    """Every resolved constructor argument a new model of ``cell`` gets, as its curve rows would record
    them (:func:`sb3_hrlmg.experiments.protocol.resolved_hyperparameters`): builds the model, trains nothing."""
    training_kwargs = {**cell.env_kwargs, **cell.train_env_kwargs}
    # a learner with n_agents (Q-learning) walks its n_envs agents on one environment's layout
    agents = takes_argument(cell.algo, "n_agents")
    env = make_training_env(cell.algo, cell.env_id, training_kwargs, 1 if agents else cell.n_envs)
    try:
        model = make_model(cell.algo, env, cell.hyperparams, cell.seed, n_envs=cell.n_envs)
        return dict(_json_value(resolved_hyperparameters(model)))
    finally:
        env.close()


def _json_value(value: Any) -> Any:
    """``value`` as a curve row holds it once read back (JSON's types)."""
    return json.loads(json.dumps(value, default=str))


def adoption_mismatches(cell: Cell, rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """Where the run of ``rows`` (a curve file) differs from ``cell``'s settings; empty when it ran them.

    Compared: the algorithm, environment id and kwargs, training-only kwargs, environments, the whole
    protocol, and every hyperparameter that a new model of the cell resolves (defaults included, so a
    run made under other defaults does not pass); checked on every row.
    """
    expected_settings = {
        "algo": cell.algo,
        "env": cell.env_id,
        "env_kwargs": dict(cell.env_kwargs),
        "train_env_kwargs": dict(cell.train_env_kwargs),
        "n_envs": cell.n_envs,
        "protocol": asdict(cell.protocol),
    }
    expected_hyperparams = cell_hyperparameters(cell)
    mismatches: list[str] = []
    for row in rows:
        batch = row.get("batch", "?")
        try:
            settings = recorded_settings(row)
        except (KeyError, TypeError, ValueError) as error:
            return [f"batch {batch}: {error}"]
        for key, value in expected_settings.items():
            if settings[key] != value:
                mismatches.append(f"batch {batch}: {key} is {settings[key]!r}, the cell's {value!r}")
        recorded = row.get("hyperparams") or {}
        for key in sorted(set(expected_hyperparams) | set(recorded)):
            if key in SPEED_ONLY_SETTINGS:
                continue
            # a setting newer than the row: the run had its legacy behaviour (LEGACY_SETTING_VALUES)
            legacy = LEGACY_SETTING_VALUES.get(key, "<not recorded>")
            ours, theirs = expected_hyperparams.get(key, "<absent>"), recorded.get(key, legacy)
            if key not in recorded and key in LEGACY_SETTING_VALUES and ours == _json_value(legacy):
                continue
            if key not in recorded or key not in expected_hyperparams or ours != theirs:
                mismatches.append(f"batch {batch}: hyperparameter {key} is {theirs!r}, the cell's {ours!r}")
        if mismatches:  # the first row that differs says it
            break
    return mismatches


def adopt_cell(cell: Cell, root: str | Path) -> CellResult:
    """Take a finished run made outside the runner as ``cell``: check it, then copy it into the cell's folder.

    The run is ``ADOPT/curve_seed<seed>.jsonl`` (``ADOPT`` is ``cell.adopt``, relative to the working
    directory) with, where it exists, ``ADOPT/final_model_seed<seed>.zip`` (which actuator transfer
    starts from). ``ROOT/<cell>/adopted_seed<seed>.json`` records the source, the commits its rows ran at
    and the commit that adopted it.

    :raises ValueError: when the run is missing or not finished under the cell's protocol, or when its
        recorded settings differ from the cell's (:func:`adoption_mismatches`, listed).
    """
    assert cell.adopt is not None, "adopt_cell needs a cell with adopt"
    source = Path(cell.adopt)
    curve = source / f"curve_seed{cell.seed}.jsonl"
    where = f"cell {cell.name}: adopt {source}"
    if not curve.is_file():
        raise ValueError(
            f"{where}: no {curve.name} there (run from the repository's root, or train the cell: --no-adopt)"
        )
    if not curve_finished(source, cell.seed, cell.protocol):
        raise ValueError(
            f"{where}: {curve} does not reach the protocol's end ({cell.protocol.max_batches} batches); finish that "
            "run, or train the cell: --no-adopt"
        )
    rows = [json.loads(line) for line in curve.read_text().splitlines() if line.strip()]
    mismatches = adoption_mismatches(cell, rows)
    if mismatches:
        shown = "; ".join(mismatches[:8]) + (f"; and {len(mismatches) - 8} more" if len(mismatches) > 8 else "")
        raise ValueError(f"{where}: the run's settings differ from the cell's: {shown}")
    folder = cell_folder(root, cell)
    folder.mkdir(parents=True, exist_ok=True)
    model = final_model_path(source, cell.seed)
    if model.is_file():
        shutil.copyfile(model, final_model_path(folder, cell.seed))
    record = {
        "source": str(source),
        "source_commits": sorted({str(row.get("commit")) for row in rows}),
        "adopted_at_commit": git_commit(),
        "final_model": model.is_file(),
    }
    (folder / f"adopted_seed{cell.seed}.json").write_text(json.dumps(record, indent=1) + "\n")
    # the curve last: a folder with it is a finished cell
    shutil.copyfile(curve, folder / curve.name)
    return cell_result(root, cell)


__all__ = [
    "PROTOCOL_ARGUMENTS",
    "adopt_cell",
    "adoption_mismatches",
    "cell_hyperparameters",
    "recorded_settings",
]
