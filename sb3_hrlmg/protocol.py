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
batch (see :func:`save_checkpoint`): ``model.zip`` (the model, loadable by ``HRLMG.load`` and the other
scripts), ``buffers.pkl`` (its replay buffers; absent for the tabular Q-learning, which has none) and
``state.json`` (the batch number, the step and episode counters, the wall-clock offset, the buffer sizes,
the planned budget and the curve rows up to that batch). A run killed at any point resumes from the last
complete checkpoint: the curve file is rewritten from the checkpoint's rows, and the model's counters and
buffer sizes are checked against its state.

Every batch's ``learn`` gets the rest of the run's planned budget, ``min(max_steps, max_batches x
batch_episodes x episode step limit)`` primitive steps, so that the schedules that follow the training
progress (HRL-MG's selector epsilon, ``selector_exploration_fraction``; learning-rate schedules; the
Q-learning's epsilon) follow the run's progress. A batch ends at its last episode, or at the budget
(``max_steps``) when that comes first. Runs checkpointed before the planned budget existed (rows without
``planned_timesteps``) keep the old behaviour when resumed: ``learn(10**12)`` per batch, under which the
schedules stay at their start.

Example::

    from sb3_hrlmg.protocol import BatchProtocol, train_cell

    train_cell("hrlmg", "PointMultiGoal-v0", {"n_goals": 2}, {}, seed=0,
               protocol=BatchProtocol(batch_episodes=50, test_episodes=50, max_batches=20), out="runs/point2")
"""

from __future__ import annotations

import inspect
import json
import os
import resource
import shutil
import subprocess
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import DDPG
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.baselines.her import FlatGoalEnv, make_ddpg_her
from sb3_hrlmg.evaluation import episode_metrics, run_episodes
from sb3_hrlmg.hac import HAC
from sb3_hrlmg.hierarchy.option_env import episode_step_limit
from sb3_hrlmg.hrlmg import HRLMG
from sb3_hrlmg.qlearning import QLearning

#: the algorithms of the protocol, by name; "ddpg_her" is stock SB3 DDPG + HER on the flat goal-env view
#: (its environments are wrapped in ``FlatGoalEnv``), "qlearning" the tabular baseline of the maze
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"hrlmg": HRLMG, "hac": HAC, "ddpg_her": DDPG, "qlearning": QLearning}

#: the ``learn`` budget of every batch of a run checkpointed before the planned budget existed
LEGACY_BATCH_BUDGET = 10**12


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


def make_env(algo: str, env_id: str, env_kwargs: Mapping[str, Any]) -> gym.Env:
    """The environment ``algo`` trains on: ``gym.make(env_id, **env_kwargs)``, flat for ``ddpg_her``."""
    env = gym.make(env_id, **env_kwargs)
    return FlatGoalEnv(env) if algo == "ddpg_her" else env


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


def evaluate(model: BaseAlgorithm, env: gym.Env, n_episodes: int) -> dict[str, float]:
    """Deterministic test episodes (the hierarchy's state carried, the environment's random stream
    continued): the numbers of :func:`sb3_hrlmg.evaluation.episode_metrics` (success rate, goals
    reached and their fraction, episode and path length, and where they apply ``fell_over_rate`` and
    the nearest-first order rates)."""
    return episode_metrics(run_episodes(model, env, n_episodes, deterministic=True))


def git_commit() -> str:
    """The repository's commit, with ``-dirty`` when tracked files outside ``results/`` differ from it
    (``unknown`` outside git).

    Results are data, not code: the curve files of runs still going (tracked once a partial run was
    committed) would otherwise mark every run launched beside them dirty.
    """
    root = Path(__file__).resolve().parent.parent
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

    :param algo: a key of :data:`ALGORITHMS`.
    :param env: the training environment (:func:`make_training_env`).
    :param hyperparams: constructor arguments (``make_ddpg_her``'s for ``ddpg_her``).
    :param seed: the model's seed.
    :param actuator_from: HRL-MG only: a saved model whose actuator the new model starts from.
    :param tensorboard_log: TensorBoard folder.
    :param n_envs: the cell's environments (Q-learning: its agents, ``n_agents``).
    """
    kwargs = dict(hyperparams)
    if actuator_from is not None:
        kwargs["actuator_from"] = str(actuator_from)
    if algo == "qlearning" and n_envs != 1:
        kwargs["n_agents"] = n_envs
    if algo == "ddpg_her":
        assert isinstance(env, gym.Env), "n_envs is 1 for ddpg_her"
        return make_ddpg_her(env, seed=seed, tensorboard_log=tensorboard_log, **kwargs)
    return ALGORITHMS[algo](env, seed=seed, tensorboard_log=tensorboard_log, **kwargs)  # type: ignore[call-arg,arg-type]


def _training_state(model: BaseAlgorithm) -> dict[str, float]:
    """Schedules worth tracing in a curve row: the progress remaining and HRL-MG's selector epsilon."""
    state = {"progress_remaining": round(float(model._current_progress_remaining), 4)}
    selector = getattr(model, "selector", None)
    if selector is not None and hasattr(selector, "exploration_rate"):
        state["selector_exploration_rate"] = round(float(selector.exploration_rate), 4)
    return state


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
) -> Path:
    """Train one seed of one cell in batches with the evaluation after each; returns the curve file.

    :param algo: a key of :data:`ALGORITHMS`.
    :param env_id: the registered environment id.
    :param env_kwargs: its keyword arguments (``n_goals``, ...).
    :param hyperparams: constructor arguments of the algorithm (``make_ddpg_her``'s for ``ddpg_her``).
    :param seed: the seed of the model; the test environment is seeded with ``10_000 + seed``.
    :param protocol: the batch protocol.
    :param out: the output folder (``curve_seed<seed>.jsonl`` and ``checkpoint_seed<seed>/``).
    :param resume: continue from the checkpoint in ``out`` when there is one (else start afresh).
    :param actuator_from: HRL-MG only: a saved model whose actuator the new model starts from
        (``HRLMG(actuator_from=...)``); ignored when resuming from a checkpoint, which holds it.
    :param tensorboard_log: TensorBoard folder (runs named ``seed<seed>``).
    :param run_args: what the caller was asked (recorded in every row as ``run_args``).
    :param fault: called with the name of every point between a checkpoint's writes (the tests raise
        there to simulate a kill); ``None``: the module's :data:`fault_hook`.
    :param n_envs: training environments (a ``DummyVecEnv`` of them when more than one; see
        :func:`make_training_env`). A batch still ends after ``batch_episodes`` finished episodes,
        counted over all environments; the episodes the other environments were in go on in the next batch.
        For ``qlearning``, the agents :class:`~sb3_hrlmg.qlearning.QLearning` walks side by side in
        numpy on the one training environment's layout (its ``n_agents``; counted the same way).
    :param train_env_kwargs: keyword arguments of the training environments only, over ``env_kwargs``
        (e.g. ``{"terminate_on_fall": True}`` on the Ant); the test episodes play the task as
        ``env_kwargs`` gives it.
    :raises SystemExit: when ``resume`` finds a checkpoint of the old layout.
    :raises ValueError: for an unknown algorithm, or ``actuator_from`` with another algorithm than HRL-MG.
    """
    if algo not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {algo!r}: choose one of {sorted(ALGORITHMS)}")
    if actuator_from is not None and algo != "hrlmg":
        raise ValueError(f"actuator_from needs algo 'hrlmg' (a selector over an actuator), got {algo!r}")
    if n_envs != 1 and algo not in ("hrlmg", "hac", "qlearning"):
        raise ValueError(
            f"n_envs > 1 is for the hierarchies ('hrlmg', 'hac') and 'qlearning'; {algo!r} trains on one "
            "environment here"
        )
    if algo == "qlearning" and hyperparams.get("n_agents", n_envs) != n_envs:
        raise ValueError(
            f"qlearning's n_agents is the cell's n_envs: got n_envs={n_envs} and hyperparams n_agents="
            f"{hyperparams['n_agents']!r}; give one of them"
        )
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    curve_path = out / f"curve_seed{seed}.jsonl"
    checkpoint = recover_checkpoint(out, seed) if resume else None
    if resume and checkpoint is None and curve_finished(out, seed, protocol):
        # a finished run whose checkpoint is gone (a fresh clone): keep its curve, train nothing
        print(f"seed {seed}: finished already ({curve_path} reaches the protocol's end); nothing to resume", flush=True)
        return curve_path
    env_kwargs = dict(env_kwargs)
    # Q-learning's n_envs are agents in numpy on one environment's layout (QLearning's n_agents)
    training_kwargs = {**env_kwargs, **(train_env_kwargs or {})}
    env = make_training_env(algo, env_id, training_kwargs, 1 if algo == "qlearning" else n_envs)
    eval_env = Monitor(make_env(algo, env_id, env_kwargs))
    eval_env.reset(seed=10_000 + seed)

    batch, wall_offset, rows = 0, 0.0, []
    algorithm = ALGORITHMS[algo]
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
        legacy = bool(rows) and "planned_timesteps" not in rows[0]
        # the curve file may be behind the checkpoint (killed before its row was appended) or hold a
        # partial line: the checkpoint's rows are the truth
        _write_atomically(curve_path, "".join(json.dumps(row) + "\n" for row in rows))
        print(f"seed {seed}: resumed at batch {batch}, {model.num_timesteps} steps", flush=True)
    else:
        model = make_model(
            algo, env, hyperparams, seed, actuator_from=actuator_from, tensorboard_log=tensorboard_log, n_envs=n_envs
        )
        curve_path.write_text("")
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


