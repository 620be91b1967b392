"""Learning curves in the paper's protocol: batches of training episodes, each followed by test episodes.

After every batch of ``--batch-episodes`` training episodes the model is evaluated deterministically on
``--test-episodes`` episodes of a separate environment; one JSON line per batch is appended to
``OUT/curve_seed<seed>.jsonl`` (success rate, goals reached, episode length, primitive steps, wall-clock
time, peak memory, and the commit, hyperparameters and arguments of the run), and the run is checkpointed,
so a stopped run resumes with ``--resume`` where it stopped.

The checkpoint of a seed is one folder, ``OUT/checkpoint_seed<seed>/``, replaced as a whole after every
batch (see :func:`save_checkpoint`): ``model.zip`` (the model, loadable by ``HRLMG.load`` and the other
scripts), ``buffers.pkl`` (its replay buffers) and ``state.json`` (the batch number, the step and
episode counters, the wall-clock offset, the buffer sizes and the curve rows up to that batch). A run
killed at any point resumes from the last complete checkpoint: the curve file is rewritten from the
checkpoint's rows, and the model's counters and buffer sizes are checked against its state.

Example (the README's numbers)::

    python benchmarks/learning_curve.py --env PointMultiGoal-v0 --n-goals 2 --seeds 0 1 2 \\
        --max-steps 300000 --batch-episodes 50 --test-episodes 50 --out results/point2
    python benchmarks/learning_curve.py --env PointMultiGoal-v0 --n-goals 2 --seeds 0 --out results/point2 \
        --evaluate-only 50          # re-evaluate results/point2/checkpoint_seed0/model.zip
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import resource
import shutil
import subprocess
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import DDPG
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.common.flat_goal_env import FlatGoalEnv, make_ddpg_her

#: the algorithms this script trains, by ``--algo`` name; "ddpg_her" is stock SB3 DDPG + HER on the
#: flat goal-env view (its environments are wrapped in ``FlatGoalEnv``)
ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"hrlmg": HRLMG, "hac": HAC, "ddpg_her": DDPG}


def make_env(algo: str, env_id: str, env_kwargs: dict[str, Any]) -> gym.Env:
    env = gym.make(env_id, **env_kwargs)
    return FlatGoalEnv(env) if algo == "ddpg_her" else env


class StopAfterEpisodes(BaseCallback):
    """Stop ``learn`` at the end of the ``n_episodes``-th episode from now."""

    def __init__(self, n_episodes: int) -> None:
        super().__init__()
        self.n_episodes = n_episodes
        self.finished = 0

    def _on_step(self) -> bool:
        # SB3's off-policy loop exposes the step's ``dones`` array (its ``done`` is a loop variable
        # of the previous step); our hierarchies expose the step's ``done``
        dones = self.locals.get("dones")
        done = bool(np.any(dones)) if dones is not None else bool(self.locals.get("done"))
        if done:
            self.finished += 1
        return self.finished < self.n_episodes


def evaluate(model: BaseAlgorithm, env: gym.Env, n_episodes: int) -> dict[str, float]:
    """Deterministic test episodes: success rate, goals reached, length, and (Ant) the share of
    episodes in which the ant fell over at least once (``info["fell_over"]``)."""
    successes: list[float] = []
    goals_reached: list[float] = []
    fell_over: list[float] = []
    fell_in_episode = [False]

    def record(local_vars: dict[str, Any], _: dict[str, Any]) -> None:
        info = local_vars["info"]
        fell_in_episode[0] = fell_in_episode[0] or bool(info.get("fell_over", False))
        if local_vars["done"]:
            successes.append(float(info.get("is_success", False)))
            goals_reached.append(float(info.get("goals_reached", 0)))
            if "fell_over" in info:
                fell_over.append(float(fell_in_episode[0]))
            fell_in_episode[0] = False

    _, lengths = evaluate_policy(
        model, env, n_eval_episodes=n_episodes, deterministic=True, callback=record, return_episode_rewards=True
    )
    result = {
        "success_rate": float(np.mean(successes)),
        "goals_reached": float(np.mean(goals_reached)),
        "ep_len": float(np.mean(lengths)),
    }
    if fell_over:
        result["fell_over_rate"] = float(np.mean(fell_over))
    return result


def git_commit() -> str:
    """The repository's commit, with ``-dirty`` when tracked files differ from it (``unknown`` outside git)."""
    root = Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=root, capture_output=True, text=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("-dirty" if dirty else "")


