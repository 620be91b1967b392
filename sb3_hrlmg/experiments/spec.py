"""The experiment specification: grid YAML -> groups and cells, the batch protocol, a cell's result.

The shared leaf of :mod:`sb3_hrlmg.experiments`: the types every other module of the runner passes
around, and the reading of a grid file. It imports none of the runner's other modules.

An experiment is a YAML file shipped with the package (``sb3_hrlmg/experiments/configs/<name>.yml``:
``table3``, ``fig5``, ``fig4``, ``fig4_room``, ``smoke``) or any file of the same layout::

    description: what the experiment is
    defaults:                  # merged into every group (env_kwargs, hyperparams, protocol key by key)
      algo: hrlmg              # a name of sb3_hrlmg.registry.ALGORITHMS
      seeds: [0, 1]
      protocol: {batch_episodes: 100, test_episodes: 50, max_batches: 20, max_steps: 1000000000}
    groups:                    # one row of the table each; one cell per seed
      ant_reacher_n2:
        env: AntMultiGoal-v0
        env_kwargs: {n_goals: 2}
        train_env_kwargs: {}   # over env_kwargs for the training environments only (the tests keep
                               # env_kwargs): e.g. {terminate_on_fall: true} on the Ant
        hyperparams: {}        # constructor arguments (the environment's defaults where left out)
        n_envs: 1              # training environments, a DummyVecEnv of them when more (the registry's
                               # multi_env algorithms); qlearning: agents side by side in numpy (n_agents)
        label: HRL-MG          # the name in the table (default: the algorithm's label)
        paper: {success_rate: 0.8, text: "> 80%"}   # the paper's number, shown beside ours
      ant_reacher_n10_from_n2:
        env: AntMultiGoal-v0
        env_kwargs: {n_goals: 10}
        actuator_from: ant_reacher_n2   # start from the same seed's final model of that group
      made_elsewhere:
        adopt: runs/point2     # finished runs of these settings made outside the runner (one per seed)

A group with ``adopt`` takes, for each seed, the finished run in that folder (a ``python -m
sb3_hrlmg.learning_curve`` or runner output; ``{seed}`` in it becomes the cell's seed, so a group can
take the cells of another group of equal settings) instead of training it, once its settings are checked
(:mod:`sb3_hrlmg.experiments.adoption`). An adopted cell's folder then holds the run itself and
``adopted_seed<seed>.json`` naming its source, so the grid no longer needs the source folder.
"""

from __future__ import annotations

import inspect
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_hrlmg
from sb3_hrlmg.registry import ALGORITHMS, algorithm_names, get_algorithm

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
#: the top-level fields of an experiment file
EXPERIMENT_FIELDS = ("description", "defaults", "groups")
#: the metrics of the table: the final curve row's test metrics
#: (see :func:`sb3_hrlmg.analysis.evaluation.episode_metrics`)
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

#: free cells of the smallest maze (m = 0, 11 x 11): the unit of the maze grids' step budgets
MAZE_BASE_FREE_CELLS = 49

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


