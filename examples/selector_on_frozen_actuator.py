"""Train a stock Stable-Baselines3 ``DQN`` selector on a saved model's frozen actuator.

The selector's option environment (:class:`sb3_hrlmg.hierarchy.option_env.SelectorOptionEnv`) wraps a
multi-goal environment and the actuator of ``--model``: one step chooses a goal and runs one option
(the dynamic goal test included), so any SB3 algorithm can learn the choice of goals while the
actuator stays as trained. The actuator does not depend on the number of goals, so a model trained
on 2 goals can serve a 5-goal environment (the actuator transfer of Table 3's transfer rows).

The learned selector is evaluated every ``--eval-every`` options and at the end, deterministically, on
the episodes of ``python -m sb3_hrlmg.enjoy --seed EVAL_SEED``; beside it, on the same episodes, a
reference: the model's own selector where it selects among as many goals, else the nearest-first
rule. The JSON at ``--out`` is rewritten after every evaluation (``"final"`` appears at the end).

Usage (the point twin, about a minute on one core; the Ant's transfer to 5 goals, about an hour)::

    python examples/selector_on_frozen_actuator.py --model models/hrlmg_point2.zip \\
        --env PointMultiGoal-v0 --n-goals 2 --timesteps 1500 --eval-episodes 200 --out outputs/selector_point2.json
    python examples/selector_on_frozen_actuator.py --model models/hrlmg_ant2_final.zip \\
        --env AntMultiGoal-v0 --n-goals 5 --timesteps 4000 --eval-every 1000 --eval-episodes 100 \\
        --train-env-kwargs '{"terminate_on_fall": true}' --out outputs/selector_ant5.json
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback

import sb3_hrlmg
from sb3_hrlmg.hierarchy.option_env import SelectorEvaluation, SelectorOptionEnv, evaluate_selector
from sb3_hrlmg.hierarchy.selectors import nearest_unreached


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", type=Path, required=True, help="saved model whose actuator runs the options")
    parser.add_argument("--env", default="PointMultiGoal-v0", help="multi-goal environment id")
    parser.add_argument("--n-goals", type=int, default=2, help="desired goals per episode")
    parser.add_argument("--env-kwargs", type=json.loads, default={}, help="JSON: further environment arguments")
    parser.add_argument(
        "--train-env-kwargs",
        type=json.loads,
        default={},
        help='JSON: arguments of the training environment only (e.g. {"terminate_on_fall": true} for the Ant, '
        "as HRL-MG trains: a fallen ant cannot recover, so its episode need not run to the step limit)",
    )
    parser.add_argument("--timesteps", type=int, default=1000, help="DQN timesteps (= options)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the DQN and its training environment")
    parser.add_argument("--eval-episodes", type=int, default=50, help="episodes of the final evaluation")
    parser.add_argument("--eval-every", type=int, default=0, help="options between evaluations in training (0: none)")
    parser.add_argument("--eval-every-episodes", type=int, default=20, help="episodes of each evaluation in training")
    parser.add_argument("--eval-seed", type=int, default=0, help="seed of the evaluation episodes (enjoy's --seed)")
    parser.add_argument("--learning-rate", type=float, default=1e-3, help="the DQN's learning rate")
    parser.add_argument("--gamma", type=float, default=0.9, help="discount per option (HRL-MG's selector_gamma)")
    parser.add_argument("--learning-starts", type=int, default=100, help="options collected before the DQN trains")
    parser.add_argument(
        "--gradient-steps",
        type=int,
        default=8,
        help="DQN updates after every option (cheap beside an option's primitive steps)",
    )
    parser.add_argument("--exploration-fraction", type=float, default=0.3, help="share of training epsilon decays")
    parser.add_argument("--explore-actuator", action="store_true", help="the actuator explores in training")
    parser.add_argument("--out", type=Path, default=None, help="JSON file of the results (rewritten as they come)")
    return parser.parse_args(argv)


def make_option_env(args: argparse.Namespace, model: Any, training: bool) -> SelectorOptionEnv:
    kwargs = {"n_goals": args.n_goals, **args.env_kwargs, **(args.train_env_kwargs if training else {})}
    return SelectorOptionEnv(
        gym.make(args.env, **kwargs), model, deterministic=not (training and args.explore_actuator)
    )


def reference_selector(model: Any, n_goals: int) -> tuple[str, Any]:
    """The model's own learned selector where it selects among ``n_goals``, else the nearest-first rule."""
    selector = getattr(model, "selector", None)
    if selector is not None and getattr(selector.action_space, "n", None) == n_goals:

        def choose(obs: dict[str, np.ndarray]) -> int:
            batch = {key: np.asarray(value)[None] for key, value in obs.items()}
            return int(selector.predict(batch, deterministic=True)[0][0])

        return "the model's own selector", choose
    return "nearest unreached goal", nearest_unreached


class PeriodicEvaluation(BaseCallback):
    """Evaluate the DQN every ``every`` options and hand the result to ``record``."""

    def __init__(self, every: int, evaluate: Any, record: Any) -> None:
        super().__init__()
        self.every = every
        self.evaluate = evaluate
        self.record = record

    def _on_step(self) -> bool:
        if self.every and self.num_timesteps % self.every == 0:
            self.record(self.num_timesteps, self.evaluate())
        return True


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    torch.set_num_threads(1)
    model = sb3_hrlmg.load(args.model)
    train_env = make_option_env(args, model, training=True)
    eval_env = make_option_env(args, model, training=False)
    dqn = DQN(
        "MultiInputPolicy",
        train_env,
        learning_rate=args.learning_rate,
        buffer_size=max(10_000, args.timesteps),
        learning_starts=args.learning_starts,
        batch_size=64,
        gamma=args.gamma,
        train_freq=1,
        gradient_steps=args.gradient_steps,
        target_update_interval=100,
        exploration_fraction=args.exploration_fraction,
        exploration_final_eps=0.05,
        policy_kwargs=dict(net_arch=[64, 64]),
        seed=args.seed,
        device="cpu",
    )

    def learned(obs: dict[str, np.ndarray]) -> int:
        return int(dqn.predict(obs, deterministic=True)[0])

    started = time.time()
    result: dict[str, Any] = {
        "command": vars(args) | {"model": str(args.model), "out": None if args.out is None else str(args.out)},
        "checkpoints": [],
    }

    def write() -> None:
        if args.out is not None:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(json.dumps(result, indent=2) + "\n")

    def record(options: int, evaluation: SelectorEvaluation) -> None:
        row = {"options": options, "wall_s": round(time.time() - started, 1), **evaluation._asdict()}
        result["checkpoints"].append(row)
        print(json.dumps(row), flush=True)
        write()

    callback = PeriodicEvaluation(
        args.eval_every, lambda: evaluate_selector(eval_env, learned, args.eval_every_episodes, args.eval_seed), record
    )
    dqn.learn(args.timesteps, callback=callback)
    result["training_s"] = round(time.time() - started, 1)
    result["final"] = evaluate_selector(eval_env, learned, args.eval_episodes, args.eval_seed)._asdict()
    write()
    name, choose = reference_selector(model, args.n_goals)
    result["reference"] = {
        "selector": name,
        **evaluate_selector(eval_env, choose, args.eval_episodes, args.eval_seed)._asdict(),
    }
    result["wall_s"] = round(time.time() - started, 1)
    write()
    print(json.dumps({key: result[key] for key in ("final", "reference", "wall_s")}, indent=2))
    return result


if __name__ == "__main__":
    main()