def resolved_hyperparameters(model: BaseAlgorithm) -> dict[str, Any]:
    """Every constructor argument of ``model`` as the model holds it (defaults and derived values such
    as the horizon resolved), JSON-ready: what a curve row is traced to."""
    skipped = {"self", "env", "policy", "policy_kwargs", "tensorboard_log", "verbose", "device", "_init_setup_model"}
    aliases = {"selector": "selector_rule"}  # constructor name -> attribute, where they differ
    values: dict[str, Any] = {}
    for name in inspect.signature(type(model).__init__).parameters:
        if name in skipped or name.startswith("*"):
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


def run_seed(args: argparse.Namespace, seed: int, hyperparams: dict[str, Any]) -> Path:
    """Train one seed in batches with the evaluation after each; returns the curve file."""
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    curve_path = out / f"curve_seed{seed}.jsonl"
    env_kwargs = {"n_goals": args.n_goals, **json.loads(args.env_kwargs)}
    env = make_env(args.algo, args.env, env_kwargs)
    eval_env = Monitor(make_env(args.algo, args.env, env_kwargs))
    eval_env.reset(seed=10_000 + seed)

    batch, wall_offset, rows = 0, 0.0, []
    algorithm = ALGORITHMS[args.algo]
    checkpoint = recover_checkpoint(out, seed) if args.resume else None
    if args.resume and checkpoint is None and _old_layout(out, seed):
        raise SystemExit(
            f"{out} holds a checkpoint of the old layout (checkpoint_seed{seed}.zip + buffers_seed{seed}.pkl), "
            "whose model and buffers cannot be checked against each other; --resume continues only "
            f"checkpoint_seed{seed}/ folders. Start the run again in a new --out (--evaluate-only still "
            "reads the old zip)"
        )
    if checkpoint is not None:
        model, state = load_checkpoint(checkpoint, algorithm, env)
        batch, wall_offset, rows = int(state["batch"]), float(state["wall_time_s"]), list(state["rows"])
        # the curve file may be behind the checkpoint (killed before its row was appended) or hold a
        # partial line: the checkpoint's rows are the truth
        _write_atomically(curve_path, "".join(json.dumps(row) + "\n" for row in rows))
        print(f"seed {seed}: resumed at batch {batch}, {model.num_timesteps} steps", flush=True)
    else:
        if args.algo == "ddpg_her":
            model = make_ddpg_her(env, seed=seed, tensorboard_log=args.tensorboard_log, **hyperparams)
        else:
            model = algorithm(env, seed=seed, tensorboard_log=args.tensorboard_log, **hyperparams)  # type: ignore[call-arg]
        curve_path.write_text("")

    # every row names the code and the settings it came from
    provenance = {"commit": git_commit(), "hyperparams": resolved_hyperparameters(model), "run_args": vars(args)}
    start = time.time() - wall_offset
    while batch < args.max_batches and model.num_timesteps < args.max_steps:
        model.learn(
            total_timesteps=10**12,
            callback=StopAfterEpisodes(args.batch_episodes),
            reset_num_timesteps=False,
            log_interval=args.batch_episodes,
            tb_log_name=f"seed{seed}",
        )
        batch += 1
        result = evaluate(model, eval_env, args.test_episodes)
        row = {
            "batch": batch,
            "train_episodes": batch * args.batch_episodes,  # each batch ends with its last episode
            "timesteps": model.num_timesteps,
            "wall_time_s": round(time.time() - start, 1),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            **result,
            **provenance,
        }
        rows.append(row)
        # checkpoint first (its state holds the row), then the curve line: a run stopped in between
        # resumes after this batch and rewrites the curve file from the checkpoint's rows
        save_checkpoint(model, out, seed, batch=batch, wall_time_s=row["wall_time_s"], rows=rows)
        _fault("checkpoint_saved")
        with curve_path.open("a") as handle:
            handle.write(json.dumps(row) + "\n")
        print(f"seed {seed} " + " ".join(f"{key}={value}" for key, value in row.items()), flush=True)
    return curve_path


# ------------------------------------------------------------------- checkpoints
#: files of a checkpoint folder; ``state.json`` is written last, so a folder holding it is complete
MODEL_FILE, BUFFERS_FILE, STATE_FILE = "model.zip", "buffers.pkl", "state.json"
#: version of ``state.json``'s layout
STATE_FORMAT = 1