# ------------------------------------------------------------------- the protocol's settings
@dataclass(frozen=True)
class BatchProtocol:
    """How one cell is trained and tested.

    :param batch_episodes: training episodes per batch.
    :param test_episodes: deterministic test episodes after every batch.
    :param max_batches: batches of the run; 0: no training, one test row (batch 0) of the model as built,
        e.g. a transferred actuator under a fixed selector.
    :param max_steps: primitive training steps at most (a batch cut by it ends the run).
    :param converged_success: the run also ends once the test success rate of ``converged_batches``
        batches in a row is at least this (in (0, 1]): training on beyond it costs the most and shows
        nothing new (on the maze a converged policy's short episodes make its steps the dearest), so the
        steps the run took are its cost. ``None``: every run goes to its budget. The row that ends a run
        is one of a streak that met the bar, so report the streak's mean beside it.
    :param converged_batches: the streak of ``converged_success``, in batches (>= 1).
    """

    batch_episodes: int = 100
    test_episodes: int = 50
    max_batches: int = 20
    max_steps: int = 10**9
    converged_success: float | None = None
    converged_batches: int = 5

    def __post_init__(self) -> None:
        success = self.converged_success
        if success is not None and (
            isinstance(success, bool) or not isinstance(success, int | float) or not 0.0 < success <= 1.0
        ):
            raise ValueError(f"protocol field converged_success must be None or a number in (0, 1], got {success!r}")
        for item in fields(self):
            if item.name == "converged_success":
                continue
            value = getattr(self, item.name)
            # max_batches 0: evaluation only (train_cell's batch-0 row)
            least = 0 if item.name in ("test_episodes", "max_batches") else 1
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < least:
                raise ValueError(f"protocol field {item.name} must be an integer >= {least}, got {value!r}")

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], where: str = "protocol") -> BatchProtocol:
        """A protocol from a mapping (a YAML grid's ``protocol:``).

        :raises ValueError: naming an unknown field and the known ones.
        """
        known = [item.name for item in fields(cls)]
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise ValueError(f"{where}: unknown field(s) {unknown}; a protocol has {known}")
        return cls(**dict(values))

    def converged(self, rows: Sequence[Mapping[str, Any]]) -> bool:
        """Whether the curve ``rows`` end with the streak of ``converged_batches`` test success rates at
        or above ``converged_success`` (always False without a ``converged_success``)."""
        if self.converged_success is None or len(rows) < self.converged_batches:
            return False
        streak = rows[-self.converged_batches :]
        return all(float(row.get("success_rate", 0.0)) >= self.converged_success for row in streak)

    def step_bound(self, step_limit: int, n_envs: int = 1) -> int:
        """The training steps the protocol can take at most with episodes of ``step_limit`` steps on
        ``n_envs`` environments (a batch's last step may end up to ``n_envs`` episodes at once)."""
        return min(self.max_steps, self.max_batches * (self.batch_episodes + n_envs - 1) * int(step_limit))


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
    :param algo: a name of :data:`sb3_hrlmg.registry.ALGORITHMS`.
    :param env_id: the environment id.
    :param env_kwargs: its keyword arguments.
    :param hyperparams: the algorithm's constructor arguments.
    :param seed: the seed.
    :param protocol: the batch protocol.
    :param actuator_from: the cell whose final model's actuator this one starts from (HRL-MG), or ``None``.
    :param n_envs: training environments (a ``DummyVecEnv`` of them when more than one).
    :param train_env_kwargs: keyword arguments of the training environments only, over ``env_kwargs``.
    :param adopt: a folder holding a finished run of this cell's settings and seed, made outside the
        runner, which the cell takes instead of training
        (:func:`sb3_hrlmg.experiments.adoption.adopt_cell`), or ``None``.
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
        instead of training (``{seed}`` in it is each cell's seed), or ``None``.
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
                adopt=None if self.adopt is None else self.adopt.replace("{seed}", str(seed)),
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


def configs_folder() -> Traversable:
    """The folder of the grids shipped with the package (package data: ``experiments/configs/``)."""
    return resources.files("sb3_hrlmg.experiments").joinpath("configs")


def experiment_names() -> list[str]:
    """The experiments shipped with the package: the ``.yml`` files of :func:`configs_folder`."""
    folder = configs_folder()
    return sorted(entry.name.removesuffix(".yml") for entry in folder.iterdir() if entry.name.endswith(".yml"))


def load_experiment(name_or_path: str | Path) -> Experiment:
    """An experiment by name (``sb3_hrlmg/experiments/configs/<name>.yml``) or from a YAML file of that layout.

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
        text = configs_folder().joinpath(f"{name}.yml").read_text()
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
        if n_envs > 1 and not get_algorithm(str(algo)).multi_env:
            raise ValueError(
                f"{where}: field n_envs is {n_envs}, but algo {algo!r} trains on one environment here; "
                f"n_envs > 1 needs algo {' or '.join(algorithm_names(multi_env=True))}"
            )
        source = values.get("actuator_from")
        if source is not None:
            if not takes_argument(str(algo), "actuator_from"):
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
                label=str(values.get("label") or get_algorithm(str(algo)).label),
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


def takes_argument(algo: str, name: str) -> bool:
    """Whether the class of ``algo`` takes the constructor argument ``name``: the traits the runner reads
    from the classes themselves (``actuator_from``: starts from another model's actuator, HRL-MG;
    ``n_agents``: a cell's ``n_envs`` are agents side by side in numpy, Q-learning)."""
    return name in inspect.signature(get_algorithm(algo).cls).parameters


def maze_step_budget(steps_at_m0: int, env_kwargs: Mapping[str, Any]) -> int:
    """The step budget of a maze cell (the ``max_steps`` of ``fig4.yml`` and ``fig4_room.yml``):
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


# ------------------------------------------------------------------- a cell's result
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
    :param adopted_from: for a cell whose run was made outside the runner, the source its
        ``adopted_seed<seed>.json`` names; ``None`` for a cell the runner trained.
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
    adopted_from: str | None = None


def cell_folder(root: str | Path, cell: Cell) -> Path:
    """The output folder of a cell: ``ROOT/<cell name>`` (``ROOT`` is ``OUT/EXPERIMENT``)."""
    return Path(root) / cell.name


__all__ = [
    "EXPERIMENT_FIELDS",
    "GROUP_FIELDS",
    "MAZE_BASE_FREE_CELLS",
    "TABLE_METRICS",
    "BatchProtocol",
    "Cell",
    "CellGroup",
    "CellResult",
    "Experiment",
    "PaperReference",
    "cell_folder",
    "configs_folder",
    "experiment_names",
    "load_experiment",
    "maze_step_budget",
    "order_cells",
    "parse_experiment",
    "takes_argument",
    "with_protocol",
    "without_adoption",
]
