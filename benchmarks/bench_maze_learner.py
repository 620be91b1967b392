"""Primitive steps/s of ``HRLMG.learn`` on the maze: the learner as it was against the fast one, in one run.

The maze's environment steps in microseconds, so ``learn``'s rate there is the learners' cost. The
configurations are timed, each ``--repeats`` times in a rotated order (so that a change in the
machine's load hits all alike); the rate is the median over the repeats:

* ``before``: the learner as of commit 3d3c020: one environment, 40 updates of batch 1024 per level
  after every episode through SB3's ``DQN.train``, and numpy's BLAS left with all its threads (the
  goal-value batches of ``reachable_subgoals`` then contended with the other processes for the cores);
* ``after``: ``HRLMG("Maze2DMultiGoal-v0")``'s defaults today (``sb3_hrlmg.defaults``: fewer and
  smaller updates on the maze), the level's batched DQN update (``GoalLevel._dqn_job``) in numpy
  (``sb3_hrlmg.hierarchy.fast.dqn.numpy_dqn_updates``), the learners of a training phase in threads
  (``training_threads``: one per learner up to the cores), goal values on one BLAS thread, on
  ``--n-envs`` environments of a ``DummyVecEnv`` stepped together, with ``--hyperparams`` over the
  defaults (e.g. another ``batch_size``, or ``{"training_threads": 1}``).

All train from step ``--learning-starts`` on, so the rate includes learning. A run's first steps are
not its costliest: until the levels succeed, episodes run to their step limit and the updates per step
stay below their cap. ``--warm-steps N`` learns ``N`` steps untimed first and times the next ``--steps``
(at m = 5, 300,000 steps is past the first successes of a fig4 cell), with the schedules of a run of
``--planned-steps``. ``--against-commit REV`` times the 'after' configuration of this working tree and
of a checkout of ``REV`` (a temporary git worktree), alternately, each repeat in its own process: a
change's speed-up in one run::

    python benchmarks/bench_maze_learner.py --m 5 --warm-steps 300000 --steps 50000 \\
        --planned-steps 2000000 --repeats 3 --against-commit eb37e49

``--against-hyperparams JSON`` times the 'after' configuration with ``--hyperparams`` and with these
instead, alternately, each repeat in its own process: a setting's speed-up, such as the asynchronous
mode's (one actor process collecting while the learner trains)::

    python benchmarks/bench_maze_learner.py --m 5 --warm-steps 300000 --steps 50000 \\
        --planned-steps 2000000 --repeats 2 --hyperparams '{"n_actors": 1}' --against-hyperparams '{}'
 Prints one JSON
object with the load average beside the numbers: steps per second of wall-clock and of the
process's CPU time (on a loaded machine the latter is the steadier measure of the code's cost);
``--configurations`` picks some of them. ``--profile before`` (or another) instead runs that
configuration once under cProfile (its timed window: with ``--warm-steps``, past the first
successes) and prints where its time goes; ``--update-ms`` times one
level update alone, each way::

    python benchmarks/bench_maze_learner.py --m 5 --steps 20000 --repeats 3
    python benchmarks/bench_maze_learner.py --m 5 --steps 12000 --profile before
    python benchmarks/bench_maze_learner.py --m 5 --goal-values 200   # one goal-value batch, BLAS free / on 1 thread
    python benchmarks/bench_maze_learner.py --m 5 --update-ms 10  # ms per update: numpy / autograd
    python benchmarks/bench_maze_learner.py --m 5 --configurations after --hyperparams '{"batch_size": 64}'

``--from-checkpoint DIR`` instead times ``learn`` from a run's checkpoint (``DIR/model.zip`` and
``DIR/buffers.pkl``, copied first), on the run's own maze (``--env-kwargs``) and ``--n-envs``, once per
``--caps`` value of ``max_updates_per_step`` (``inf``: no cap) in rotated order: a trained policy's
short episodes are where per-episode updates cost the most, which a run from scratch never reaches in
``--steps``. Each repeat continues the run's schedules where the checkpoint left them (the rest of its
planned budget) and stops after ``--steps`` steps::

    python benchmarks/bench_maze_learner.py --from-checkpoint results/reproduce/fig4_room/hrlmg_m5_s0/checkpoint_seed0 \
        --env-kwargs '{"m": 5, "layout": "room"}' --caps inf 0.1 --steps 20000 --repeats 3

The other half of the issue's measure, wall-clock to 90% success at m = 5, comes from the learning
curves (``python -m sb3_hrlmg.learning_curve``, or a cell of ``python -m sb3_hrlmg.reproduce``).
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import json
import os
import pstats
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from unittest import mock

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.utils import polyak_update

import sb3_hrlmg  # (registers the environments)
from sb3_hrlmg import HRLMG
from sb3_hrlmg.experiments.protocol import git_commit
from sb3_hrlmg.hierarchy import levels
from sb3_hrlmg.hierarchy.fast import numpy_mlp

#: the learner's update settings before the maze had its own defaults
BEFORE_UPDATES = {"gradient_steps": 40, "batch_size": 1024, "training_threads": 1}

CONFIGURATIONS = ("before", "after")


def _sb3_dqn_job(level: levels.GoalLevel, gradient_steps: int, batch_size: int) -> Any:
    """A level's phase through SB3's ``DQN.train``, run at once, then the target copy and the refresh."""
    # imported here: with --against-commit this script also runs on a checkout from before the module
    from sb3_hrlmg.hierarchy.training_threads import TrainingJob

    level.model.train(gradient_steps=gradient_steps, batch_size=batch_size)
    policy = level.model.policy

    def finish(_: None) -> None:
        polyak_update(policy.q_net.parameters(), policy.q_net_target.parameters(), level.config.tau)  # type: ignore[union-attr]
        level.refresh_inference()

    return TrainingJob(compute=lambda: None, finish=finish)


def blas_unrestricted() -> contextlib.AbstractContextManager[Any]:
    """The goal values with numpy's BLAS on all its threads, as before ``numpy_mlp.single_thread_blas``."""
    return mock.patch.object(numpy_mlp, "single_thread_blas", contextlib.nullcontext)


