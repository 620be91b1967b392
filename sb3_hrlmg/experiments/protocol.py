"""The paper's batch protocol: batches of training episodes, each followed by deterministic test episodes.

:func:`train_cell` trains one cell of an experiment (an algorithm, an environment id with its keyword
arguments, hyperparameters, a seed and a :class:`BatchProtocol`) into an output folder. After every
batch of ``batch_episodes`` training episodes the model plays ``test_episodes`` deterministic episodes
on a separate environment; one JSON line per batch is appended to ``OUT/curve_seed<seed>.jsonl``
(success rate, goals reached and their fraction of the n goals, episode and path length, the share of
episodes in which the ant fell over, how often the selector's choices follow the nearest-first order,
primitive steps, wall-clock time, peak memory, the planned budget, and the commit, hyperparameters and
arguments of the run), and the run is checkpointed, so a stopped run resumes where it stopped.

The checkpoint of a seed is one folder, ``OUT/checkpoint_seed<seed>/``, replaced as a whole after every
batch (:mod:`sb3_hrlmg.experiments.checkpoints`): the model, its replay buffers and the run's state. A
run killed at any point resumes from the last complete checkpoint: the curve file is rewritten from the
checkpoint's rows, and the model's counters and buffer sizes are checked against its state. What the
checkpoint does not hold (numpy's, torch's and Python's generators, the training environment, the test
episodes) is seeded anew at every batch from the seed and the batch number (:func:`seed_batch`), so a
run stopped and resumed is the uninterrupted run, curve row for row, on one environment and without
actors (with several environments their episodes in progress are lost at a stop; actors add their lag).

Every batch's ``learn`` gets the rest of the run's planned budget, ``min(max_steps, max_batches x
batch_episodes x episode step limit)`` primitive steps, so that the schedules that follow the training
progress (HRL-MG's selector epsilon, ``selector_exploration_fraction``; learning-rate schedules; the
Q-learning's epsilon) follow the run's progress. A batch ends at its last episode, or at the budget
(``max_steps``) when that comes first. Runs checkpointed before the planned budget existed (rows without
``planned_timesteps``) keep the old behaviour when resumed (``LEGACY_BATCH_BUDGET`` of
:mod:`sb3_hrlmg.common.compat` per batch, under which the schedules stay at their start).

:func:`run_cell` trains a :class:`~sb3_hrlmg.experiments.spec.Cell` of a grid into its folder (what a
backend's worker runs), and :func:`cell_result` reads where a cell stands.

Example::

    from sb3_hrlmg.experiments.protocol import train_cell
    from sb3_hrlmg.experiments.spec import BatchProtocol

    train_cell("hrlmg", "PointMultiGoal-v0", {"n_goals": 2}, {}, seed=0,
               protocol=BatchProtocol(batch_episodes=50, test_episodes=50, max_batches=20), out="runs/point2")
"""

from __future__ import annotations

import inspect
import json
import os
import random
import resource
import subprocess
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.analysis.curves import read_learning_curves
from sb3_hrlmg.analysis.evaluation import episode_metrics, run_episodes
from sb3_hrlmg.baselines.her import FlatGoalEnv
from sb3_hrlmg.common.compat import LEGACY_BATCH_BUDGET, predates_planned_budget
from sb3_hrlmg.experiments.checkpoints import (
    FINAL_MODEL_ALGORITHMS,
    _fault,
    _old_layout,
    _write_atomically,
    curve_finished,
    final_model_path,
    is_finished,
    load_checkpoint,
    recover_checkpoint,
    save_checkpoint,
    seed_lock,
)
from sb3_hrlmg.experiments.spec import TABLE_METRICS, BatchProtocol, Cell, CellResult, cell_folder, takes_argument
from sb3_hrlmg.hierarchy.option_env import episode_step_limit
from sb3_hrlmg.registry import AlgorithmEntry, algorithm_names, get_algorithm


def make_env(algo: str, env_id: str, env_kwargs: Mapping[str, Any]) -> gym.Env:
    """The environment ``algo`` trains on: ``gym.make(env_id, **env_kwargs)``, in a
    :class:`~sb3_hrlmg.baselines.her.FlatGoalEnv` for the registry's ``flat_goal_env`` learners (``ddpg_her``)."""
    env = gym.make(env_id, **env_kwargs)
    return FlatGoalEnv(env) if get_algorithm(algo).flat_goal_env else env


