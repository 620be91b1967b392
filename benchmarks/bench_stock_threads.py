"""Stock SB3 SAC + HER updates on 1 and 2 torch threads, alone or beside busy processes.

Why the runner trains its stock SB3 cells on one torch thread (``protocol.STOCK_TORCH_THREADS``): on a
machine whose cores other runs keep busy, torch's default of a thread per core oversubscribes them.
``--busy N`` starts N processes that spin on a core each, standing for the runs beside a cell::

    python benchmarks/bench_stock_threads.py --busy 2 --json benchmarks/results/bench_stock_threads_busy2.json
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import time
from pathlib import Path

import torch as th

from sb3_hrlmg.baselines.her import make_sac_her


def spin() -> None:
    while True:
        pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="sb3_hrlmg/AntMaze_UMaze-v5")
    parser.add_argument("--env-kwargs", default='{"n_goals": 1, "frame_skip": 30, "max_steps_per_goal": 117}')
    parser.add_argument("--updates", type=int, default=40, help="updates per timing (the cells' per episode)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--busy", type=int, default=0, help="spinning processes beside the timing")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    model = make_sac_her(args.env, env_kwargs=json.loads(args.env_kwargs), learning_starts=1000, gradient_steps=0)
    model.learn(1500)  # fills the buffer past learning_starts; gradient_steps=0 trains nothing
    spinners = [multiprocessing.Process(target=spin, daemon=True) for _ in range(args.busy)]
    for process in spinners:
        process.start()
    seconds: dict[str, list[float]] = {}
    try:
        for _ in range(args.repeats):
            for threads in (1, 2):
                th.set_num_threads(threads)
                start = time.perf_counter()
                model.train(gradient_steps=args.updates, batch_size=model.batch_size)
                seconds.setdefault(str(threads), []).append(round(time.perf_counter() - start, 3))
    finally:
        for process in spinners:
            process.terminate()
    result = {"args": {k: str(v) for k, v in vars(args).items()}, "seconds_per_updates_by_threads": seconds}
    for count, times in seconds.items():
        print(f"{count} torch thread(s): {args.updates} updates in {min(times):.2f}-{max(times):.2f} s")
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n")


if __name__ == "__main__":
    main()