def autograd_updates() -> contextlib.AbstractContextManager[Any]:
    """The levels' updates through autograd and the optimizer (``autograd_dqn_updates``, the path of
    the networks numpy's does not take) instead of numpy's."""
    return mock.patch.object(levels, "supports_numpy_dqn_updates", lambda network, optimizer: False)


@contextlib.contextmanager
def learner_as_before() -> Iterator[None]:
    """The learner's code paths as before: goal values with numpy's BLAS on all its threads (no
    ``numpy_mlp.single_thread_blas``) and SB3's ``DQN.train`` instead of ``GoalLevel._dqn_job``'s
    batched update (the configuration also trains the learners one after another: ``training_threads=1``)."""
    with blas_unrestricted(), mock.patch.object(levels.GoalLevel, "_dqn_job", _sb3_dqn_job):
        yield


class _TimedWindow(BaseCallback):
    """Times ``learn`` from its ``start``-th primitive step to ``start + steps`` (wall-clock and CPU), then stops it."""

    def __init__(self, start: int, steps: int, profiler: cProfile.Profile | None = None) -> None:
        super().__init__()
        self.start, self.steps = start, steps
        self.profiler = profiler  # runs within the window only (--profile with --warm-steps)
        self.begun: tuple[float, float, int, int] | None = None  # wall, CPU, steps, episodes at the start
        self.result: dict[str, float] = {}

    def _on_training_start(self) -> None:
        if self.start == 0:
            self._begin()

    def _begin(self) -> None:
        self.begun = (time.perf_counter(), time.process_time(), self.model.num_timesteps, self.model._episode_num)
        if self.profiler is not None:
            self.profiler.enable()

    def _on_step(self) -> bool:
        if self.begun is None:
            if self.model.num_timesteps >= self.start:
                self._begin()
            return True
        if self.model.num_timesteps - self.begun[2] < self.steps:
            return True
        if self.profiler is not None:
            self.profiler.disable()
        wall, cpu, steps, episodes = self.begun
        self.result = {
            "seconds": time.perf_counter() - wall,
            "cpu_seconds": time.process_time() - cpu,
            "steps": self.model.num_timesteps - steps,
            "episodes": self.model._episode_num - episodes,
        }
        return False


