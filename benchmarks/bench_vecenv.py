"""Throughput of ``learn`` on n environments against the single-environment recursive loop, in one run.

Measures primitive steps/s of ``HRLMG.learn`` (or ``HAC.learn``) on ``AntMultiGoal-v0``:

* ``reference``: one environment through the recursive loop (``_recursive_reference``, the loop
  the step-wise path replaced);
* ``n_envs=1``: one environment through the step-wise path (a ``DummyVecEnv``, stepped directly);
* ``n_envs=k``: k environments in a ``SubprocVecEnv`` (one process each), k from ``--n-envs``.

The two single-environment loops run ``--repeats`` times each, alternately (so that a change in
the machine's load hits both alike); ``step_wise_vs_recursive`` is the median over the repeats of
the step-wise path's rate over the recursive loop's in the same repeat. By default every run trains
(``learning_starts`` below the step count) with ``gradient_steps`` updates per finished episode, so
the rate includes learning; ``--learning-starts 1000000000`` measures collection only. Prints one
JSON object; the numbers depend on the free cores (the machine's load is recorded with them)::

    python benchmarks/bench_vecenv.py --steps 4000 --n-envs 1 2 4
    python benchmarks/bench_vecenv.py --env PointMultiGoal-v0 --steps 20000 --n-envs 1 --repeats 5 \
        --learning-starts 1000000000
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

import gymnasium as gym
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import SubprocVecEnv

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HAC, HRLMG


def rate(algorithm: str, env_id: str, n_envs: int, reference: bool, args: argparse.Namespace) -> dict[str, Any]:
    """Train for ``args.steps`` primitive steps; return the steps/s of ``learn`` and what ran."""
    if n_envs == 1:
        env: Any = gym.make(env_id, max_episode_steps=args.episode_steps)
    else:
        # "module:id" imports the package (and so registers its environments) in the workers
        env = make_vec_env(
            f"sb3_hrlmg:{env_id}",
            n_envs=n_envs,
            vec_env_cls=SubprocVecEnv,
            env_kwargs={"max_episode_steps": args.episode_steps},
            seed=args.seed,
        )
    kwargs: dict[str, Any] = dict(
        learning_starts=args.learning_starts,
        gradient_steps=args.gradient_steps,
        batch_size=args.batch_size,
        buffer_size=100_000,
        seed=args.seed,
    )
    model = (HRLMG if algorithm == "hrlmg" else HAC)(env, **kwargs)
    model._recursive_reference = reference
    start = time.perf_counter()
    model.learn(args.steps)
    elapsed = time.perf_counter() - start
    model.env.close()  # type: ignore[union-attr]
    return {
        "loop": "recursive reference" if reference else "step-wise",
        "vec_env": "gym env (DummyVecEnv)" if n_envs == 1 else "SubprocVecEnv",
        "n_envs": n_envs,
        "steps": model.num_timesteps,
        "episodes": model._episode_num,
        "seconds": round(elapsed, 2),
        "steps_per_second": round(model.num_timesteps / elapsed, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algorithm", choices=("hrlmg", "hac"), default="hrlmg")
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--n-envs", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--steps", type=int, default=4_000, help="primitive steps per run (all envs together)")
    parser.add_argument("--episode-steps", type=int, default=500, help="each environment's step limit")
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--gradient-steps", type=int, default=40)
    parser.add_argument("--batch-size", type=int, default=1024)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1, help="runs of each single-environment loop, alternating")
    parser.add_argument("--note", default="", help="free text stored with the result (e.g. the machine's state)")
    args = parser.parse_args()

    # the two single-environment loops alternately, the first in a different order every repeat
    references: list[dict[str, Any]] = []
    step_wise: list[dict[str, Any]] = []
    for repeat in range(args.repeats):
        for recursive in (True, False) if repeat % 2 == 0 else (False, True):
            (references if recursive else step_wise).append(rate(args.algorithm, args.env, 1, recursive, args))
    ratios = [new["steps_per_second"] / old["steps_per_second"] for old, new in zip(references, step_wise, strict=True)]
    runs = references + step_wise
    runs += [rate(args.algorithm, args.env, n, False, args) for n in args.n_envs if n != 1]
    reference = statistics.median(run["steps_per_second"] for run in references)
    for run in runs:
        run["speedup_vs_reference"] = round(run["steps_per_second"] / reference, 2)
    print(
        json.dumps(
            {
                "benchmark": "bench_vecenv",
                "algorithm": args.algorithm,
                "env": args.env,
                "arguments": vars(args),
                "cpu_count": os.cpu_count(),
                "load_average_1min": round(os.getloadavg()[0], 2),
                "step_wise_vs_recursive": round(statistics.median(ratios), 3),
                "step_wise_vs_recursive_per_repeat": [round(ratio, 3) for ratio in ratios],
                "runs": runs,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
