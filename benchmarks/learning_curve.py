"""Learning curves in the paper's protocol: batches of training episodes, each followed by test episodes.

After every batch of ``--batch-episodes`` training episodes the model is evaluated deterministically on
``--test-episodes`` episodes of a separate environment; one JSON line per batch is appended to
``OUT/curve_seed<seed>.jsonl`` (success rate, goals reached, episode length, primitive steps, wall-clock
time, peak memory), and the model and its replay buffers are checkpointed, so a stopped run resumes with
``--resume`` where it stopped.

Example (the README's numbers)::

    python benchmarks/learning_curve.py --env PointMultiGoal-v0 --n-goals 2 --seeds 0 1 2 \\
        --max-steps 300000 --batch-episodes 50 --test-episodes 50 --out results/point2
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import resource
import subprocess
import time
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
    checkpoint = out / f"checkpoint_seed{seed}"
    env_kwargs = {"n_goals": args.n_goals, **json.loads(args.env_kwargs)}
    env = make_env(args.algo, args.env, env_kwargs)
    eval_env = Monitor(make_env(args.algo, args.env, env_kwargs))
    eval_env.reset(seed=10_000 + seed)

    batch, wall_offset = 0, 0.0
    algorithm = ALGORITHMS[args.algo]
    if args.resume and checkpoint.with_suffix(".zip").exists():
        model = algorithm.load(checkpoint, env=env)
        model.load_replay_buffer(out / f"buffers_seed{seed}.pkl")
        lines = curve_path.read_text().splitlines() if curve_path.exists() else []
        if lines:
            last = json.loads(lines[-1])
            batch, wall_offset = int(last["batch"]), float(last["wall_time_s"])
        print(f"seed {seed}: resumed at batch {batch}, {model.num_timesteps} steps", flush=True)
    elif args.algo == "ddpg_her":
        model = make_ddpg_her(env, seed=seed, tensorboard_log=args.tensorboard_log, **hyperparams)
        curve_path.write_text("")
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
        # checkpoint first, then the curve line: a run stopped in between redoes at most one batch
        save_checkpoint(model, out, seed)
        with curve_path.open("a") as handle:
            handle.write(json.dumps(row) + "\n")
        print(f"seed {seed} " + " ".join(f"{key}={value}" for key, value in row.items()), flush=True)
    return curve_path


def save_checkpoint(model: BaseAlgorithm, out: Path, seed: int) -> None:
    """Save the model and its replay buffers, each to a temporary file renamed over the old one, so
    that a run stopped while saving keeps its previous checkpoint intact."""
    for final, write in (
        (out / f"buffers_seed{seed}.pkl", model.save_replay_buffer),
        (out / f"checkpoint_seed{seed}.zip", model.save),
    ):
        temporary = final.with_name(f"{final.stem}.tmp{final.suffix}")
        write(temporary)  # type: ignore[operator]
        os.replace(temporary, final)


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
                Path(args.out) / f"checkpoint_seed{seed}", env=env, **json.loads(args.load_kwargs)
            )
            print(f"seed {seed}: " + json.dumps(evaluate(model, env, args.evaluate_only)), flush=True)
        else:
            run_seed(args, seed, json.loads(args.hyperparams))


if __name__ == "__main__":
    main()