def rate(configuration: str, args: argparse.Namespace, profiler: cProfile.Profile | None = None) -> dict[str, Any]:
    """Train one ``configuration`` for ``args.warm_steps`` primitive steps untimed, then ``args.steps``
    timed (under ``profiler`` where given); return its steps and seconds."""
    before = configuration == "before"
    n_envs = 1 if before else args.n_envs
    env = make_vec_env("Maze2DMultiGoal-v0", n_envs=n_envs, env_kwargs={"n_goals": 2, "m": args.m}, seed=args.seed)
    kwargs: dict[str, Any] = {"learning_starts": args.learning_starts, "seed": args.seed}
    kwargs.update(BEFORE_UPDATES if before else json.loads(args.hyperparams))
    model = HRLMG(env, **kwargs)
    window = _TimedWindow(args.warm_steps, args.steps, profiler)
    with learner_as_before() if before else contextlib.nullcontext():
        # the schedules run over a run of args.planned_steps (at least the steps made here)
        model.learn(max(args.planned_steps, args.warm_steps + args.steps), callback=window)
    assert window.result, "learn ended before the timed window did"
    return {
        "n_envs": n_envs,
        "gradient_steps": model.actuator_settings.gradient_steps,
        "batch_size": model.actuator_settings.batch_size,
        **window.result,
    }


class _StopAfterSteps(BaseCallback):
    """Stops ``learn`` once the model has made ``steps`` more primitive steps than at the start."""

    def __init__(self, steps: int) -> None:
        super().__init__()
        self.steps = steps
        self.start = 0

    def _on_training_start(self) -> None:
        self.start = self.model.num_timesteps

    def _on_step(self) -> bool:
        return self.model.num_timesteps - self.start < self.steps


def checkpoint_rate(cap: float, folder: Path, args: argparse.Namespace) -> dict[str, Any]:
    """``learn`` for ``args.steps`` steps from the checkpoint in ``folder`` with ``max_updates_per_step=cap``."""
    env_kwargs = {"n_goals": 2, "m": args.m, **json.loads(args.env_kwargs)}
    env = make_vec_env("Maze2DMultiGoal-v0", n_envs=args.n_envs, env_kwargs=env_kwargs, seed=args.seed)
    model = HRLMG.load(folder / "model.zip", env=env, max_updates_per_step=cap)
    model.load_replay_buffer(folder / "buffers.pkl")
    state = json.loads((folder / "state.json").read_text())
    steps, episodes = model.num_timesteps, model._episode_num
    updates = sum(level.model._n_updates for level in model.actuator.levels)
    # the rest of the run's planned budget, as the protocol's next batch would get: the schedules go on
    budget = int(state["planned_timesteps"]) - steps
    start, start_cpu = time.perf_counter(), time.process_time()
    model.learn(budget, callback=_StopAfterSteps(args.steps), reset_num_timesteps=False)
    elapsed, elapsed_cpu = time.perf_counter() - start, time.process_time() - start_cpu
    return {
        "max_updates_per_step": str(cap),  # "inf" rather than JSON's non-standard Infinity
        "steps": model.num_timesteps - steps,
        "episodes": model._episode_num - episodes,
        "level_updates": sum(level.model._n_updates for level in model.actuator.levels) - updates,
        "selector_exploration_rate": round(float(model.selector.exploration_rate), 4),
        "seconds": elapsed,
        "cpu_seconds": elapsed_cpu,
    }


