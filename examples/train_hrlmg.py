"""Train and evaluate HRL-MG on one environment: the project's main job (``make main``).

Shows a progress bar, writes TensorBoard logs (``tensorboard --logdir runs``), evaluates periodically
during training, saves the model and its replay buffers, and finishes with a deterministic
evaluation of the final model::

    python examples/train_hrlmg.py --env PointMultiGoal-v0 --n-goals 2 --steps 250000
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
from stable_baselines3.common.monitor import Monitor

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HRLMG
from sb3_hrlmg.analysis.evaluation import run_episodes


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="PointMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--steps", type=int, default=250_000, help="primitive environment steps")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--eval-freq", type=int, default=25_000)
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--hyperparams", default="{}", help="JSON dict of HRLMG constructor arguments")
    parser.add_argument("--tensorboard-log", default="runs")
    parser.add_argument("--out", default="logs/main")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    env = gym.make(args.env, n_goals=args.n_goals)
    eval_env = Monitor(gym.make(args.env, n_goals=args.n_goals))
    model = HRLMG(env, seed=args.seed, tensorboard_log=args.tensorboard_log, verbose=1, **json.loads(args.hyperparams))
    callbacks = CallbackList(
        [
            EvalCallback(
                eval_env,
                eval_freq=args.eval_freq,
                n_eval_episodes=args.eval_episodes,
                best_model_save_path=str(out / "best"),
                log_path=str(out / "eval"),
                deterministic=True,
            ),
            CheckpointCallback(save_freq=args.eval_freq, save_path=str(out / "checkpoints"), save_replay_buffer=True),
        ]
    )
    model.learn(args.steps, callback=callbacks, progress_bar=True, tb_log_name=f"HRLMG_{args.env}")
    model.save(out / "hrlmg_final")

    # the same evaluation loop as enjoy, evaluate_model.py and learning_curve.py
    records = run_episodes(model, eval_env, args.eval_episodes, deterministic=True)
    successes = [float(record.success) for record in records]
    goals = [float(record.goals_reached) for record in records]
    print(
        f"final evaluation on {args.env} ({args.n_goals} goals, {args.eval_episodes} deterministic episodes): "
        f"success rate {np.mean(successes):.2f}, goals reached {np.mean(goals):.2f} of {args.n_goals}"
    )
    print(f"model: {out / 'hrlmg_final.zip'}; TensorBoard: tensorboard --logdir {args.tensorboard_log}")


if __name__ == "__main__":
    main()