#: called with the name of each point between the writes of a checkpoint (``"model"``, ``"buffers"``,
#: ``"state"``, ``"aside"``, ``"renamed"``, ``"checkpoint_saved"``): the tests raise there to simulate
#: a run killed at that point
fault_hook: Callable[[str], None] | None = None


def _fault(point: str) -> None:
    if fault_hook is not None:
        fault_hook(point)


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
    model: BaseAlgorithm, out: Path, seed: int, batch: int, wall_time_s: float, rows: list[dict[str, Any]]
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
    :return: the checkpoint folder.
    """
    final = checkpoint_dir(out, seed)
    recover_checkpoint(out, seed)  # leftovers of an earlier kill, before they are reused
    temporary, aside = _sibling(final, ".tmp"), _sibling(final, ".old")
    shutil.rmtree(temporary, ignore_errors=True)
    temporary.mkdir(parents=True)
    model.save(temporary / MODEL_FILE)
    _fault("model")
    model.save_replay_buffer(temporary / BUFFERS_FILE)  # type: ignore[attr-defined]
    _fault("buffers")
    state = {
        "format": STATE_FORMAT,
        "seed": seed,
        "batch": batch,
        "num_timesteps": int(model.num_timesteps),
        "episodes": int(model._episode_num),
        "wall_time_s": float(wall_time_s),
        "buffer_sizes": buffer_sizes(model),
        "rows": rows,
    }
    (temporary / STATE_FILE).write_text(json.dumps(state))
    for name in (MODEL_FILE, BUFFERS_FILE, STATE_FILE):
        _fsync(temporary / name)
    _fsync(temporary)
    _fault("state")
    if final.exists():
        os.replace(final, aside)
        _fault("aside")
    os.replace(temporary, final)
    _fsync(final.parent)
    _fault("renamed")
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
    raise FileNotFoundError(f"no checkpoint of seed {seed} in {out}: expected {final / MODEL_FILE}")


def load_checkpoint(folder: Path, algorithm: type[BaseAlgorithm], env: gym.Env) -> tuple[BaseAlgorithm, dict[str, Any]]:
    """Load a checkpoint folder's model and buffers, and check them against its state.

    :raises RuntimeError: when the model's step or episode counter, or a buffer's size, differs from
        the state's (the files do not belong together).
    """
    state = json.loads((folder / STATE_FILE).read_text())
    if state.get("format") != STATE_FORMAT:
        raise RuntimeError(f"{folder / STATE_FILE}: unknown checkpoint format {state.get('format')!r}")
    model = algorithm.load(folder / MODEL_FILE, env=env)
    model.load_replay_buffer(folder / BUFFERS_FILE)  # type: ignore[attr-defined]
    found = {"num_timesteps": int(model.num_timesteps), "episodes": int(model._episode_num)}
    found.update({f"buffer {name}": size for name, size in buffer_sizes(model).items()})
    expected = {"num_timesteps": int(state["num_timesteps"]), "episodes": int(state["episodes"])}
    expected.update({f"buffer {name}": int(size) for name, size in state["buffer_sizes"].items()})
    rows = state["rows"]
    if found != expected or [row["batch"] for row in rows] != list(range(1, int(state["batch"]) + 1)):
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


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algo", choices=sorted(ALGORITHMS), default="hrlmg")
    parser.add_argument("--env", default="PointMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of extra environment kwargs")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--batch-episodes", type=int, default=100, help="training episodes per batch")
    parser.add_argument("--test-episodes", type=int, default=50, help="deterministic test episodes per batch")
    parser.add_argument("--max-batches", type=int, default=20)
    parser.add_argument("--max-steps", type=int, default=10**9, help="stop after this many primitive steps")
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


def main() -> None:
    args = parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    for seed in args.seeds:
        if args.evaluate_only:
            env = Monitor(make_env(args.algo, args.env, {"n_goals": args.n_goals, **json.loads(args.env_kwargs)}))
            env.reset(seed=20_000 + seed)
            model = ALGORITHMS[args.algo].load(
                find_checkpoint_model(Path(args.out), seed), env=env, **json.loads(args.load_kwargs)
            )
            print(f"seed {seed}: " + json.dumps(evaluate(model, env, args.evaluate_only)), flush=True)
        else:
            run_seed(args, seed, json.loads(args.hyperparams))


if __name__ == "__main__":
    main()