def make_training_env(
    algo: str, env_id: str, env_kwargs: Mapping[str, Any], n_envs: int, subprocesses: bool = False
) -> gym.Env | VecEnv:
    """The training environment of a run: :func:`make_env`'s for one environment, else a VecEnv of
    ``n_envs`` of them (``DummyVecEnv``, or ``SubprocVecEnv`` with ``subprocesses``), each in a ``Monitor``.

    :raises ValueError: for ``n_envs < 1``.
    """
    if isinstance(n_envs, bool) or not isinstance(n_envs, int | np.integer) or n_envs < 1:
        raise ValueError(f"n_envs must be an integer >= 1, got {n_envs!r}")
    if n_envs == 1 and not subprocesses:
        return make_env(algo, env_id, env_kwargs)
    return make_vec_env(
        _EnvFactory(algo, env_id, dict(env_kwargs)),
        n_envs=int(n_envs),
        vec_env_cls=SubprocVecEnv if subprocesses else DummyVecEnv,
    )


@dataclass(frozen=True)
class _EnvFactory:
    """A picklable ``make_env`` call, as ``SubprocVecEnv`` needs one to build its workers."""

    algo: str
    env_id: str
    env_kwargs: dict[str, Any]

    def __call__(self) -> gym.Env:
        return make_env(self.algo, self.env_id, self.env_kwargs)


def env_step_limit(env_id: str, env_kwargs: Mapping[str, Any]) -> int:
    """The step limit of the episodes of ``gym.make(env_id, **env_kwargs)`` (see ``episode_step_limit``)."""
    venv = DummyVecEnv([lambda: gym.make(env_id, **env_kwargs)])
    try:
        return episode_step_limit(venv)
    finally:
        venv.close()


def model_step_limit(model: BaseAlgorithm) -> int:
    """The episode step limit of ``model``'s training environment (``_episode_step_limit`` where it has one)."""
    own = getattr(model, "_episode_step_limit", None)
    if own is not None:
        return int(own())
    venv = model.get_env()
    assert venv is not None, "the protocol's models have an environment"
    return episode_step_limit(venv)


class StopAfterEpisodes(BaseCallback):
    """Stop ``learn`` at the end of the ``n_episodes``-th episode from now."""

    def __init__(self, n_episodes: int) -> None:
        super().__init__()
        self.n_episodes = n_episodes
        self.finished = 0

    def _on_step(self) -> bool:
        # SB3's off-policy loop exposes the step's ``dones`` array (its ``done`` is a loop variable
        # of the previous step); our hierarchies expose the step's ``done``
        # with several environments, every episode that ended on the step counts
        dones = self.locals.get("dones")
        self.finished += int(np.sum(dones)) if dones is not None else int(bool(self.locals.get("done")))
        return self.finished < self.n_episodes


def seed_batch(model: BaseAlgorithm, seed: int, batch: int, reset_training_env: bool) -> int:
    """Seed what a checkpoint does not hold at the start of batch ``batch + 1``, from ``(seed, batch)``
    alone; return the seed of the batch's test episodes.

    A checkpoint holds the model (weights, optimisers, counters, its own generators) and its buffers;
    the process-wide generators (numpy's, torch's, Python's) and the environments are not in it. Drawn
    anew from the seed and the batch number, in an uninterrupted run as in a resumed one, a run stopped
    after batch k and resumed goes on exactly as the uninterrupted run (``tests/test_resume.py``).

    :param reset_training_env: also seed the training environment and start its next episode afresh
        (one environment: a batch ends with its episode, so nothing is cut). With several environments
        the others are mid-episode; their episodes go on, and a resumed run differs from there.
    """
    numpy_seed, torch_seed, python_seed, env_seed, test_seed = (
        int(value) for value in np.random.SeedSequence([seed, batch]).generate_state(5)
    )
    np.random.seed(numpy_seed)
    th.manual_seed(torch_seed)
    random.seed(python_seed)
    if reset_training_env and model.env is not None:
        model.env.seed(env_seed)
        # learn resets the environment with that seed
        model._last_obs = None  # type: ignore[assignment]
    return test_seed