def read_state(out: str | Path, seed: int) -> dict[str, Any] | None:
    """The ``state.json`` of a seed's last complete checkpoint (without changing anything on disk), or ``None``."""
    final = checkpoint_dir(Path(out), seed)
    for folder in (final, _sibling(final, ".old")):
        if (folder / STATE_FILE).exists():
            state: dict[str, Any] = json.loads((folder / STATE_FILE).read_text())
            return state
    return None


#: the algorithms whose finished runs also save ``final_model_seed<seed>.zip`` (the hierarchies, whose
#: actuators other runs start from: a few MB). Q-learning's tables grow with the maze squared (about
#: 150 MB at m = 19 with 2 goals), too large to keep beside every curve.
FINAL_MODEL_ALGORITHMS = ("hrlmg", "hac")


def final_model_path(out: str | Path, seed: int) -> Path:
    """Where a finished run keeps its final model without buffers: ``OUT/final_model_seed<seed>.zip``."""
    return Path(out) / f"final_model_seed{seed}.zip"


def curve_finished(out: str | Path, seed: int, protocol: BatchProtocol) -> bool:
    """Whether the curve file in ``out`` reaches the end of ``protocol`` (all batches, the step budget, or
    the convergence streak).

    The curve files are what a repository keeps of a run (the checkpoints, with their replay buffers, are
    too large to commit), so a fresh clone knows a run is finished from its curve alone.
    """
    path = Path(out) / f"curve_seed{seed}.jsonl"
    if not path.is_file():
        return False
    rows: list[dict[str, Any]] = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:  # a partial last line: the run was killed while writing it
            break
    if not rows:
        return False
    last = rows[-1]
    return (
        int(last.get("batch", 0)) >= protocol.max_batches
        or int(last.get("timesteps", 0)) >= protocol.max_steps
        or protocol.converged(rows)
    )


