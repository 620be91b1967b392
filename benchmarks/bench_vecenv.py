"""Throughput of ``learn`` on n environments, DummyVecEnv and SubprocVecEnv, in one run.

Measures primitive steps/s of ``HRLMG.learn`` (or ``HAC.learn``) on ``AntMultiGoal-v0`` for every
``n_envs`` of ``--n-envs`` and every VecEnv class of ``--vec-env``: a ``DummyVecEnv`` steps its
environments in this process (``learn`` steps them directly), a ``SubprocVecEnv`` in one process each.
``speedup_vs_one_env`` is a run's rate over the median rate of one environment in a ``DummyVecEnv``
(the plain ``HRLMG(env_id)``), measured in the same invocation.

Every configuration runs ``--repeats`` times, the configurations in a rotated order every repeat (so
that a change in the machine's load hits them alike); ``steps_per_second`` is the median over the
repeats. By default every run trains (``learning_starts`` below the step count) with
``gradient_steps`` updates per finished episode, so the rate includes learning;
``--learning-starts 1000000000`` measures collection only. Prints one JSON object; the numbers depend
on the free cores (the machine's load is recorded with them)::

    python benchmarks/bench_vecenv.py --steps 4000 --n-envs 1 2 4
    python benchmarks/bench_vecenv.py --env PointMultiGoal-v0 --steps 20000 --n-envs 1 2 --repeats 5 \
        --learning-starts 1000000000
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg.registry import algorithm_names, get_algorithm

VEC_ENVS = {"dummy": DummyVecEnv, "subproc": SubprocVecEnv}


def rate(vec_env: str, n_envs: int, args: argparse.Namespace) -> dict[str, Any]:
    """Train for ``args.steps`` primitive steps on ``n_envs`` environments; return the steps/s of ``learn``."""
    # "module:id" imports the package (and so registers its environments) in SubprocVecEnv's workers
    env = make_vec_env(
        f"sb3_hrlmg:{args.env}",
        n_envs=n_envs,
        vec_env_cls=VEC_ENVS[vec_env],
        env_kwargs={"max_episode_steps": args.episode_steps},
        wrapper_class=Monitor,
        seed=args.seed,
    )
    kwargs: dict[str, Any] = dict(
        learning_starts=args.learning_starts,
        gradient_steps=args.gradient_steps,
        batch_size=args.batch_size,
        buffer_size=100_000,
        seed=args.seed,
    )
    if args.algorithm == "hac":
        # HAC's published top-level limit ends episodes in the loop, which a SubprocVecEnv cannot
        kwargs["limit_top_level_in_training"] = False
    model = get_algorithm(args.algorithm).cls(env, **kwargs)
    start = time.perf_counter()
    model.learn(args.steps)
    elapsed = time.perf_counter() - start
    env.close()
    return {"steps": model.num_timesteps, "episodes": model._episode_num, "seconds": elapsed}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--algorithm", choices=algorithm_names(hierarchical=True), default="hrlmg")
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--n-envs", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--vec-env", choices=sorted(VEC_ENVS), nargs="+", default=["dummy", "subproc"])
    parser.add_argument("--steps", type=int, default=4_000, help="primitive steps per run (all envs together)")
    parser.add_argument("--episode-steps", type=int, default=500, help="each environment's step limit")
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--gradient-steps", type=int, default=40)
    parser.add_argument("--batch-size", type=int, default=1024)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1, help="runs of every configuration, in rotated order")
    parser.add_argument("--note", default="", help="free text stored with the result (e.g. the machine's state)")
    args = parser.parse_args()

    # one DummyVecEnv of one environment always: the baseline of the speed-ups
    configurations = [("dummy", 1)] + [
        (vec_env, n) for vec_env in args.vec_env for n in args.n_envs if (vec_env, n) != ("dummy", 1)
    ]
    timings: dict[tuple[str, int], list[dict[str, Any]]] = {configuration: [] for configuration in configurations}
    for repeat in range(args.repeats):
        shift = repeat % len(configurations)
        for vec_env, n_envs in configurations[shift:] + configurations[:shift]:
            timings[vec_env, n_envs].append(rate(vec_env, n_envs, args))
    runs = []
    for (vec_env, n_envs), results in timings.items():
        rates = [result["steps"] / result["seconds"] for result in results]
        runs.append(
            {
                "vec_env": VEC_ENVS[vec_env].__name__,
                "n_envs": n_envs,
                "steps": results[0]["steps"],
                "episodes": results[0]["episodes"],
                "steps_per_second": round(statistics.median(rates), 1),
                "steps_per_second_per_repeat": [round(value, 1) for value in rates],
            }
        )
    baseline = runs[0]["steps_per_second"]
    for run in runs:
        run["speedup_vs_one_env"] = round(run["steps_per_second"] / baseline, 2)
    print(
        json.dumps(
            {
                "benchmark": "bench_vecenv",
                "algorithm": args.algorithm,
                "env": args.env,
                "arguments": vars(args),
                "cpu_count": os.cpu_count(),
                "load_average_1min": round(os.getloadavg()[0], 2),
                "runs": runs,
            },
            indent=2,
        )
    )


if __name__ == "__main__":
    main()
