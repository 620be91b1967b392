"""Run the paper's experiments as grids of cells on Ray: ``python -m sb3_hrlmg.reproduce EXPERIMENT``.

An experiment is a YAML file shipped with the package (``sb3_hrlmg/experiments/<name>.yml``: ``table3``,
``fig5``, ``fig4``, ``smoke``) or any file of the same layout::

    description: what the experiment is
    defaults:                  # merged into every group (env_kwargs, hyperparams, protocol key by key)
      algo: hrlmg              # hrlmg, hac, ddpg_her or qlearning
      seeds: [0, 1]
      protocol: {batch_episodes: 100, test_episodes: 50, max_batches: 20, max_steps: 1000000000}
    groups:                    # one row of the table each; one cell per seed
      ant_reacher_n2:
        env: AntMultiGoal-v0
        env_kwargs: {n_goals: 2}
        train_env_kwargs: {}   # over env_kwargs for the training environments only (the tests keep
                               # env_kwargs): e.g. {terminate_on_fall: true} on the Ant
        hyperparams: {}        # constructor arguments (the environment's defaults where left out)
        n_envs: 1              # training environments, a DummyVecEnv of them when more (hrlmg and hac);
                               # qlearning: agents side by side in numpy (QLearning's n_agents)
        label: HRL-MG          # the name in the table (default: the algorithm's)
        paper: {success_rate: 0.8, text: "> 80%"}   # the paper's number, shown beside ours
      ant_reacher_n10_from_n2:
        env: AntMultiGoal-v0
        env_kwargs: {n_goals: 10}
        actuator_from: ant_reacher_n2   # start from the same seed's final model of that group
      hrlmg:
        algo: hrlmg
        adopt: results/ant2_steady_grad80   # finished runs of these settings made outside the runner

Every cell (``<group>_s<seed>``) is trained by :func:`sb3_hrlmg.protocol.train_cell` into
``OUT/EXPERIMENT/<cell>/`` (``curve_seed<seed>.jsonl``, ``checkpoint_seed<seed>/``) as one Ray task in its
own worker process (``num_cpus=1``, ``max_calls=1``), at most ``--max-parallel`` at once (``--backend
processes``: a local process pool instead; ``inline``: one cell after another in this process). Re-running the
command skips the finished cells and resumes the stopped ones from their last batch checkpoint. A cell
with ``actuator_from`` starts once its source cell has finished, from its final checkpoint's model. A cell
of a group with ``adopt`` is not trained: the finished run of its seed in that folder (a
``benchmarks/learning_curve.py`` or runner output: ``curve_seed<seed>.jsonl``, ``final_model_seed<seed>.zip``)
is checked against the cell's settings (algorithm, environment and its kwargs, protocol, and every
resolved hyperparameter) and copied into the cell's folder with ``adopted_seed<seed>.json`` naming its
source; ``--no-adopt`` trains those cells instead. At the
end ``OUT/EXPERIMENT/table.md`` and ``table.json`` hold, per group, the mean ± std over seeds of the final
batch's test metrics beside the paper's numbers, and the steps and wall-clock each cell cost;
``curves.png`` draws each group's test success per batch (mean over seeds, their range, each seed).

``ray.init()`` without an address starts a local instance (the default); ``--address auto`` joins the
cluster of this machine, ``--address ray://host:10001`` a remote one (then ``OUT`` must be a folder every
node sees, and every node needs the package installed). ``--dry-run`` lists the cells and their
estimated cost without running anything. See ``docs/reproduce.md``.

``benchmarks/maze_sweep.py`` and ``benchmarks/compare.py --train`` are thin fronts of this runner: they
build an :class:`Experiment` from their arguments and run it with :func:`run_experiment`.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import re
import shutil
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import Future
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_hrlmg
from sb3_hrlmg.evaluation import read_learning_curves
from sb3_hrlmg.hierarchy.settings import LEGACY_SETTING_VALUES
from sb3_hrlmg.protocol import (
    ALGORITHMS,
    BatchProtocol,
    curve_finished,
    env_step_limit,
    final_model_path,
    find_checkpoint_model,
    git_commit,
    has_checkpoint,
    is_finished,
    make_model,
    make_training_env,
    resolved_hyperparameters,
    train_cell,
)

#: the algorithms' names in the tables
ALGORITHM_LABELS = {"hrlmg": "HRL-MG", "hac": "HAC", "ddpg_her": "DDPG + HER", "qlearning": "Q-learning"}
#: the fields of a group (and of ``defaults``)
GROUP_FIELDS = (
    "algo",
    "env",
    "env_kwargs",
    "train_env_kwargs",
    "hyperparams",
    "n_envs",
    "seeds",
    "protocol",
    "actuator_from",
    "adopt",
    "paper",
    "label",
)
#: the algorithms that train on several environments (``n_envs > 1``; see ``sb3_hrlmg.protocol.train_cell``)
VEC_ENV_ALGORITHMS = ("hrlmg", "hac", "qlearning")
#: the top-level fields of an experiment file
EXPERIMENT_FIELDS = ("description", "defaults", "groups")
#: the metrics of the table: the final curve row's test metrics (see ``sb3_hrlmg.evaluation.episode_metrics``)
TABLE_METRICS = (
    "success_rate",
    "goals_reached",
    "goals_fraction",
    "ep_len",
    "path_length",
    "fell_over_rate",
    "nearest_order_rate",
    "nearest_choice_rate",
)

#: Rough training speed, primitive steps per wall-clock second of one run (its test episodes included),
#: by (algorithm, environment id), for ``--dry-run``'s estimates. ESTIMATES, measured on the project's
#: 2-core machine with the protocol's default test share, one run at a time (the README's curves:
#: ``timesteps / wall_time_s`` of results/ant2, hac_ant2, ddpg_her_ant2, point2, hac_point2,
#: ddpg_her_point2, hac_fourrooms1, maze_sweep*); the entries marked "guess" are scaled from a neighbour.
#: Two runs at once on 2 cores run each at about this speed; more runs than cores do not. A cell on
#: ``n_envs`` environments (a DummyVecEnv) is taken to run at the same speed, counted over all of them:
#: on the Ant, 2 and 4 environments ran at 0.97 and 0.92 times the speed of one (results/README.md,
#: "Training on n environments").
STEPS_PER_SECOND: dict[tuple[str, str], float] = {
    ("hrlmg", "AntMultiGoal-v0"): 420.0,
    ("hrlmg", "AntFourRoomsMultiGoal-v0"): 310.0,  # guess: HAC's four-rooms / reacher ratio
    ("hrlmg", "PointMultiGoal-v0"): 360.0,
    ("hrlmg", "PointFourRoomsMultiGoal-v0"): 300.0,  # guess
    # finished Fig. 4 cells with m >= 5 (results/reproduce/fig4*, 8 envs, beside another run): 1,240 to 4,100
    # steps/s (``timesteps / wall_time_s``), median about 2,100; 1,700 is their lower half. m = 0 ran 850-1,500.
    ("hrlmg", "Maze2DMultiGoal-v0"): 1_700.0,
    ("hac", "AntMultiGoal-v0"): 250.0,
    ("hac", "AntFourRoomsMultiGoal-v0"): 186.0,
    ("hac", "PointMultiGoal-v0"): 570.0,
    ("hac", "PointFourRoomsMultiGoal-v0"): 480.0,  # guess
    ("hac", "Maze2DMultiGoal-v0"): 250.0,  # guess
    ("ddpg_her", "AntMultiGoal-v0"): 220.0,
    ("ddpg_her", "AntFourRoomsMultiGoal-v0"): 200.0,  # guess
    ("ddpg_her", "PointMultiGoal-v0"): 78.0,
    ("ddpg_her", "PointFourRoomsMultiGoal-v0"): 78.0,  # guess
    ("qlearning", "Maze2DMultiGoal-v0"): 35_000.0,
}
#: the estimate where the table has no entry
DEFAULT_STEPS_PER_SECOND = 200.0
#: Whole-cell speed of the learners whose ``n_envs`` are agents side by side in numpy rather than
#: environments (Q-learning's ``n_agents``): (algorithm, environment id) -> ``(agents, steps/s)``, a cell
#: with at least that many agents taken to run at that speed. Q-learning, 1024 agents: the calibration
#: cells of results/maze_calibration.md (empty room and obstacles 0.2, m = 5 to 15) made 130,000 to
#: 232,000 steps/s (``timesteps / wall_time_s``, beside other jobs); 150,000 is their lower half. Fewer
#: agents than that keep the one-agent entry of STEPS_PER_SECOND (an estimate on the slow side).
AGENT_STEPS_PER_SECOND: dict[tuple[str, str], tuple[int, float]] = {
    ("qlearning", "Maze2DMultiGoal-v0"): (1024, 150_000.0),
}


def steps_per_second(algo: str, env_id: str, n_envs: int = 1) -> float:
    """The ``--dry-run`` speed estimate of one cell, primitive steps per second over all its ``n_envs``.

    Environments stepped together (a DummyVecEnv) are taken to run at the one-environment speed of
    :data:`STEPS_PER_SECOND`; agents side by side in numpy (:data:`AGENT_STEPS_PER_SECOND`) at the speed
    measured with that many agents.
    """
    vectorised = AGENT_STEPS_PER_SECOND.get((algo, env_id))
    if vectorised is not None and n_envs >= vectorised[0]:
        return vectorised[1]
    return STEPS_PER_SECOND.get((algo, env_id), DEFAULT_STEPS_PER_SECOND)


#: free cells of the smallest maze (m = 0, 11 x 11): the unit of the maze sweep's step budgets
MAZE_BASE_FREE_CELLS = 49

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


# ------------------------------------------------------------------- the grid as data
@dataclass(frozen=True)
class PaperReference:
    """The paper's number for a group.

    :param success_rate: the success rate to compare with (``None``: only text).
    :param text: how the paper states it (``"> 80%"``).
    """

    success_rate: float | None = None
    text: str = ""

    def __str__(self) -> str:
        if self.text:
            return self.text
        return "-" if self.success_rate is None else f"{self.success_rate:.0%}"


@dataclass(frozen=True)
class Cell:
    """One run of an experiment: a group's settings with one seed.

    :param name: ``<group>_s<seed>``, also its folder under ``OUT/EXPERIMENT/``.
    :param group: the group (the table's row).
    :param algo: a key of ``sb3_hrlmg.protocol.ALGORITHMS``.
    :param env_id: the environment id.
    :param env_kwargs: its keyword arguments.
    :param hyperparams: the algorithm's constructor arguments.
    :param seed: the seed.
    :param protocol: the batch protocol.
    :param actuator_from: the cell whose final model's actuator this one starts from (HRL-MG), or ``None``.
    :param n_envs: training environments (a ``DummyVecEnv`` of them when more than one).
    :param train_env_kwargs: keyword arguments of the training environments only, over ``env_kwargs``.
    :param adopt: a folder holding a finished run of this cell's settings and seed, made outside the
        runner, which the cell takes instead of training (:func:`adopt_cell`), or ``None``.
    """

    name: str
    group: str
    algo: str
    env_id: str
    env_kwargs: Mapping[str, Any]
    hyperparams: Mapping[str, Any]
    seed: int
    protocol: BatchProtocol
    actuator_from: str | None = None
    n_envs: int = 1
    train_env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    adopt: str | None = None


@dataclass(frozen=True)
class CellGroup:
    """A row of an experiment's table: settings shared by one cell per seed.

    :param name: the group's name (a folder-safe word).
    :param algo: the algorithm.
    :param env_id: the environment id.
    :param env_kwargs: its keyword arguments.
    :param hyperparams: constructor arguments.
    :param seeds: one cell per seed.
    :param protocol: the batch protocol.
    :param actuator_from: a group whose cells (same seed) this group's cells start from, or ``None``.
    :param paper: the paper's number, if it has one.
    :param label: the name in the table.
    :param n_envs: training environments of every cell.
    :param train_env_kwargs: keyword arguments of the training environments only, over ``env_kwargs``.
    :param adopt: a folder of finished runs of this group's settings (one per seed) that its cells take
        instead of training, or ``None``.
    """

    name: str
    algo: str
    env_id: str
    env_kwargs: Mapping[str, Any]
    hyperparams: Mapping[str, Any]
    seeds: tuple[int, ...]
    protocol: BatchProtocol
    actuator_from: str | None = None
    paper: PaperReference | None = None
    label: str = ""
    n_envs: int = 1
    train_env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    adopt: str | None = None

    def cell_name(self, seed: int) -> str:
        return f"{self.name}_s{seed}"

    def cells(self) -> list[Cell]:
        return [
            Cell(
                name=self.cell_name(seed),
                group=self.name,
                algo=self.algo,
                env_id=self.env_id,
                env_kwargs=self.env_kwargs,
                hyperparams=self.hyperparams,
                seed=seed,
                protocol=self.protocol,
                actuator_from=None if self.actuator_from is None else f"{self.actuator_from}_s{seed}",
                n_envs=self.n_envs,
                train_env_kwargs=self.train_env_kwargs,
                adopt=self.adopt,
            )
            for seed in self.seeds
        ]


@dataclass(frozen=True)
class Experiment:
    """A named grid of cell groups.

    :param name: the experiment's name (``OUT/<name>/``).
    :param description: what it reproduces.
    :param groups: its groups, in the table's order.
    """

    name: str
    description: str
    groups: tuple[CellGroup, ...]

    def group(self, name: str) -> CellGroup:
        for group in self.groups:
            if group.name == name:
                return group
        raise KeyError(f"experiment {self.name} has no group {name!r}; its groups: {[g.name for g in self.groups]}")

    def cells(self) -> list[Cell]:
        """Every cell, each after the cell it starts from."""
        return order_cells([cell for group in self.groups for cell in group.cells()])

    def select(self, names: Sequence[str] | None) -> list[Cell]:
        """The cells named (by cell or group name) and the cells they start from, in running order.

        :raises ValueError: for a name that is neither, listing the groups.
        """
        cells = self.cells()
        if not names:
            return cells
        by_name = {cell.name: cell for cell in cells}
        chosen: set[str] = set()
        for name in names:
            matched = [cell.name for cell in cells if name in (cell.name, cell.group)]
            if not matched:
                raise ValueError(
                    f"--only {name!r}: not a group or cell of {self.name}; its groups: {[g.name for g in self.groups]} "
                    "(cells are <group>_s<seed>)"
                )
            chosen.update(matched)
        for name in list(chosen):
            source = by_name[name].actuator_from
            while source is not None:
                chosen.add(source)
                source = by_name[source].actuator_from
        return [cell for cell in cells if cell.name in chosen]


def order_cells(cells: Iterable[Cell]) -> list[Cell]:
    """The cells in an order where every cell comes after the one it starts from (otherwise kept).

    :raises ValueError: for a source that is not among the cells, or a cycle.
    """
    remaining = list(cells)
    names = {cell.name for cell in remaining}
    for cell in remaining:
        if cell.actuator_from is not None and cell.actuator_from not in names:
            raise ValueError(f"cell {cell.name}: actuator_from {cell.actuator_from} is not a cell of the grid")
    ordered: list[Cell] = []
    placed: set[str] = set()
    while remaining:
        ready = [cell for cell in remaining if cell.actuator_from is None or cell.actuator_from in placed]
        if not ready:
            raise ValueError(f"actuator_from forms a cycle among {[cell.name for cell in remaining]}")
        for cell in ready:
            ordered.append(cell)
            placed.add(cell.name)
        remaining = [cell for cell in remaining if cell.name not in placed]
    return ordered


def experiment_names() -> list[str]:
    """The experiments shipped with the package."""
    folder = resources.files("sb3_hrlmg.experiments")
    return sorted(entry.name.removesuffix(".yml") for entry in folder.iterdir() if entry.name.endswith(".yml"))


def load_experiment(name_or_path: str | Path) -> Experiment:
    """An experiment by name (``sb3_hrlmg/experiments/<name>.yml``) or from a YAML file of that layout.

    :raises ValueError: for an unknown name (listing the known ones) or a bad field (naming it).
    """
    import yaml

    path = Path(name_or_path)
    if path.suffix in (".yml", ".yaml") and path.is_file():
        text, name = path.read_text(), path.stem
    else:
        known = experiment_names()
        if str(name_or_path) not in known:
            raise ValueError(f"unknown experiment {str(name_or_path)!r}: choose one of {known}, or give a .yml file")
        name = str(name_or_path)
        text = resources.files("sb3_hrlmg.experiments").joinpath(f"{name}.yml").read_text()
    data = yaml.safe_load(text)
    return parse_experiment(name, data)


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ValueError(f"{where} must be a mapping, got {value!r}")
    return dict(value)


def parse_experiment(name: str, data: Any) -> Experiment:
    """An :class:`Experiment` from a YAML file's data (see the module's docstring for the layout).

    :raises ValueError: naming the experiment, the group and the field that is wrong.
    """
    data = _mapping(data, f"experiment {name}")
    unknown = sorted(set(data) - set(EXPERIMENT_FIELDS))
    if unknown:
        raise ValueError(f"experiment {name}: unknown field(s) {unknown}; an experiment has {list(EXPERIMENT_FIELDS)}")
    defaults = _mapping(data.get("defaults"), f"experiment {name}: defaults")
    groups_data = _mapping(data.get("groups"), f"experiment {name}: groups")
    if not groups_data:
        raise ValueError(f"experiment {name}: no groups (give groups: {{<name>: {{env: ..., ...}}}})")
    for where, values in [("defaults", defaults), *((f"group {g}", _mapping(v, g)) for g, v in groups_data.items())]:
        unknown = sorted(set(values) - set(GROUP_FIELDS))
        if unknown:
            raise ValueError(
                f"experiment {name}, {where}: unknown field(s) {unknown}; a group has {list(GROUP_FIELDS)}"
            )
    groups = []
    registered = set(gym.registry)
    for group_name, raw in groups_data.items():
        where = f"experiment {name}, group {group_name}"
        if not isinstance(group_name, str) or not _NAME.match(group_name):
            raise ValueError(f"{where}: a group name is a word of letters, digits, '_', '.' or '-'")
        own = _mapping(raw, where)
        values = {**defaults, **own}
        for key in ("env_kwargs", "train_env_kwargs", "hyperparams", "protocol"):
            values[key] = {
                **_mapping(defaults.get(key), f"{where}: {key}"),
                **_mapping(own.get(key), f"{where}: {key}"),
            }
        algo = values.get("algo")
        if algo not in ALGORITHMS:
            raise ValueError(f"{where}: field algo is {algo!r}; choose one of {sorted(ALGORITHMS)}")
        env_id = values.get("env")
        if env_id not in registered:
            ours = sorted(sb3_hrlmg.ENV_ENTRY_POINTS)
            raise ValueError(
                f"{where}: field env is {env_id!r}, not a registered environment id (the package's: {ours})"
            )
        seeds = values.get("seeds")
        if (
            not isinstance(seeds, list)
            or not seeds
            or any(isinstance(s, bool) or not isinstance(s, int) for s in seeds)
            or len(set(seeds)) != len(seeds)
        ):
            raise ValueError(f"{where}: field seeds must be a non-empty list of distinct integers, got {seeds!r}")
        try:
            protocol = BatchProtocol.from_mapping(values["protocol"], f"{where}: field protocol")
        except (TypeError, ValueError) as error:
            raise ValueError(f"{where}: field protocol: {error}") from error
        paper_data = values.get("paper")
        paper = None
        if paper_data is not None:
            paper_values = _mapping(paper_data, f"{where}: field paper")
            extra = sorted(set(paper_values) - {"success_rate", "text"})
            rate = paper_values.get("success_rate")
            if extra or not (rate is None or isinstance(rate, int | float)):
                raise ValueError(f"{where}: field paper takes success_rate (a number) and text, got {paper_data!r}")
            paper = PaperReference(None if rate is None else float(rate), str(paper_values.get("text", "")))
        n_envs = values.get("n_envs", 1)
        if isinstance(n_envs, bool) or not isinstance(n_envs, int) or n_envs < 1:
            raise ValueError(f"{where}: field n_envs must be an integer >= 1, got {n_envs!r}")
        if n_envs > 1 and algo not in VEC_ENV_ALGORITHMS:
            raise ValueError(
                f"{where}: field n_envs is {n_envs}, but algo {algo!r} trains on one environment here; "
                f"n_envs > 1 needs algo {' or '.join(VEC_ENV_ALGORITHMS)}"
            )
        source = values.get("actuator_from")
        if source is not None:
            if algo != "hrlmg":
                raise ValueError(f"{where}: field actuator_from needs algo hrlmg, got {algo!r}")
            if source not in groups_data or source == group_name:
                raise ValueError(
                    f"{where}: field actuator_from is {source!r}; name another group of {name}: {list(groups_data)}"
                )
        adopt = values.get("adopt")
        if adopt is not None:
            if not isinstance(adopt, str) or not adopt:
                raise ValueError(f"{where}: field adopt must be a folder (a string), got {adopt!r}")
            if source is not None:
                raise ValueError(
                    f"{where}: fields adopt and actuator_from exclude each other (an adopted run was trained "
                    "from scratch elsewhere)"
                )
        groups.append(
            CellGroup(
                name=group_name,
                algo=str(algo),
                env_id=str(env_id),
                env_kwargs=values["env_kwargs"],
                hyperparams=values["hyperparams"],
                seeds=tuple(int(s) for s in seeds),
                protocol=protocol,
                actuator_from=source,
                paper=paper,
                label=str(values.get("label") or ALGORITHM_LABELS[str(algo)]),
                n_envs=n_envs,
                train_env_kwargs=values["train_env_kwargs"],
                adopt=adopt,
            )
        )
    by_name = {group.name: group for group in groups}
    for group in groups:
        if group.actuator_from is not None:
            missing = sorted(set(group.seeds) - set(by_name[group.actuator_from].seeds))
            if missing:
                raise ValueError(
                    f"experiment {name}, group {group.name}: field actuator_from {group.actuator_from} has no "
                    f"seed(s) {missing}; give both groups the same seeds"
                )
    experiment = Experiment(name, str(data.get("description", "")).strip(), tuple(groups))
    experiment.cells()  # checks for cycles
    return experiment


def with_protocol(cells: Sequence[Cell], **changes: int) -> list[Cell]:
    """The cells with protocol fields replaced (``max_batches=...``: the command line's overrides)."""
    if not changes:
        return list(cells)
    return [replace(cell, protocol=replace(cell.protocol, **changes)) for cell in cells]


def without_adoption(cells: Sequence[Cell]) -> list[Cell]:
    """The cells with ``adopt`` cleared: trained like any other (the command line's ``--no-adopt``)."""
    return [replace(cell, adopt=None) for cell in cells]


def maze_step_budget(steps_at_m0: int, env_kwargs: Mapping[str, Any]) -> int:
    """The maze sweep's step budget (``benchmarks/maze_sweep.py``; the ``max_steps`` of ``fig4.yml``):
    ``steps_at_m0`` primitive steps for the :data:`MAZE_BASE_FREE_CELLS` free cells of the m = 0 maze,
    grown with the free cells of ``Maze2DMultiGoal-v0`` built with ``env_kwargs``, so that every maze
    gets the same budget per free cell.

    :param steps_at_m0: the budget at m = 0.
    :param env_kwargs: the maze's keyword arguments (``m``, ``n_goals``, ...).
    :return: ``int(steps_at_m0 * free cells / 49)``.
    """
    env = gym.make("Maze2DMultiGoal-v0", **env_kwargs)
    try:
        free = len(env.unwrapped.free_cells())  # type: ignore[attr-defined]
    finally:
        env.close()
    return int(steps_at_m0 * free / MAZE_BASE_FREE_CELLS)


# ------------------------------------------------------------------- running one cell
@dataclass
class CellResult:
    """Where a cell stands after a run.

    :param name: the cell.
    :param group: its group.
    :param seed: its seed.
    :param folder: its output folder.
    :param finished: whether it has run its protocol to the end.
    :param skipped: whether this run found it finished and trained nothing.
    :param batches: batches in its curve.
    :param timesteps: primitive training steps.
    :param wall_time_s: its wall-clock time (over all the runs that resumed it).
    :param final: the last curve row's test metrics (:data:`TABLE_METRICS` where present).
    """

    name: str
    group: str
    seed: int
    folder: str
    finished: bool
    skipped: bool = False
    batches: int = 0
    timesteps: int = 0
    wall_time_s: float = 0.0
    final: dict[str, float] = field(default_factory=dict)


def cell_folder(root: str | Path, cell: Cell) -> Path:
    """The output folder of a cell: ``ROOT/<cell name>`` (``ROOT`` is ``OUT/EXPERIMENT``)."""
    return Path(root) / cell.name


def cell_rows(root: str | Path, cell: Cell) -> list[dict[str, Any]]:
    """The curve rows a cell has written so far."""
    return read_learning_curves(cell_folder(root, cell)).get(f"seed{cell.seed}", [])


def cell_result(root: str | Path, cell: Cell, skipped: bool = False) -> CellResult:
    """The :class:`CellResult` of a cell, from its folder."""
    rows = cell_rows(root, cell)
    last = rows[-1] if rows else {}
    return CellResult(
        name=cell.name,
        group=cell.group,
        seed=cell.seed,
        folder=str(cell_folder(root, cell)),
        finished=is_finished(cell_folder(root, cell), cell.seed, cell.protocol),
        skipped=skipped,
        batches=len(rows),
        timesteps=int(last.get("timesteps", 0)),
        wall_time_s=float(last.get("wall_time_s", 0.0)),
        final={key: float(last[key]) for key in TABLE_METRICS if last.get(key) is not None},
    )


# ------------------------------------------------------------------- adopting runs made elsewhere
#: the protocol's fields as benchmarks/learning_curve.py's arguments (and so its rows' run_args) name them
PROTOCOL_ARGUMENTS = (
    "batch_episodes", "test_episodes", "max_batches", "max_steps", "converged_success", "converged_batches",
)  # fmt: skip


def recorded_settings(row: Mapping[str, Any]) -> dict[str, Any]:
    """What a curve row says its run was asked for: algorithm, environment, kwargs, environments and
    protocol, from its ``run_args`` as the runner (a cell's fields) or ``benchmarks/learning_curve.py``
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
    else:  # learning_curve.py's rows: its arguments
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
    them (:func:`sb3_hrlmg.protocol.resolved_hyperparameters`): builds the model, trains nothing."""
    training_kwargs = {**cell.env_kwargs, **cell.train_env_kwargs}
    env = make_training_env(cell.algo, cell.env_id, training_kwargs, 1 if cell.algo == "qlearning" else cell.n_envs)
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


def run_cell(cell: Cell, root: str, source_model: str | None = None) -> CellResult:
    """Train a cell into ``ROOT/<cell name>``, resuming its checkpoint; a finished cell is left as it is.

    :param cell: the cell.
    :param root: the experiment's folder, ``OUT/EXPERIMENT``.
    :param source_model: the model whose actuator a cell with ``actuator_from`` starts from.
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    folder = cell_folder(root, cell)
    if is_finished(folder, cell.seed, cell.protocol):
        return cell_result(root, cell, skipped=True)
    run_args = {"cell": cell.name, "source_model": source_model, **asdict(cell)}
    train_cell(
        cell.algo,
        cell.env_id,
        cell.env_kwargs,
        cell.hyperparams,
        cell.seed,
        cell.protocol,
        folder,
        resume=True,
        actuator_from=source_model,
        run_args=json.loads(json.dumps(run_args, default=str)),
        n_envs=cell.n_envs,
        train_env_kwargs=dict(cell.train_env_kwargs) or None,
    )
    return cell_result(root, cell)


# ------------------------------------------------------------------- estimates (--dry-run)
@dataclass(frozen=True)
class CellEstimate:
    """What a cell costs at most.

    :param cell: the cell.
    :param step_limit: its episodes' step limit.
    :param train_steps: training steps at most (``protocol.step_bound`` on the cell's ``n_envs``
        environments, counted over all of them).
    :param test_steps: test steps at most (batches x test episodes x step limit).
    :param seconds: a rough wall-clock time of what is left: a new cell's ``train_steps`` over
        :func:`steps_per_second` (an estimate that assumes a cell steps as fast on ``n_envs`` environments
        as on one, counted over all of them, and Q-learning's agents at their measured speed); a stopped
        cell's remaining steps at the speed of its own last batches (:func:`measured_steps_per_second`),
        and a restarting cell's whole ``train_steps`` at that speed.
    :param status: ``new``, ``stopped at batch k``, ``restarts (curve to batch k, no checkpoint)`` (a
        stopped cell's curve without its checkpoint, as on a fresh clone) or ``finished``.
    """

    cell: Cell
    step_limit: int
    train_steps: int
    test_steps: int
    seconds: float
    status: str


#: batches at the end of a stopped cell whose speed estimates the rest of it
RECENT_BATCHES = 3


def measured_steps_per_second(rows: Sequence[Mapping[str, Any]]) -> float | None:
    """A stopped cell's training speed over its last :data:`RECENT_BATCHES` batches, primitive steps per
    wall-clock second, tests included (``None`` without a usable interval).

    Its recent batches, not its mean: episodes shorten as a cell learns, and the per-episode updates then
    cost more per step (on the m = 0 maze 203 steps/s over batches 7-9 against the table's 875).
    """
    if not rows:
        return None
    first = rows[-RECENT_BATCHES - 1] if len(rows) > RECENT_BATCHES else None
    start_steps, start_time = (first["timesteps"], first["wall_time_s"]) if first else (0, 0.0)
    steps, seconds = rows[-1]["timesteps"] - start_steps, rows[-1]["wall_time_s"] - start_time
    return steps / seconds if steps > 0 and seconds > 0 else None


def estimate(cell: Cell, root: str | Path) -> CellEstimate:
    """The :class:`CellEstimate` of a cell (its status read from ``ROOT/<cell name>``)."""
    limit = env_step_limit(cell.env_id, cell.env_kwargs)
    train = cell.protocol.step_bound(limit, cell.n_envs)
    batches = min(cell.protocol.max_batches, math.ceil(train / (cell.protocol.batch_episodes * limit)))
    # max_batches 0: the one test row of the model as built
    test = (batches if cell.protocol.max_batches else 1) * cell.protocol.test_episodes * limit
    rate = steps_per_second(cell.algo, cell.env_id, cell.n_envs)
    rows = cell_rows(root, cell)
    restarts = bool(rows) and not has_checkpoint(cell_folder(root, cell), cell.seed)
    if is_finished(cell_folder(root, cell), cell.seed, cell.protocol):
        status = "finished"
    elif cell.adopt is not None:  # copied, not trained
        return CellEstimate(cell, limit, 0, 0, 0.0, f"adopt from {cell.adopt}")
    elif restarts:
        # a fresh clone keeps a stopped cell's curve, not its checkpoint: the cell starts again, and its
        # old batches' speed is the best guess of the new run's
        status = f"restarts (curve to batch {len(rows)}, no checkpoint)"
    else:
        status = f"stopped at batch {len(rows)}" if rows else "new"
    measured = None if status == "finished" else measured_steps_per_second(rows)
    if measured is not None:
        remaining = train if restarts else max(0, train - int(rows[-1]["timesteps"]))
        status += f", at {measured:,.0f} steps/s"
        return CellEstimate(cell, limit, train, test, remaining / measured, status)
    # a cell that only tests (max_batches 0) costs its test episodes
    return CellEstimate(cell, limit, train, test, (train or (0 if cell.protocol.max_batches else test)) / rate, status)


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 360 else f"{seconds / 60:.1f} min"


def dry_run_text(experiment: Experiment, cells: Sequence[Cell], root: str | Path, max_parallel: int) -> str:
    """The cells of a run with their estimated cost, as markdown."""
    estimates = [estimate(cell, root) for cell in cells]
    lines = [
        f"# {experiment.name}: {len(cells)} cells (dry run, nothing trained)",
        "",
        experiment.description,
        "",
        "| cell | algorithm | env | env kwargs | seed | envs | batches x episodes (tests) | step limit "
        "| training steps ≤ | test steps ≤ | est. wall-clock | starts from | status |",
        "|---|---|---|---|---:|---:|---|---:|---:|---:|---:|---|---|",
    ]
    for e in estimates:
        p = e.cell.protocol
        budget = f", ≤ {p.max_steps:,} steps" if p.max_steps < 10**9 else ""
        training = f" (training: {json.dumps(dict(e.cell.train_env_kwargs))})" if e.cell.train_env_kwargs else ""
        lines.append(
            f"| {e.cell.name} | {e.cell.algo} | {e.cell.env_id} | {json.dumps(dict(e.cell.env_kwargs))}{training} "
            f"| {e.cell.seed} | {e.cell.n_envs} "
            f"| {p.max_batches} x {p.batch_episodes} ({p.test_episodes}){budget} | {e.step_limit:,} "
            f"| {e.train_steps:,} | {e.test_steps:,} | {_hours(e.seconds)} | {e.cell.actuator_from or '-'} "
            f"| {e.status} |"
        )
    todo = [e for e in estimates if e.status != "finished"]
    total = sum(e.seconds for e in todo)
    lines += [
        "",
        f"To run: {len(todo)} of {len(estimates)} cells, ≤ {sum(e.train_steps for e in todo):,} training steps, "
        f"about {_hours(total)} of one process, about {_hours(total / max(1, min(max_parallel, len(todo) or 1)))} "
        f"with {max_parallel} at once (upper bounds: episodes that succeed end early; a stopped cell's wall-clock "
        "is its remaining steps at the speed of its last batches (a restarting one's, all its steps), a new "
        "cell's uses the rough steps-per-second estimates of sb3_hrlmg.reproduce.steps_per_second, which assume "
        "a cell on n_envs environments makes as many steps per second, counted over all of them, as on one, "
        "and Q-learning's n_envs agents their measured speed).",
    ]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------- the table
@dataclass
class GroupSummary:
    """A row of the table: a group's cells, mean and spread over seeds of their final test metrics.

    :param group: the group.
    :param cells: its cells' results (those with at least one batch).
    :param metrics: metric -> ``{"mean", "std", "per_seed"}`` (:data:`TABLE_METRICS` that its cells report).
    :param timesteps_per_cell: mean primitive training steps per cell.
    :param wall_time_s_per_cell: mean wall-clock seconds per cell.
    :param source_cost: for a transfer group: its source group's steps and wall-clock per cell.
    :param counted: the cells the metrics and costs average: the finished ones, or, before any has
        finished, every cell with a batch (their latest batch).
    """

    group: CellGroup
    cells: list[CellResult]
    metrics: dict[str, dict[str, Any]]
    timesteps_per_cell: float
    wall_time_s_per_cell: float
    source_cost: dict[str, float] | None = None
    counted: list[str] = field(default_factory=list)

    @property
    def partial(self) -> bool:
        """Whether the numbers come from cells still running (none of the group has finished)."""
        return bool(self.cells) and not any(cell.finished for cell in self.cells)

    def to_dict(self) -> dict[str, Any]:
        group = self.group
        return {
            "group": group.name,
            "label": group.label,
            "algo": group.algo,
            "env": group.env_id,
            "env_kwargs": dict(group.env_kwargs),
            "train_env_kwargs": dict(group.train_env_kwargs),
            "hyperparams": dict(group.hyperparams),
            "n_envs": group.n_envs,
            "n_goals": group.env_kwargs.get("n_goals"),
            "protocol": asdict(group.protocol),
            "actuator_from": group.actuator_from,
            "adopt": group.adopt,
            "source_cost": self.source_cost,
            "paper": None if group.paper is None else asdict(group.paper),
            "seeds": [cell.seed for cell in self.cells],
            "finished": sum(cell.finished for cell in self.cells),
            "batches": [cell.batches for cell in self.cells],
            "timesteps_per_cell": self.timesteps_per_cell,
            "wall_time_s_per_cell": self.wall_time_s_per_cell,
            "metrics": self.metrics,
            "counted": list(self.counted),
            "partial": self.partial,
            "cells": [asdict(cell) for cell in self.cells],
        }


def summarize_groups(experiment: Experiment, cells: Sequence[Cell], root: str | Path) -> list[GroupSummary]:
    """The table's rows for the groups of ``cells``, read from the cells' folders.

    A group's numbers average its finished cells only, so that a seed stopped part-way does not pull
    the mean of finished ones; before any cell of the group has finished, they average every cell's
    latest batch (marked partial in the table).
    """
    results = {cell.name: cell_result(root, cell) for cell in cells}
    summaries: dict[str, GroupSummary] = {}
    for group in experiment.groups:
        mine = [results[c.name] for c in cells if c.group == group.name and results[c.name].batches]
        if not any(c.group == group.name for c in cells):
            continue
        counted = [cell for cell in mine if cell.finished] or mine
        metrics: dict[str, dict[str, Any]] = {}
        for key in TABLE_METRICS:
            values = [cell.final[key] for cell in counted if key in cell.final]
            if values:
                metrics[key] = {"mean": float(np.mean(values)), "std": float(np.std(values)), "per_seed": values}
        summaries[group.name] = GroupSummary(
            group=group,
            cells=mine,
            metrics=metrics,
            timesteps_per_cell=float(np.mean([c.timesteps for c in counted])) if counted else 0.0,
            wall_time_s_per_cell=float(np.mean([c.wall_time_s for c in counted])) if counted else 0.0,
            counted=[cell.name for cell in counted],
        )
    for summary in summaries.values():
        source = summary.group.actuator_from
        if source is not None and source in summaries:
            summary.source_cost = {
                "timesteps_per_cell": summaries[source].timesteps_per_cell,
                "wall_time_s_per_cell": summaries[source].wall_time_s_per_cell,
            }
    return list(summaries.values())


def _spread(metrics: Mapping[str, Mapping[str, Any]], key: str, digits: int = 2) -> str:
    if key not in metrics:
        return "-"
    return f"{metrics[key]['mean']:.{digits}f} ± {metrics[key]['std']:.{digits}f}"


def markdown_table(experiment: Experiment, summaries: Sequence[GroupSummary]) -> str:
    """The experiment's table: ours beside the paper's, then the other test metrics."""
    lines = [
        f"# {experiment.name}",
        "",
        experiment.description,
        "",
        "Final batch's deterministic test episodes, mean ± std over the finished seeds (population std); "
        "a group none of whose seeds has finished shows their latest batch, marked partial.",
        "",
        "| group | algorithm | env | goals | seeds (finished) | batches | success | goals reached | goals fraction "
        "| paper | steps per cell | wall-clock per cell | notes |",
        "|---|---|---|---:|---:|---|---:|---:|---:|---|---:|---:|---|",
    ]
    for s in summaries:
        g = s.group
        batches = ", ".join(str(cell.batches) for cell in s.cells) or "0"
        if g.protocol.max_batches == 0:
            batches = "none: tested as built"
        notes = ""
        if g.adopt is not None:
            notes = f"adopted: the runs of `{g.adopt}` (same settings, checked; trained outside the runner)"
        if g.actuator_from is not None:
            notes = f"actuator transfer from `{g.actuator_from}`"
            if s.source_cost is not None:
                notes += (
                    f" (source: {s.source_cost['timesteps_per_cell']:,.0f} steps, "
                    f"{s.source_cost['wall_time_s_per_cell'] / 3600:.1f} h per cell)"
                )
        unfinished = len(s.cells) - sum(c.finished for c in s.cells)
        if s.partial:
            notes += f"{'; ' if notes else ''}partial: no seed finished, the latest batch of each"
        elif unfinished:
            notes += f"{'; ' if notes else ''}{unfinished} unfinished seed(s) not in the mean"
        if g.protocol.converged_success is not None:
            # the final row is the last of a streak that met the bar: say so beside the number
            notes += (
                f"{'; ' if notes else ''}a cell ends once {g.protocol.converged_batches} test batches in a row "
                f"reach {g.protocol.converged_success:.2f} (or at its budget)"
            )
        lines.append(
            f"| {g.name} | {g.label} | {g.env_id} | {g.env_kwargs.get('n_goals', '-')} "
            f"| {len(s.cells)} ({sum(c.finished for c in s.cells)}) "
            f"| {batches}{'' if g.protocol.max_batches == 0 else f' / {g.protocol.max_batches}'} "
            f"| {_spread(s.metrics, 'success_rate')} | {_spread(s.metrics, 'goals_reached')} "
            f"| {_spread(s.metrics, 'goals_fraction')} | {g.paper if g.paper is not None else '-'} "
            f"| {s.timesteps_per_cell:,.0f} | {s.wall_time_s_per_cell / 3600:.2f} h | {notes} |"
        )
    lines += [
        "",
        "| group | episode length | path length | fell over | nearest-first order (episodes) "
        "| nearest choice (decisions) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for s in summaries:
        lines.append(
            f"| {s.group.name} | {_spread(s.metrics, 'ep_len', 1)} | {_spread(s.metrics, 'path_length', 1)} "
            f"| {_spread(s.metrics, 'fell_over_rate')} | {_spread(s.metrics, 'nearest_order_rate')} "
            f"| {_spread(s.metrics, 'nearest_choice_rate')} |"
        )
    lines += paired_comparison_lines(summaries)
    lines += [
        "",
        "Goals fraction: goals reached / n goals. Path length: (x, y) distance travelled. Fell over: share of "
        "episodes with `info['fell_over']` at some step (Ant). Nearest-first order: share of episodes whose goals "
        "were reached in the greedy nearest-first order from the start; nearest choice: share of the hierarchy's "
        "goal choices that picked the nearest unreached goal (HRL-MG, HAC).",
    ]
    return "\n".join(lines) + "\n"


def paired_comparisons(summaries: Sequence[GroupSummary]) -> dict[str, list[GroupSummary]]:
    """The groups tested as built (protocol ``max_batches`` 0) on one source group's models and one test
    environment, keyed by the source's name and the goal count, where there are at least two: a seed's
    cells of such groups meet the same test episodes (the test environment is seeded with
    ``10_000 + seed``), so their differences are paired by seed. The group that keeps the source's learned
    selector (``transfer_selector``) comes first, as the reference."""
    by_source: dict[tuple[str, str], list[GroupSummary]] = {}
    for summary in summaries:
        group = summary.group
        if group.protocol.max_batches == 0 and group.actuator_from is not None and summary.cells:
            test_env = f"{group.env_id} {json.dumps(dict(group.env_kwargs), sort_keys=True)}"
            by_source.setdefault((group.actuator_from, test_env), []).append(summary)
    return {
        f"{source}, {members[0].group.env_kwargs.get('n_goals', '-')} goals": sorted(
            members, key=lambda s: not s.group.hyperparams.get("transfer_selector", False)
        )
        for (source, _), members in by_source.items()
        if len(members) >= 2
    }


def paired_comparison_lines(summaries: Sequence[GroupSummary]) -> list[str]:
    """Markdown lines of :func:`paired_comparisons`: per row, the mean over the seeds every row of its
    source has finished, and its difference from the reference row, mean ± std of the per-seed differences."""
    comparisons = paired_comparisons(summaries)
    if not comparisons:
        return []
    lines = [
        "",
        "Untrained rows on one source model, paired by seed (the same test episodes); differences from the "
        "first row of each source, mean ± std over the seeds:",
        "",
        "| source, goals | seeds | row | success | success - first row | episode length | episode length - first row |",
        "|---|---|---|---:|---:|---:|---:|",
    ]
    for source, members in comparisons.items():
        finals = [{cell.seed: cell.final for cell in member.cells if cell.finished} for member in members]
        seeds = sorted(set.intersection(*(set(final) for final in finals)))
        if not seeds:
            continue
        for member, final in zip(members, finals, strict=True):
            cells = []
            for key in ("success_rate", "ep_len"):
                values = np.array([final[seed].get(key, np.nan) for seed in seeds])
                reference = np.array([finals[0][seed].get(key, np.nan) for seed in seeds])
                digits = 2 if key == "success_rate" else 0
                difference = values - reference
                cells.append(f"{np.mean(values):.{digits}f}")
                cells.append(
                    "-"
                    if member is members[0]
                    else f"{np.mean(difference):+.{digits}f} ± {np.std(difference):.{digits}f}"
                )
            seed_list = ", ".join(str(seed) for seed in seeds)
            lines.append(f"| {source} | {seed_list} | {member.group.name} | {' | '.join(cells)} |")
    return lines


def write_figure(experiment: Experiment, cells: Sequence[Cell], root: str | Path) -> Path | None:
    """Write ``ROOT/curves.png``: test success against training episodes per group, the mean over its
    seeds with their range and each seed faintly (:func:`sb3_hrlmg.plotting.plot_learning_curves`).

    Groups whose cells have fewer than 2 curve rows (not started, or tested only) are left out.
    :return: the figure's path, or ``None`` when no group has a curve to draw.
    """
    runs: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for group in experiment.groups:
        curves = {f"seed{cell.seed}": cell_rows(root, cell) for cell in cells if cell.group == group.name}
        curves = {seed: rows for seed, rows in curves.items() if len(rows) >= 2}
        if curves:
            runs[f"{group.label} ({group.name})" if group.label != group.name else group.name] = curves
    if not runs:
        return None
    from sb3_hrlmg.plotting import plot_learning_curves  # matplotlib: only where there is a figure to draw

    return plot_learning_curves(runs, Path(root) / "curves.png", title=f"{experiment.name}: test success per batch")


def write_table(experiment: Experiment, cells: Sequence[Cell], root: str | Path) -> tuple[Path, Path]:
    """Write ``ROOT/table.md`` and ``ROOT/table.json``, and ``ROOT/curves.png`` where there are curves
    (:func:`write_figure`); returns the table's paths."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    write_figure(experiment, cells, root)
    summaries = summarize_groups(experiment, cells, root)
    markdown, data = root / "table.md", root / "table.json"
    markdown.write_text(markdown_table(experiment, summaries))
    data.write_text(
        json.dumps(
            {
                "experiment": experiment.name,
                "description": experiment.description,
                "groups": [summary.to_dict() for summary in summaries],
            },
            indent=1,
        )
    )
    return markdown, data


# ------------------------------------------------------------------- running a grid on Ray
#: how the cells run: "ray" (Ray tasks, the default), "processes" (a local process pool, one process per
#: cell, for machines without Ray or where its local instance cannot start) or "inline" (one cell after
#: another in this process: no worker to start, for debugging and for the tests' tiny cells)
BACKENDS = ("ray", "processes", "inline")


class _RayBackend:
    """Cells as Ray tasks, one worker process each (``num_cpus=1``, ``max_calls=1``)."""

    def __init__(self, address: str | None, num_cpus: int | None, ray_temp_dir: str | None, verbose: bool) -> None:
        import ray

        self.ray = ray
        self.started = False
        if not ray.is_initialized():
            if address is None:
                ray.init(
                    num_cpus=num_cpus,
                    include_dashboard=False,
                    log_to_driver=verbose,
                    logging_level=logging.WARNING,
                    _temp_dir=ray_temp_dir,
                )
            else:
                ray.init(address=address, log_to_driver=verbose, logging_level=logging.WARNING)
            self.started = True
        self.remote = ray.remote(num_cpus=1, max_calls=1)(run_cell)

    def parallel(self) -> int:
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def submit(self, cell: Cell, root: str, source_model: str | None) -> Any:
        return self.remote.remote(cell, root, source_model)  # type: ignore[call-arg]

    def wait(self, handles: list[Any]) -> list[Any]:
        ready, _ = self.ray.wait(handles, num_returns=1)
        return list(ready)

    def result(self, handle: Any) -> CellResult:
        result: CellResult = self.ray.get(handle)
        return result

    def close(self) -> None:
        if self.started:
            self.ray.shutdown()


class _ProcessBackend:
    """Cells in a local pool of processes (spawned, one process per cell)."""

    def __init__(self, workers: int) -> None:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.workers = workers
        self.pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), max_tasks_per_child=1)

    def parallel(self) -> int:
        return self.workers

    def submit(self, cell: Cell, root: str, source_model: str | None) -> Any:
        return self.pool.submit(run_cell, cell, root, source_model)

    def wait(self, handles: list[Any]) -> list[Any]:
        from concurrent.futures import FIRST_COMPLETED, wait

        done, _ = wait(handles, return_when=FIRST_COMPLETED)
        return list(done)

    def result(self, handle: Any) -> CellResult:
        result: CellResult = handle.result()
        return result

    def close(self) -> None:
        self.pool.shutdown()

    def terminate(self) -> None:
        """Stop the workers now (the command was stopped): a cell resumes from its last checkpoint.

        Without it a worker outlives a ``SIGTERM`` to the command and goes on training and writing rows.
        """
        # the pool lists its live workers only in a private attribute
        workers = list(getattr(self.pool, "_processes", {}).values())
        for worker in workers:
            worker.terminate()
        for worker in workers:
            worker.join(timeout=10)
        self.pool.shutdown(wait=False, cancel_futures=True)


def _raise_on_sigterm() -> Callable[[], None]:
    """From now on ``SIGTERM`` raises ``SystemExit(143)`` in the main thread (as Ctrl-C raises
    ``KeyboardInterrupt``), so that the pool's workers are stopped on the way out; returns the function
    that puts the previous handler back. Outside the main thread (where no handler can be set) a no-op."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def stop(signum: int, frame: object) -> None:
        raise SystemExit(128 + signum)

    previous = signal.signal(signal.SIGTERM, stop)

    def restore() -> None:
        signal.signal(signal.SIGTERM, previous)

    return restore


class _InlineBackend:
    """Cells one after another in this process: ``submit`` trains the cell before it returns."""

    def parallel(self) -> int:
        return 1

    def submit(self, cell: Cell, root: str, source_model: str | None) -> Future[CellResult]:
        # a finished future, so that run_experiment's loop treats it as the pool's
        future: Future[CellResult] = Future()
        try:
            future.set_result(run_cell(cell, root, source_model))
        except (Exception, SystemExit) as error:  # reported by result(), as a worker's failure is
            future.set_exception(error)
        return future

    def wait(self, handles: list[Any]) -> list[Any]:
        return list(handles)  # all done at submit

    def result(self, handle: Any) -> CellResult:
        result: CellResult = handle.result()
        return result

    def close(self) -> None:
        pass


def run_experiment(
    experiment: Experiment,
    cells: Sequence[Cell],
    root: str | Path,
    *,
    address: str | None = None,
    max_parallel: int | None = None,
    num_cpus: int | None = None,
    ray_temp_dir: str | None = None,
    backend: str = "ray",
    verbose: bool = True,
) -> tuple[list[CellResult], dict[str, str]]:
    """Run the cells that are not finished, each cell after the one it starts from, at most
    ``max_parallel`` at once.

    With the ``ray`` backend Ray is started here unless it already is (``ray.init()``: a local instance
    without ``address``), and shut down at the end when started here.

    :param experiment: the experiment (for messages).
    :param cells: the cells, in running order (:meth:`Experiment.select`).
    :param root: ``OUT/EXPERIMENT``.
    :param address: a Ray cluster (``auto``, ``ray://host:port``); ``None``: a local instance.
    :param max_parallel: cells at once (default: the CPUs Ray sees; the machine's for ``processes``; always 1
        for ``inline``).
    :param num_cpus: the CPUs of a local Ray instance (default: the machine's).
    :param ray_temp_dir: the local Ray instance's session folder (default: Ray's).
    :param backend: one of :data:`BACKENDS`.
    :param verbose: print each cell's progress, and the workers' output.
    :return: the results of the cells run or skipped, and the errors of the cells that failed (by name).
    :raises ValueError: for an unknown backend.
    """
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}: choose one of {list(BACKENDS)}")
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    results: list[CellResult] = []
    done: set[str] = set()
    pending: list[Cell] = []
    failed: dict[str, str] = {}
    for cell in cells:
        if is_finished(cell_folder(root, cell), cell.seed, cell.protocol):
            results.append(cell_result(root, cell, skipped=True))
            done.add(cell.name)
        elif cell.adopt is not None:  # cheap: a check and a copy, here rather than in a worker
            try:
                results.append(adopt_cell(cell, root))
                done.add(cell.name)
                if verbose:
                    print(f"{experiment.name}: {cell.name} adopted from {cell.adopt}", flush=True)
            except ValueError as error:
                failed[cell.name] = str(error)
                if verbose:
                    print(f"{experiment.name}: {cell.name} FAILED: {error}", file=sys.stderr, flush=True)
        else:
            pending.append(cell)
    if verbose:
        print(f"{experiment.name}: {len(cells)} cells, {len(done)} finished, {len(pending)} to run", flush=True)
    if not pending:
        return results, failed
    runner: _RayBackend | _ProcessBackend | _InlineBackend
    if backend == "ray":
        runner = _RayBackend(address, num_cpus, ray_temp_dir, verbose)
    elif backend == "processes":
        runner = _ProcessBackend(max_parallel or num_cpus or os.cpu_count() or 1)
    else:
        runner = _InlineBackend()
    restore_sigterm = _raise_on_sigterm()
    try:
        parallel = 1 if backend == "inline" else max_parallel or runner.parallel()
        in_flight: dict[Any, Cell] = {}
        begun: dict[str, float] = {}
        while pending or in_flight:
            for cell in list(pending):
                if len(in_flight) >= parallel:
                    break
                source = cell.actuator_from
                if source is not None and source in failed:
                    pending.remove(cell)
                    failed[cell.name] = f"not run: its source cell {source} failed"
                    continue
                if source is not None and source not in done:
                    continue
                source_model = None
                if source is not None:
                    source_cell = next(c for c in cells if c.name == source)
                    source_model = str(find_checkpoint_model(cell_folder(root, source_cell), source_cell.seed))
                pending.remove(cell)
                # before submit: the inline backend trains the cell within it
                begun[cell.name] = time.time()
                if verbose:
                    print(f"{experiment.name}: started {cell.name}", flush=True)
                in_flight[runner.submit(cell, str(root), source_model)] = cell
            if not in_flight:
                for cell in pending:  # sources that never finished
                    failed[cell.name] = f"not run: its source cell {cell.actuator_from} is not finished"
                break
            for handle in runner.wait(list(in_flight)):
                cell = in_flight.pop(handle)
                try:
                    result = runner.result(handle)
                except (Exception, SystemExit) as error:  # a failed cell does not stop the others
                    failed[cell.name] = f"{type(error).__name__}: {error}"
                    if verbose:
                        print(f"{experiment.name}: {cell.name} FAILED: {error}", file=sys.stderr, flush=True)
                    continue
                results.append(result)
                if result.finished:
                    done.add(cell.name)
                if verbose:
                    final = " ".join(f"{k}={v:.3g}" for k, v in result.final.items())
                    print(
                        f"{experiment.name}: {cell.name} done in {time.time() - begun[cell.name]:.0f} s "
                        f"({result.batches} batches, {result.timesteps:,} steps) {final}",
                        flush=True,
                    )
    except BaseException:  # Ctrl-C, SIGTERM, an error here: no worker may go on training
        if isinstance(runner, _ProcessBackend):
            runner.terminate()
        raise
    finally:
        restore_sigterm()
        runner.close()
    return results, failed


def run_and_tabulate(
    experiment: Experiment,
    cells: Sequence[Cell],
    root: str | Path,
    *,
    quiet: bool = False,
    table_cells: Sequence[Cell] | None = None,
    **options: Any,
) -> dict[str, str]:
    """Run the cells (:func:`run_experiment`), then write the table (:func:`write_table`) and print it with
    its path, and each failed cell on stderr: the command's run, shared with the scripts that front it
    (``benchmarks/maze_sweep.py``, ``benchmarks/compare.py --train``).

    :param experiment: the experiment.
    :param cells: the cells to run, in running order.
    :param root: ``OUT/EXPERIMENT``.
    :param quiet: print only the table's path (and the failures).
    :param table_cells: the cells the table covers (default: ``cells``). The command passes the whole
        grid, so that running a few cells (``--only``) does not shrink the experiment's table to them.
    :param options: :func:`run_experiment`'s keyword arguments (``backend``, ``max_parallel``, ...).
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


# ------------------------------------------------------------------- command line
def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_hrlmg.reproduce", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("experiment", help=f"an experiment's name ({', '.join(experiment_names())}) or a .yml file")
    parser.add_argument(
        "--out", type=Path, default=Path("results/reproduce"), help="cells go to OUT/EXPERIMENT/<cell>/"
    )
    parser.add_argument("--dry-run", action="store_true", help="list the cells and their estimated cost, run nothing")
    parser.add_argument(
        "--table-only",
        action="store_true",
        help="write OUT/EXPERIMENT/table.md and table.json from the cells on disk (finished or not), run nothing",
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
    return args


def main(argv: Sequence[str] | None = None) -> int:
    """The command; returns the exit status (1 when a cell failed)."""
    args = parse_args(argv)
    try:
        experiment = load_experiment(args.experiment)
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
        return 0
    if args.table_only:
        markdown, _ = write_table(experiment, table_cells, root)
        print(markdown) if args.quiet else print(markdown.read_text(), end="")
        return 0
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
    return 1 if failed else 0


__all__ = [
    "AGENT_STEPS_PER_SECOND",
    "ALGORITHM_LABELS",
    "BACKENDS",
    "MAZE_BASE_FREE_CELLS",
    "STEPS_PER_SECOND",
    "VEC_ENV_ALGORITHMS",
    "Cell",
    "CellEstimate",
    "CellGroup",
    "CellResult",
    "Experiment",
    "GroupSummary",
    "PaperReference",
    "adopt_cell",
    "adoption_mismatches",
    "cell_folder",
    "cell_hyperparameters",
    "dry_run_text",
    "estimate",
    "experiment_names",
    "load_experiment",
    "maze_step_budget",
    "order_cells",
    "parse_experiment",
    "recorded_settings",
    "run_and_tabulate",
    "run_cell",
    "run_experiment",
    "steps_per_second",
    "summarize_groups",
    "with_protocol",
    "without_adoption",
    "write_figure",
    "write_table",
]


if __name__ == "__main__":
    sys.exit(main())