def is_finished(out: str | Path, seed: int, protocol: BatchProtocol) -> bool:
    """Whether the run in ``out`` has run ``protocol`` to its end (all batches, the step budget, or the
    convergence streak): by
    its checkpoint or, where there is none (a fresh clone keeps the curves only), by its curve file."""
    state = read_state(out, seed)
    if state is None:
        return curve_finished(out, seed, protocol)
    return (
        int(state["batch"]) >= protocol.max_batches
        or int(state["num_timesteps"]) >= protocol.max_steps
        or protocol.converged(state.get("rows", []))
    )


# ------------------------------------------------------------------- checkpoints
#: files of a checkpoint folder; ``state.json`` is written last, so a folder holding it is complete
MODEL_FILE, BUFFERS_FILE, STATE_FILE = "model.zip", "buffers.pkl", "state.json"
#: version of ``state.json``'s layout
STATE_FORMAT = 1

#: called with the name of each point between the writes of a checkpoint (``"model"``, ``"buffers"``,
#: ``"state"``, ``"aside"``, ``"renamed"``, ``"checkpoint_saved"``): the tests raise there to simulate
#: a run killed at that point
fault_hook: Callable[[str], None] | None = None


def _fault(point: str, fault: Callable[[str], None] | None = None) -> None:
    hook = fault if fault is not None else fault_hook
    if hook is not None:
        hook(point)


def checkpoint_dir(out: Path, seed: int) -> Path:
    """The checkpoint folder of a seed: ``OUT/checkpoint_seed<seed>``."""
    return Path(out) / f"checkpoint_seed{seed}"