def evaluate(model: BaseAlgorithm, env: gym.Env, n_episodes: int) -> dict[str, float]:
    """Deterministic test episodes (the hierarchy's state carried, the environment's random stream
    continued): the numbers of :func:`sb3_hrlmg.analysis.evaluation.episode_metrics` (success rate, goals
    reached and their fraction, episode and path length, and where they apply ``fell_over_rate`` and
    the nearest-first order rates)."""
    return episode_metrics(run_episodes(model, env, n_episodes, deterministic=True))


def git_commit() -> str:
    """The repository's commit, with ``-dirty`` when tracked files outside its results folder differ
    from it (``unknown`` outside git).

    Results are data, not code: the curve files of runs still going (tracked once a partial run was
    committed) would otherwise mark every run launched beside them dirty.
    """
    root = Path(__file__).resolve().parents[2]  # the repository: sb3_hrlmg/experiments/protocol.py
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)results"],
            cwd=root,
            capture_output=True,
            text=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def resolved_hyperparameters(model: BaseAlgorithm) -> dict[str, Any]:
    """Every constructor argument of ``model`` as the model holds it (defaults and derived values such
    as the horizon resolved), JSON-ready: what a curve row is traced to."""
    # `actuator_settings` is recorded field by field: the hierarchies' signatures list the fields
    skipped = {
        "env",
        "policy",
        "policy_kwargs",
        "tensorboard_log",
        "verbose",
        "device",
        "_init_setup_model",
        "actuator_settings",
    }
    # constructor name -> attribute, where they differ
    aliases = {
        "selector": "selector_rule",
        "actuator_from": "actuator_source",
        "stats_window_size": "_stats_window_size",
    }
    values: dict[str, Any] = {}
    # the class's signature: the hierarchies give theirs every shared argument and setting
    for name, parameter in inspect.signature(type(model)).parameters.items():
        if name in skipped or parameter.kind in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD):
            continue
        value = getattr(model, aliases.get(name, name), None)
        if callable(value) and not isinstance(value, type):
            value = repr(value)
        values[name] = (
            value
            if isinstance(value, str | int | float | bool | type(None))
            else json.loads(json.dumps(value, default=str))
        )
    return values


def make_model(
    algo: str,
    env: gym.Env | VecEnv,
    hyperparams: Mapping[str, Any],
    seed: int,
    *,
    actuator_from: str | Path | None = None,
    tensorboard_log: str | None = None,
    n_envs: int = 1,
) -> BaseAlgorithm:
    """A new model of a cell, as :func:`train_cell` builds it on its training environment(s) ``env``.

    :param algo: a name of :data:`sb3_hrlmg.registry.ALGORITHMS`.
    :param env: the training environment (:func:`make_training_env`).
    :param hyperparams: constructor arguments (``make_ddpg_her``'s for ``ddpg_her``).
    :param seed: the model's seed.
    :param actuator_from: HRL-MG only: a saved model whose actuator the new model starts from.
    :param tensorboard_log: TensorBoard folder.
    :param n_envs: the cell's environments (a learner with ``n_agents``, Q-learning: its agents).
    """
    entry = get_algorithm(algo)
    kwargs = dict(hyperparams)
    if actuator_from is not None:
        kwargs["actuator_from"] = str(actuator_from)
    if n_envs != 1 and takes_argument(algo, "n_agents"):
        kwargs["n_agents"] = n_envs
    if entry.flat_goal_env:
        assert isinstance(env, gym.Env), "a flat goal-env learner trains on one environment"
    return entry.build(env, seed=seed, tensorboard_log=tensorboard_log, **kwargs)


def _training_state(model: BaseAlgorithm) -> dict[str, Any]:
    """Schedules worth tracing in a curve row: the progress remaining, HRL-MG's selector epsilon and the
    updates each goal level has made so far (``level_updates``, by level name: with the row's
    ``timesteps`` the updates per step that ``max_updates_per_step`` caps)."""
    state: dict[str, Any] = {"progress_remaining": round(float(model._current_progress_remaining), 4)}
    selector = getattr(model, "selector", None)
    if selector is not None and hasattr(selector, "exploration_rate"):
        state["selector_exploration_rate"] = round(float(selector.exploration_rate), 4)
    actuator = getattr(model, "actuator", None)
    if actuator is not None:
        state["level_updates"] = {level.name: int(level.model._n_updates) for level in actuator.levels}
    return state