def time_from_checkpoint(args: argparse.Namespace) -> dict[str, Any]:
    """:func:`checkpoint_rate` for every ``--caps`` value, ``--repeats`` times in rotated order."""
    caps = [float(cap) for cap in args.caps]
    with tempfile.TemporaryDirectory() as temp:
        # a copy: the run the checkpoint belongs to may replace it meanwhile
        folder = Path(temp) / "checkpoint"
        shutil.copytree(args.from_checkpoint, folder)
        timings: dict[float, list[dict[str, Any]]] = {cap: [] for cap in caps}
        for repeat in range(args.repeats):
            shift = repeat % len(caps)
            for cap in caps[shift:] + caps[:shift]:
                timings[cap].append(checkpoint_rate(cap, folder, args))
    runs = {}
    for cap, results in timings.items():
        runs[str(cap)] = {
            "steps_per_second": round(statistics.median(r["steps"] / r["seconds"] for r in results), 1),
            "cpu_steps_per_second": round(statistics.median(r["steps"] / r["cpu_seconds"] for r in results), 1),
            "mean_episode_length": round(statistics.median(r["steps"] / max(r["episodes"], 1) for r in results), 1),
            "level_updates_per_step": round(statistics.median(r["level_updates"] / r["steps"] for r in results), 3),
            "repeats": results,
        }
    return {
        "benchmark": "bench_maze_learner --from-checkpoint",
        "checkpoint": str(args.from_checkpoint),
        "env_kwargs": {"n_goals": 2, "m": args.m, **json.loads(args.env_kwargs)},
        "n_envs": args.n_envs,
        "steps": args.steps,
        "commit": git_commit(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "runs": runs,
        "note": args.note,
    }


def _rate_in(tree: Path, args: argparse.Namespace, hyperparams: str | None = None) -> dict[str, Any]:
    """One repeat of the 'after' configuration in a subprocess that imports the package from ``tree``,
    with ``hyperparams`` (JSON) instead of ``args.hyperparams`` where given."""
    command = [sys.executable, str(Path(__file__).resolve()), "--configurations", "after", "--repeats", "1"]
    for option in ("m", "n_envs", "steps", "learning_starts", "seed", "warm_steps", "planned_steps"):
        command += [f"--{option.replace('_', '-')}", str(getattr(args, option))]
    command += ["--hyperparams", args.hyperparams if hyperparams is None else hyperparams]
    environment = {**os.environ, "PYTHONPATH": str(tree)}
    done = subprocess.run(command, cwd=tree, env=environment, capture_output=True, text=True, check=True)
    result = json.loads(done.stdout)
    return {**result["runs"]["after"], "commit": result["commit"], "package": result["package"]}


def _alternate(variants: dict[str, tuple[Path, str]], args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """Time each variant (``name -> (tree, hyperparams JSON)``) ``args.repeats`` times in rotated order,
    each repeat in its own process (:func:`_rate_in`); the medians per variant."""
    timings: dict[str, list[dict[str, Any]]] = {name: [] for name in variants}
    order = list(variants)
    for repeat in range(args.repeats):
        shift = repeat % len(order)
        for name in order[shift:] + order[:shift]:
            tree, hyperparams = variants[name]
            timings[name].append(_rate_in(tree, args, hyperparams))
    return {
        name: {
            "commit": results[0]["commit"],
            "package": results[0]["package"],
            "hyperparams": json.loads(variants[name][1]),
            "steps_per_second": round(statistics.median(r["steps_per_second"] for r in results), 1),
            "steps_per_second_per_repeat": [r["steps_per_second"] for r in results],
            "steps_per_cpu_second": round(statistics.median(r["steps_per_cpu_second"] for r in results), 1),
            "steps_per_cpu_second_per_repeat": [r["steps_per_cpu_second"] for r in results],
        }
        for name, results in timings.items()
    }


def _comparison(kind: str, runs: dict[str, dict[str, Any]], args: argparse.Namespace) -> dict[str, Any]:
    """The JSON record of two variants timed by :func:`_alternate`: the first's speed-up over the second."""
    first, second = list(runs)
    return {
        "benchmark": f"bench_maze_learner {kind}",
        "arguments": vars(args),
        "cpu_count": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "runs": runs,
        "speedup": {
            "wall": round(runs[first]["steps_per_second"] / runs[second]["steps_per_second"], 2),
            "cpu": round(runs[first]["steps_per_cpu_second"] / runs[second]["steps_per_cpu_second"], 2),
        },
        # with n_actors the actors' CPU is not the timing process's: its CPU rate then counts the learner's only
        "cpu_note": "steps_per_cpu_second counts the timing process's CPU only (not its actor processes')",
        "note": args.note,
    }


def compare_commit(args: argparse.Namespace) -> dict[str, Any]:
    """The 'after' configuration of this working tree against a checkout of ``args.against_commit``
    (a git worktree, removed after), ``args.repeats`` times each in rotated order, each repeat in its
    own process: the same script and settings, only the package's code differs."""
    here = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as temp:
        tree = Path(temp) / "tree"
        git = ["git", "-C", str(here), "worktree"]
        subprocess.run([*git, "add", "--detach", str(tree), args.against_commit], check=True, capture_output=True)
        try:
            # the package's folders kept at the repository's top level (setup.cfg's package_dir)
            for name in ("envs", "zoo_configs"):
                link = tree / "sb3_hrlmg" / name
                if not link.exists():
                    link.symlink_to(Path("..") / name)
            runs = _alternate({"working_tree": (here, args.hyperparams), "against": (tree, args.hyperparams)}, args)
        finally:
            subprocess.run([*git, "remove", "--force", str(tree)], check=False, capture_output=True)
    return _comparison("--against-commit", runs, args)


def compare_hyperparams(args: argparse.Namespace) -> dict[str, Any]:
    """The 'after' configuration of this working tree with ``--hyperparams`` against the same with
    ``--against-hyperparams``, ``args.repeats`` times each in rotated order, each repeat in its own
    process: one setting's speed-up (the asynchronous mode's, ``{"n_actors": 1}``) in one run."""
    here = Path(__file__).resolve().parents[1]
    variants = {"hyperparams": (here, args.hyperparams), "against_hyperparams": (here, args.against_hyperparams)}
    return _comparison("--against-hyperparams", _alternate(variants, args), args)


def time_updates(args: argparse.Namespace) -> dict[str, Any]:
    """CPU milliseconds per update of each level's ``_train_dqn`` (the maze's defaults: ``gradient_steps``
    updates of ``batch_size``, with ``--hyperparams`` over them) on its two paths, numpy's
    (``numpy_dqn_updates``, the CPU's) and autograd's (``autograd_dqn_updates``, the other networks'),
    in alternating rounds of ``args.update_ms`` training phases; torch on one thread, as in ``learn``. A
    phase includes its shared work (drawing the minibatches, the TD targets), as in ``learn``."""
    env = make_vec_env("Maze2DMultiGoal-v0", n_envs=args.n_envs, env_kwargs={"n_goals": 2, "m": args.m}, seed=args.seed)
    model = HRLMG(env, **{**json.loads(args.hyperparams), "seed": args.seed, "learning_starts": 10**9})
    model.learn(args.learning_starts)  # fills the buffers, no updates
    settings = model.actuator_settings
    gradient_steps, batch_size = settings.gradient_steps, settings.batch_size
    assert gradient_steps is not None and batch_size is not None  # resolved from the defaults
    threads = th.get_num_threads()
    th.set_num_threads(settings.torch_num_threads or threads)
    timings: dict[str, dict[str, list[float]]] = {}
    try:
        for name, level in model._goal_levels().items():
            timings[name] = {"numpy": [], "autograd": []}
            for _ in range(3):
                for path, paths in timings[name].items():
                    with autograd_updates() if path == "autograd" else contextlib.nullcontext():
                        start = time.process_time()
                        for _ in range(args.update_ms):
                            level._train_dqn(gradient_steps, batch_size)
                        updates = args.update_ms * gradient_steps
                        paths.append((time.process_time() - start) / updates * 1e3)
    finally:
        th.set_num_threads(threads)
    return {
        "benchmark": "bench_maze_learner --update-ms",
        "m": args.m,
        "gradient_steps": gradient_steps,
        "batch_size": batch_size,
        "load_average_1min": round(os.getloadavg()[0], 2),
        "cpu_ms_per_update_median": {
            name: {path: round(statistics.median(values), 3) for path, values in paths.items()}
            for name, paths in timings.items()
        },
        "cpu_ms_per_update_per_round": {
            name: {path: [round(value, 3) for value in values] for path, values in paths.items()}
            for name, paths in timings.items()
        },
        "note": args.note,
    }


def time_goal_values(args: argparse.Namespace) -> dict[str, Any]:
    """Mean milliseconds of one ``reachable_cells`` call (all free cells through the bottom level's
    numpy network) with numpy's BLAS on all its threads and on one, in alternating rounds."""
    env = make_vec_env("Maze2DMultiGoal-v0", n_envs=1, env_kwargs={"n_goals": 2, "m": args.m}, seed=args.seed)
    model = HRLMG(env, seed=args.seed)
    state = env.reset()["observation"][0]  # type: ignore[index]
    timings: dict[str, list[float]] = {"all_threads": [], "one_thread": []}
    for _ in range(3):
        for name in timings:
            with blas_unrestricted() if name == "all_threads" else contextlib.nullcontext():
                start = time.perf_counter()
                for _ in range(args.goal_values):
                    model.actuator.reachable_cells(model.actuator.n_levels - 1, state)
                timings[name].append((time.perf_counter() - start) / args.goal_values * 1e3)
    cells = model.actuator.levels[-1].subgoal_cells
    return {
        "benchmark": "bench_maze_learner --goal-values",
        "m": args.m,
        "cells": 0 if cells is None else len(cells),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "ms_per_call_median": {name: round(statistics.median(values), 3) for name, values in timings.items()},
        "note": args.note,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--m", type=int, default=5, help="the maze's size parameter (n = 11 + 2 m)")
    parser.add_argument("--n-envs", type=int, default=8, help="environments of the 'after' configuration")
    parser.add_argument("--steps", type=int, default=20_000, help="primitive steps per run (all envs together)")
    parser.add_argument("--learning-starts", type=int, default=2_000)
    parser.add_argument(
        "--warm-steps",
        type=int,
        default=0,
        help="steps learnt untimed before the timed ones: a run past its first successes (e.g. 300000 at m = 5), "
        "where short episodes bring the updates to their cap, instead of a run's first steps",
    )
    parser.add_argument(
        "--planned-steps", type=int, default=0, help="the run's budget the schedules follow (at least the steps made)"
    )
    parser.add_argument(
        "--against-commit",
        default=None,
        help="instead: the 'after' configuration of this working tree and of a checkout of this commit, "
        "alternately in subprocesses (the same script, the other package): the learner before and after a change",
    )
    parser.add_argument(
        "--against-hyperparams",
        default=None,
        help="instead: the 'after' configuration with --hyperparams and with these (JSON), alternately in "
        "subprocesses: a setting's speed-up, e.g. --hyperparams '{\"n_actors\": 1}' --against-hyperparams '{}'",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="runs of every configuration, in rotated order")
    parser.add_argument("--note", default="", help="free text stored with the result (e.g. the machine's state)")
    parser.add_argument(
        "--hyperparams", default="{}", help="JSON dict of HRLMG arguments over the defaults (the after configurations)"
    )
    parser.add_argument(
        "--goal-values", type=int, default=0, help="instead: time this many goal-value batches (one per free cell)"
    )
    parser.add_argument(
        "--update-ms", type=int, default=0, help="instead: time this many training phases of each level, both paths"
    )
    parser.add_argument("--profile", choices=CONFIGURATIONS, default=None, help="profile one configuration")
    parser.add_argument(
        "--from-checkpoint", type=Path, default=None, help="instead: time learn from this checkpoint folder"
    )
    parser.add_argument(
        "--caps", nargs="+", default=["inf", "0.1"], help="--from-checkpoint: max_updates_per_step values"
    )
    parser.add_argument(
        "--env-kwargs", default="{}", help="--from-checkpoint: JSON maze kwargs of the run (over n_goals 2, --m)"
    )
    parser.add_argument(
        "--configurations", nargs="+", choices=CONFIGURATIONS, default=list(CONFIGURATIONS), help="those to time"
    )
    args = parser.parse_args()

    if args.against_commit is not None:
        print(json.dumps(compare_commit(args), indent=2))
        return
    if args.against_hyperparams is not None:
        print(json.dumps(compare_hyperparams(args), indent=2))
        return
    if args.from_checkpoint is not None:
        print(json.dumps(time_from_checkpoint(args), indent=2))
        return
    if args.goal_values:
        print(json.dumps(time_goal_values(args), indent=2))
        return
    if args.update_ms:
        print(json.dumps(time_updates(args), indent=2))
        return
    if args.profile:
        # the timed window only: with --warm-steps, a run past its first successes
        profiler = cProfile.Profile()
        result = rate(args.profile, args, profiler)
        print(f"profiled window: {result['steps']} steps in {result['seconds']:.1f} s (under cProfile)")
        pstats.Stats(profiler).sort_stats("cumulative").print_stats(40)
        return
    configurations = list(args.configurations)
    timings: dict[str, list[dict[str, Any]]] = {name: [] for name in configurations}
    for repeat in range(args.repeats):
        shift = repeat % len(configurations)
        for name in configurations[shift:] + configurations[:shift]:
            timings[name].append(rate(name, args))
    runs = {}
    for name, results in timings.items():
        rates = [result["steps"] / result["seconds"] for result in results]
        cpu_rates = [result["steps"] / result["cpu_seconds"] for result in results]
        runs[name] = {
            **{key: results[0][key] for key in ("n_envs", "gradient_steps", "batch_size", "steps", "episodes")},
            "steps_per_second": round(statistics.median(rates), 1),
            "steps_per_second_per_repeat": [round(value, 1) for value in rates],
            "steps_per_cpu_second": round(statistics.median(cpu_rates), 1),
            "steps_per_cpu_second_per_repeat": [round(value, 1) for value in cpu_rates],
        }
    # "after" against each other configuration timed, by wall-clock and by CPU time
    speedup = {
        f"after/{name}": {
            "wall": round(runs["after"]["steps_per_second"] / runs[name]["steps_per_second"], 2),
            "cpu": round(runs["after"]["steps_per_cpu_second"] / runs[name]["steps_per_cpu_second"], 2),
        }
        for name in configurations
        if name != "after" and "after" in runs
    }
    print(
        json.dumps(
            {
                "benchmark": "bench_maze_learner",
                "arguments": vars(args),
                "commit": git_commit(),
                "package": str(Path(sb3_hrlmg.__file__).resolve().parent),
                "cpu_count": os.cpu_count(),
                "load_average_1min": round(os.getloadavg()[0], 2),
                "runs": runs,
                "speedup": speedup,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
