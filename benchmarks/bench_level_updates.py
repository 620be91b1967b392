"""CPU milliseconds per update of an Ant level: SB3's ``TD3.train`` against the level's batched update.

An Ant run trains each continuous level with 80 updates of batch 1024 after every episode, and those
updates, not the physics, were most of a run's time. This times one training phase of each level both
ways, in the same process on the same warm buffers, ``--repeats`` times in alternation (so a change of
the machine's load hits both alike), and prints one JSON object with the medians:

* ``sb3``: ``TD3.train`` (DDPG's update), the reference the batched update equals bit for bit;
* ``batched``: ``GoalLevel._train_actor_critic`` (``sb3_hrlmg.hierarchy.fast.actor_critic``: the
  phase's minibatches drawn and encoded once, the actor's gradient alone, ``_foreach`` Polyak updates).

Both step the level's own optimizers (torch's fused Adam where the torch version has it).

The buffers are filled by ``--warm-steps`` steps of ``learn`` without updates. CPU time of the process
is the measure (``time.process_time``): on a loaded machine it is steadier than wall-clock, and the
load average is printed beside it::

    python benchmarks/bench_level_updates.py --env AntMultiGoal-v0 --repeats 5 \
        --json benchmarks/results/bench_level_updates_ant.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import torch as th

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HRLMG
from sb3_hrlmg.experiments.protocol import git_commit
from sb3_hrlmg.hierarchy.levels import GoalLevel


def time_phase(level: GoalLevel, way: str, gradient_steps: int, batch_size: int) -> float:
    """CPU ms per update of one training phase of ``level``, ``way`` "sb3" or "batched"."""
    start = time.process_time()
    if way == "sb3":
        level.model.train(gradient_steps=gradient_steps, batch_size=batch_size)
    else:
        level._train_actor_critic(gradient_steps, batch_size)
    return 1000.0 * (time.process_time() - start) / gradient_steps


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--warm-steps", type=int, default=3000, help="learn steps that fill the buffers")
    parser.add_argument("--gradient-steps", type=int, default=40, help="updates per timed phase")
    parser.add_argument("--batch-size", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1, help="torch intra-op threads (the runs use 1)")
    parser.add_argument("--json", type=Path, default=None, help="also write the result here")
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)  # the training runs use 1: one process per core
    model = HRLMG(args.env, seed=args.seed, learning_starts=10**9, verbose=0)
    model.learn(total_timesteps=args.warm_steps)
    result: dict = {
        "benchmark": "bench_level_updates",
        "env": args.env,
        "commit": git_commit(),
        "gradient_steps": args.gradient_steps,
        "batch_size": args.batch_size,
        "repeats": args.repeats,
        "torch_threads": args.threads,
        "cpu_ms_per_update_median": {},
        "cpu_ms_per_update": {},
    }
    for level in model.actuator.levels:
        times: dict[str, list[float]] = {"sb3": [], "batched": []}
        time_phase(level, "batched", 2, args.batch_size)  # Adam's lazy state and first-call costs
        for repeat in range(args.repeats):
            order = ("sb3", "batched") if repeat % 2 == 0 else ("batched", "sb3")
            for way in order:
                times[way].append(time_phase(level, way, args.gradient_steps, args.batch_size))
        medians = {way: round(statistics.median(values), 2) for way, values in times.items()}
        medians["speedup"] = round(medians["sb3"] / medians["batched"], 2)
        result["cpu_ms_per_update_median"][level.name] = medians
        result["cpu_ms_per_update"][level.name] = {way: [round(v, 2) for v in values] for way, values in times.items()}
    result["load_average_1min"] = round(os.getloadavg()[0], 2)
    text = json.dumps(result, indent=2)
    print(text)
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(text + "\n")
    return result


if __name__ == "__main__":
    main()