def _sibling(folder: Path, suffix: str) -> Path:
    return folder.with_name(folder.name + suffix)


def _old_layout(out: Path, seed: int) -> bool:
    return (Path(out) / f"checkpoint_seed{seed}.zip").is_file()


def buffer_sizes(model: BaseAlgorithm) -> dict[str, int]:
    """The number of transitions in each of the model's replay buffers, by name."""
    named = getattr(model, "_named_buffers", None)  # the package's hierarchies hold several
    buffers = named() if named is not None else {"replay_buffer": getattr(model, "replay_buffer", None)}
    return {name: int(buffer.size()) for name, buffer in buffers.items() if buffer is not None}


def _fsync(path: Path) -> None:
    # a process killed after os.replace keeps the renamed data; fsync makes it survive a power cut too
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_atomically(path: Path, text: str) -> None:
    temporary = _sibling(path, ".tmp")
    temporary.write_text(text)
    os.replace(temporary, path)


def save_checkpoint(
    model: BaseAlgorithm,
    out: Path,
    seed: int,
    batch: int,
    wall_time_s: float,
    rows: list[dict[str, Any]],
    planned_timesteps: int | None = None,
    protocol: BatchProtocol | None = None,
    fault: Callable[[str], None] | None = None,
) -> Path:
    """Write the model, its replay buffers and the run's state as one unit, ``OUT/checkpoint_seed<seed>/``.

    The folder is written aside as ``checkpoint_seed<seed>.tmp/`` (``state.json`` last), then swapped in
    with renames, each atomic: the old folder to ``checkpoint_seed<seed>.old/``, the new one into place,
    then the old one deleted. Killed at any point, the disk holds one complete checkpoint that
    :func:`recover_checkpoint` finds: before the first rename the old folder is in place (a ``.tmp``
    beside it is discarded); between the renames only ``.old`` (complete) and ``.tmp`` (complete too,
    but ``.old`` is taken, to keep the rule simple) exist; after the second the new folder is in place.

    :param model: the model after ``batch`` batches.
    :param out: the run's output folder.
    :param seed: the seed of the run.
    :param batch: the batches trained so far.
    :param wall_time_s: the run's wall-clock time so far (resumed runs continue from it).
    :param rows: the curve rows of batches ``1 .. batch``, stored so that resuming can rewrite the curve.
    :param planned_timesteps: the run's planned budget (``None``: a run that predates it).
    :param protocol: the protocol the run follows (recorded).
    :param fault: the fault hook (see :func:`train_cell`).
    :return: the checkpoint folder.
    """
    final = checkpoint_dir(out, seed)
    recover_checkpoint(out, seed)  # leftovers of an earlier kill, before they are reused
    temporary, aside = _sibling(final, ".tmp"), _sibling(final, ".old")
    shutil.rmtree(temporary, ignore_errors=True)
    temporary.mkdir(parents=True)
    model.save(temporary / MODEL_FILE)
    _fault("model", fault)
    written = [MODEL_FILE]
    if hasattr(model, "save_replay_buffer"):  # the tabular Q-learning has no buffer
        model.save_replay_buffer(temporary / BUFFERS_FILE)
        written.append(BUFFERS_FILE)
    _fault("buffers", fault)
    state = {
        "format": STATE_FORMAT,
        "seed": seed,
        "batch": batch,
        "num_timesteps": int(model.num_timesteps),
        "episodes": int(model._episode_num),
        "wall_time_s": float(wall_time_s),
        "buffer_sizes": buffer_sizes(model),
        "planned_timesteps": planned_timesteps,
        "protocol": None if protocol is None else asdict(protocol),
        "rows": rows,
    }
    (temporary / STATE_FILE).write_text(json.dumps(state))
    for name in (*written, STATE_FILE):
        _fsync(temporary / name)
    _fsync(temporary)
    _fault("state", fault)
    if final.exists():
        os.replace(final, aside)
        _fault("aside", fault)
    os.replace(temporary, final)
    _fsync(final.parent)
    _fault("renamed", fault)
    shutil.rmtree(aside, ignore_errors=True)
    return final