#: torch's intra-op threads while a stock SB3 cell (DDPG, SAC, DQN + HER) trains and is tested: one, as
#: each learner of the hierarchies (their ``torch_num_threads=1``), so that a baseline gets the compute they
#: get. Torch's own default, a thread per core, oversubscribes a machine whose cores other runs share: on
#: the 2-core machine beside 2 busy processes, 40 SAC updates (2 x 256 units, batch 256) took 2.0-5.9 s on 2
#: threads and 1.0-1.1 s on 1 (``python benchmarks/bench_stock_threads.py --busy 2``).
STOCK_TORCH_THREADS = 1


@contextmanager
def stock_torch_threads(entry: AlgorithmEntry) -> Iterator[None]:
    """Torch on :data:`STOCK_TORCH_THREADS` threads for a stock SB3 algorithm's ``entry``, restored after;
    nothing for a hierarchy, whose ``learn`` sets its own ``torch_num_threads``."""
    if entry.hierarchical:
        yield
        return
    previous = th.get_num_threads()
    th.set_num_threads(STOCK_TORCH_THREADS)
    try:
        yield
    finally:
        th.set_num_threads(previous)


def train_cell(
    algo: str,
    env_id: str,
    env_kwargs: Mapping[str, Any],
    hyperparams: Mapping[str, Any],
    seed: int,
    protocol: BatchProtocol,
    out: str | Path,
    *,
    resume: bool = False,
    actuator_from: str | Path | None = None,
    tensorboard_log: str | None = None,
    run_args: Mapping[str, Any] | None = None,
    fault: Callable[[str], None] | None = None,
    n_envs: int = 1,
    train_env_kwargs: Mapping[str, Any] | None = None,
    training_threads: int | None = None,
) -> Path:
    """Train one seed of one cell in batches with the evaluation after each; returns the curve file.

    :param algo: a name of :data:`sb3_hrlmg.registry.ALGORITHMS`.
    :param env_id: the registered environment id.
    :param env_kwargs: its keyword arguments (``n_goals``, ...).
    :param hyperparams: constructor arguments of the algorithm (``make_ddpg_her``'s for ``ddpg_her``).
    :param seed: the seed of the model; each batch's process-wide generators, training environment (one
        environment) and test episodes are seeded from it and the batch number (:func:`seed_batch`).
    :param protocol: the batch protocol.
    :param out: the output folder (``curve_seed<seed>.jsonl`` and ``checkpoint_seed<seed>/``).
    :param resume: continue from the checkpoint in ``out`` when there is one (else start afresh).
    :param actuator_from: HRL-MG only: a saved model whose actuator the new model starts from
        (``HRLMG(actuator_from=...)``); ignored when resuming from a checkpoint, which holds it.
    :param tensorboard_log: TensorBoard folder (runs named ``seed<seed>``).
    :param run_args: what the caller was asked (recorded in every row as ``run_args``).
    :param fault: called with the name of every point between a checkpoint's writes (the tests raise
        there to simulate a kill); ``None``: :data:`sb3_hrlmg.experiments.checkpoints.fault_hook`.
    :param n_envs: training environments (a ``DummyVecEnv`` of them when more than one; see
        :func:`make_training_env`). A batch still ends after ``batch_episodes`` finished episodes,
        counted over all environments; the episodes the other environments were in go on in the next batch.
        For ``qlearning``, the agents :class:`~sb3_hrlmg.qlearning.QLearning` walks side by side in
        numpy on the one training environment's layout (its ``n_agents``; counted the same way).
    :param train_env_kwargs: keyword arguments of the training environments only, over ``env_kwargs``
        (e.g. ``{"terminate_on_fall": True}`` on the Ant); the test episodes play the task as
        ``env_kwargs`` gives it.
    :param training_threads: a hierarchy's ``training_threads`` where ``hyperparams`` give none: the
        runner's share of the cores when it trains cells side by side (``None``: the algorithm's default,
        one thread per learner up to the machine's cores). It changes no number, only the speed, so a
        resumed run takes this call's value, not its checkpoint's.
    :raises SystemExit: when ``resume`` finds a checkpoint of the old layout.
    :raises ValueError: for an unknown algorithm, or ``actuator_from`` with an algorithm that takes none.
    """
    entry = get_algorithm(algo)  # a ValueError listing the names for an unknown one
    if actuator_from is not None and not takes_argument(algo, "actuator_from"):
        raise ValueError(f"actuator_from needs algo 'hrlmg' (a selector over an actuator), got {algo!r}")
    if n_envs != 1 and not entry.multi_env:
        raise ValueError(
            f"n_envs > 1 is for {', '.join(repr(name) for name in algorithm_names(multi_env=True))}; {algo!r} "
            "trains on one environment here"
        )
    # a learner with n_agents (Q-learning) walks n_envs agents in numpy on one environment's layout
    agents = takes_argument(algo, "n_agents")
    if agents and hyperparams.get("n_agents", n_envs) != n_envs:
        raise ValueError(
            f"{algo}'s n_agents is the cell's n_envs: got n_envs={n_envs} and hyperparams n_agents="
            f"{hyperparams['n_agents']!r}; give one of them"
        )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # one run per folder and seed: a second --resume on a folder in use is refused
    with seed_lock(out, seed), stock_torch_threads(entry):
        curve_path = out / f"curve_seed{seed}.jsonl"
        checkpoint = recover_checkpoint(out, seed) if resume else None
        if resume and checkpoint is None and curve_finished(out, seed, protocol):
            # a finished run whose checkpoint is gone (a fresh clone): keep its curve, train nothing
            print(
                f"seed {seed}: finished already ({curve_path} reaches the protocol's end); nothing to resume",
                flush=True,
            )
            return curve_path
        env_kwargs = dict(env_kwargs)
        training_kwargs = {**env_kwargs, **(train_env_kwargs or {})}
        env = make_training_env(algo, env_id, training_kwargs, 1 if agents else n_envs)
        eval_env = Monitor(make_env(algo, env_id, env_kwargs))

        batch, wall_offset, rows = 0, 0.0, []
        algorithm = entry.cls
        if resume and checkpoint is None and _old_layout(out, seed):
            raise SystemExit(
                f"{out} holds a checkpoint of the old layout (checkpoint_seed{seed}.zip + buffers_seed{seed}.pkl), "
                "whose model and buffers cannot be checked against each other; --resume continues only "
                f"checkpoint_seed{seed}/ folders. Start the run again in a new --out (--evaluate-only still "
                "reads the old zip)"
            )
        legacy = False
        if checkpoint is not None:
            model, state = load_checkpoint(checkpoint, algorithm, env)
            batch, wall_offset, rows = int(state["batch"]), float(state["wall_time_s"]), list(state["rows"])
            # a run whose rows predate the planned budget goes on as it started
            legacy = predates_planned_budget(rows)
            # the curve file may be behind the checkpoint (killed before its row was appended) or hold a
            # partial line: the checkpoint's rows are the truth
            _write_atomically(curve_path, "".join(json.dumps(row) + "\n" for row in rows))
            print(f"seed {seed}: resumed at batch {batch}, {model.num_timesteps} steps", flush=True)
        else:
            model = make_model(
                algo,
                env,
                hyperparams,
                seed,
                actuator_from=actuator_from,
                tensorboard_log=tensorboard_log,
                n_envs=n_envs,
            )
            curve_path.write_text("")
        if "training_threads" not in hyperparams and hasattr(model, "training_threads"):
            model.training_threads = training_threads
        planned = None if legacy else protocol.step_bound(model_step_limit(model), n_envs)

        # every row names the code and the settings it came from
        provenance = {
            "commit": git_commit(),
            "hyperparams": resolved_hyperparameters(model),
            "run_args": dict(run_args or {}),
        }
        if "n_goals" in env_kwargs:
            n_goals = env_kwargs["n_goals"]
        elif isinstance(env, VecEnv):
            n_goals = env.get_attr("n_goals")[0] if env.has_attr("n_goals") else None
        else:
            n_goals = getattr(env.unwrapped, "n_goals", None)
        start = time.time() - wall_offset
        # max_batches 0: one row, batch 0, the model as built (a transferred actuator under a fixed selector)
        evaluation_only = protocol.max_batches == 0 and not rows
        while evaluation_only or (
            batch < protocol.max_batches and model.num_timesteps < protocol.max_steps and not protocol.converged(rows)
        ):
            finished = 0
            test_seed = seed_batch(model, seed, batch, reset_training_env=n_envs == 1 and not agents)
            if not evaluation_only:
                budget = LEGACY_BATCH_BUDGET if planned is None else planned - int(model.num_timesteps)
                if budget <= 0:
                    break
                stop = StopAfterEpisodes(protocol.batch_episodes)
                model.learn(
                    total_timesteps=budget,
                    callback=stop,
                    reset_num_timesteps=False,
                    log_interval=protocol.batch_episodes,
                    tb_log_name=f"seed{seed}",
                )
                batch, finished = batch + 1, stop.finished
            evaluation_only = False
            eval_env.reset(seed=test_seed)
            result = evaluate(model, eval_env, protocol.test_episodes)
            previous = int(rows[-1]["train_episodes"]) if rows else 0
            wall_time_s = round(time.time() - start, 1)
            row: dict[str, Any] = {
                "batch": batch,
                # each batch ends with its last episode, or (the last batch) at the step budget; with several
                # environments, episodes that end on the same step may take a batch past batch_episodes
                "train_episodes": previous + finished,
                "timesteps": model.num_timesteps,
                "planned_timesteps": planned,
                "wall_time_s": wall_time_s,
                "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
                "n_goals": n_goals,
                "n_envs": n_envs,
                **result,
                **_training_state(model),
                **provenance,
            }
            rows.append(row)
            # checkpoint first (its state holds the row), then the curve line: a run stopped in between
            # resumes after this batch and rewrites the curve file from the checkpoint's rows
            save_checkpoint(
                model, out, seed, batch=batch, wall_time_s=wall_time_s, rows=rows, planned_timesteps=planned,
                protocol=protocol, fault=fault,
            )  # fmt: skip
            _fault("checkpoint_saved", fault)
            with curve_path.open("a") as handle:
                handle.write(json.dumps(row) + "\n")
            shown = {key: value for key, value in row.items() if key not in provenance}
            print(f"seed {seed} " + " ".join(f"{key}={value}" for key, value in shown.items()), flush=True)
        if algo in FINAL_MODEL_ALGORITHMS:
            # small enough to commit beside the curve: a fresh clone can still start actuator transfer from it
            model.save(final_model_path(out, seed))
        return curve_path


