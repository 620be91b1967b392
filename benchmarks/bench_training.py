"""Training throughput of HRL-MG against the environment's own random-action rate, in one run.

Measures (1) random-action steps/s of the environment through ``gym.make`` and (2) primitive steps/s
of ``HRLMG.learn`` with its default hyperparameters once learning has started (acting, storing,
relabelling and the per-episode gradient updates of all three learners included). The ratio (2)/(1)
is the share of time left to simulation; the target is at least 0.5 (learning at most doubles the
cost of simulation)::

    python benchmarks/bench_training.py --env AntMultiGoal-v0 --steps 6000
"""

from __future__ import annotations

import argparse
import json
import os
import time

import gymnasium as gym

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HRLMG


def random_rate(env_id: str, n_goals: int, steps: int, seed: int) -> float:
    env = gym.make(env_id, n_goals=n_goals)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--steps", type=int, default=6_000, help="timed steps of learn (whole episodes run)")
    parser.add_argument("--warmup", type=int, default=2_000, help="steps collected before timing (learning starts)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", default=None, help="write the result to this JSON file")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")

    env_rate = random_rate(args.env, args.n_goals, min(args.steps, 3_000), args.seed)
    model = HRLMG(gym.make(args.env, n_goals=args.n_goals), seed=args.seed, learning_starts=args.warmup)
    model.learn(args.warmup)
    updates_before = model.upper.model._n_updates
    start = time.perf_counter()
    steps_before = model.num_timesteps
    model.learn(args.steps, reset_num_timesteps=False)
    elapsed = time.perf_counter() - start
    learn_rate = (model.num_timesteps - steps_before) / elapsed
    result = {
        "env": args.env,
        "n_goals": args.n_goals,
        "env_random_steps_per_s": round(env_rate, 1),
        "learn_steps_per_s": round(learn_rate, 1),
        "ratio": round(learn_rate / env_rate, 3),
        "upper_updates_in_timed_part": model.upper.model._n_updates - updates_before,
        "target_ratio": 0.5,
    }
    print(json.dumps(result, indent=2))
    print(f"ratio {result['ratio']:.2f} (target >= 0.5): {'met' if result['ratio'] >= 0.5 else 'missed'}")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(result, handle, indent=2)


if __name__ == "__main__":
    main()