def recover_checkpoint(out: Path, seed: int) -> Path | None:
    """Put the last complete checkpoint of a seed in place after a kill during :func:`save_checkpoint`.

    :return: the checkpoint folder, or ``None`` when there is none (a ``.tmp`` folder alone is a first
        checkpoint that was never completed, and is discarded).
    """
    final = checkpoint_dir(out, seed)
    temporary, aside = _sibling(final, ".tmp"), _sibling(final, ".old")
    if not final.exists() and (aside / STATE_FILE).exists():
        os.replace(aside, final)  # killed between the two renames: the previous checkpoint is complete
    shutil.rmtree(temporary, ignore_errors=True)
    shutil.rmtree(aside, ignore_errors=True)
    return final if (final / STATE_FILE).exists() else None


def has_checkpoint(out: str | Path, seed: int) -> bool:
    """Whether a seed has a checkpoint a resumed run would continue from, without changing anything on
    disk: a complete ``checkpoint_seed<seed>/`` folder, one set aside by a kill between renames, or the
    old layout's zip (which a resume refuses, naming it).

    A fresh clone keeps a stopped run's curve but not its checkpoint (gitignored): that run starts again.
    """
    return read_state(out, seed) is not None or _old_layout(Path(out), seed)


def find_checkpoint_model(out: Path, seed: int) -> Path:
    """The model file of a seed's last complete checkpoint, without changing anything on disk: the
    folder's ``model.zip``, the one set aside by a kill between renames, or the old layout's zip.

    :raises FileNotFoundError: naming the folder, when there is none.
    """
    final = checkpoint_dir(out, seed)
    for folder in (final, _sibling(final, ".old")):
        if (folder / STATE_FILE).exists():
            return folder / MODEL_FILE
    if _old_layout(out, seed):
        return Path(out) / f"checkpoint_seed{seed}.zip"
    if final_model_path(out, seed).is_file():
        return final_model_path(out, seed)
    raise FileNotFoundError(
        f"no checkpoint of seed {seed} in {out}: expected {final / MODEL_FILE} (or a finished run's "
        f"{final_model_path(out, seed).name})"
    )


def load_checkpoint(
    folder: Path, algorithm: type[BaseAlgorithm], env: gym.Env | VecEnv
) -> tuple[BaseAlgorithm, dict[str, Any]]:
    """Load a checkpoint folder's model and buffers, and check them against its state.

    :raises RuntimeError: when the model's step or episode counter, or a buffer's size, differs from
        the state's (the files do not belong together).
    """
    state = json.loads((folder / STATE_FILE).read_text())
    if state.get("format") != STATE_FORMAT:
        raise RuntimeError(f"{folder / STATE_FILE}: unknown checkpoint format {state.get('format')!r}")
    model = algorithm.load(folder / MODEL_FILE, env=env)
    if (folder / BUFFERS_FILE).exists():
        model.load_replay_buffer(folder / BUFFERS_FILE)  # type: ignore[attr-defined]
    found = {"num_timesteps": int(model.num_timesteps), "episodes": int(model._episode_num)}
    found.update({f"buffer {name}": size for name, size in buffer_sizes(model).items()})
    expected = {"num_timesteps": int(state["num_timesteps"]), "episodes": int(state["episodes"])}
    expected.update({f"buffer {name}": int(size) for name, size in state["buffer_sizes"].items()})
    rows, batch = state["rows"], int(state["batch"])
    # batch 0: the one row of a run with max_batches 0 (the model tested as built)
    numbering = list(range(1, batch + 1)) if batch else [0]
    if found != expected or [row["batch"] for row in rows] != numbering:
        differences = ", ".join(
            f"{key}: {found.get(key)} loaded, {expected.get(key)} recorded"
            for key in sorted(set(found) | set(expected))
            if found.get(key) != expected.get(key)
        )
        raise RuntimeError(
            f"checkpoint {folder} is inconsistent ({differences or 'its rows do not number 1..batch'}): "
            "its files do not belong together. Delete the folder to start the seed again, or evaluate "
            f"{folder / MODEL_FILE} alone with --evaluate-only"
        )
    return model, state


__all__ = [
    "ALGORITHMS",
    "FINAL_MODEL_ALGORITHMS",
    "BatchProtocol",
    "StopAfterEpisodes",
    "buffer_sizes",
    "checkpoint_dir",
    "curve_finished",
    "env_step_limit",
    "evaluate",
    "final_model_path",
    "find_checkpoint_model",
    "is_finished",
    "load_checkpoint",
    "make_env",
    "make_model",
    "make_training_env",
    "model_step_limit",
    "read_state",
    "recover_checkpoint",
    "resolved_hyperparameters",
    "save_checkpoint",
    "train_cell",
]