# ------------------------------------------------------------------- a cell of an experiment
def cell_rows(root: str | Path, cell: Cell) -> list[dict[str, Any]]:
    """The curve rows a cell has written so far."""
    return read_learning_curves(cell_folder(root, cell)).get(f"seed{cell.seed}", [])


def adopted_source(folder: str | Path, seed: int) -> str | None:
    """The source a cell's ``adopted_seed<seed>.json`` names (its run was made outside the runner), or ``None``."""
    record = Path(folder) / f"adopted_seed{seed}.json"
    return str(json.loads(record.read_text())["source"]) if record.is_file() else None


def cell_result(root: str | Path, cell: Cell, skipped: bool = False) -> CellResult:
    """The :class:`~sb3_hrlmg.experiments.spec.CellResult` of a cell, from its folder."""
    rows = cell_rows(root, cell)
    last = rows[-1] if rows else {}
    folder = cell_folder(root, cell)
    return CellResult(
        name=cell.name,
        group=cell.group,
        seed=cell.seed,
        folder=str(folder),
        finished=is_finished(folder, cell.seed, cell.protocol),
        skipped=skipped,
        batches=len(rows),
        timesteps=int(last.get("timesteps", 0)),
        wall_time_s=float(last.get("wall_time_s", 0.0)),
        final={key: float(last[key]) for key in TABLE_METRICS if last.get(key) is not None},
        adopted_from=adopted_source(folder, cell.seed),
    )


def run_cell(cell: Cell, root: str, source_model: str | None = None, training_threads: int | None = None) -> CellResult:
    """Train a cell into ``ROOT/<cell name>``, resuming its checkpoint; a finished cell is left as it is.

    :param cell: the cell.
    :param root: the experiment's folder, ``OUT/EXPERIMENT``.
    :param source_model: the model whose actuator a cell with ``actuator_from`` starts from.
    :param training_threads: a hierarchy's ``training_threads`` where the cell's hyperparams give none
        (:func:`train_cell`).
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
        training_threads=training_threads,
    )
    return cell_result(root, cell)


__all__ = [
    "StopAfterEpisodes",
    "adopted_source",
    "cell_result",
    "cell_rows",
    "env_step_limit",
    "evaluate",
    "git_commit",
    "make_env",
    "make_model",
    "make_training_env",
    "model_step_limit",
    "resolved_hyperparameters",
    "run_cell",
    "train_cell",
]
