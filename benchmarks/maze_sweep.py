"""HRL-MG against tabular Q-learning on the maze for several difficulties m (the paper's Fig. 4 protocol).

For every (algorithm, m, seed) it trains a fresh model on ``Maze2DMultiGoal-v0`` with 2 goals for a
step budget, then counts successes over ``--eval-episodes`` deterministic episodes (the paper: 20
episodes per m, 4 seeds). The budget grows with the maze: ``--steps`` primitive steps for the 49 free
cells of m = 0, times (free cells / 49) for larger mazes, so both algorithms get the same budget
per cell. One JSON line per finished run is appended to ``OUT/sweep.jsonl``; a rerun skips the runs
already there, so a stopped sweep resumes. The table printed at the end (and written to
``OUT/sweep.md``) gives the success rate per m, mean and spread over seeds::

    python benchmarks/maze_sweep.py --m 0 1 2 3 --seeds 0 1 --algos hrlmg qlearning \\
        --steps hrlmg=40000 qlearning=400000 --out results/maze_sweep
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HRLMG, QLearning
from sb3_hrlmg.evaluation import METRICS, run_episodes, summarize

ALGORITHMS: dict[str, type[BaseAlgorithm]] = {"hrlmg": HRLMG, "qlearning": QLearning}
#: free cells of the m = 0 maze, the unit of the step budget
BASE_FREE_CELLS = 49


def evaluate(model: BaseAlgorithm, env: gym.Env, episodes: int, seed: int) -> dict[str, float]:
    """Deterministic episodes (the hierarchy's state carried): mean success rate, goals reached, length."""
    summary = summarize(run_episodes(model, env, episodes, deterministic=True, seed=seed))
    return {key: summary[key]["mean"] for key in METRICS}


def parse_budgets(items: list[str]) -> dict[str, int]:
    budgets: dict[str, int] = {}
    for item in items:
        name, _, value = item.partition("=")
        if name not in ALGORITHMS or not value.isdigit() or int(value) < 1:
            raise SystemExit(f"--steps entries are ALGO=STEPS with ALGO in {sorted(ALGORITHMS)}, got {item!r}")
        budgets[name] = int(value)
    return budgets


def summary_table(records: list[dict[str, Any]]) -> str:
    ms = sorted({r["m"] for r in records})
    algos = sorted({r["algo"] for r in records})
    lines = ["| m | n | " + " | ".join(f"{a} success (mean ± std over seeds)" for a in algos) + " |"]
    lines.append("|---:|---:|" + "---:|" * len(algos))
    for m in ms:
        cells = []
        for algo in algos:
            values = [r["success_rate"] for r in records if r["m"] == m and r["algo"] == algo]
            steps = [r["steps"] for r in records if r["m"] == m and r["algo"] == algo]
            cells.append(
                f"{np.mean(values):.2f} ± {np.std(values):.2f} ({len(values)} seeds, {steps[0]:,} steps)"
                if values
                else "-"
            )
        lines.append(f"| {m} | {11 + 2 * m} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--m", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--algos", nargs="+", choices=sorted(ALGORITHMS), default=["hrlmg", "qlearning"])
    parser.add_argument("--steps", nargs="+", default=["hrlmg=40000", "qlearning=400000"], help="ALGO=STEPS at m = 0")
    parser.add_argument("--eval-episodes", type=int, default=20)
    parser.add_argument("--hyperparams", default="{}", help="JSON dict of HRLMG constructor arguments")
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    budgets = parse_budgets(args.steps)
    missing = [a for a in args.algos if a not in budgets]
    if missing:
        raise SystemExit(f"--steps has no budget for {missing}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "sweep.jsonl"
    records = [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []
    done = {(r["algo"], r["m"], r["seed"]) for r in records}
    for m in args.m:
        for seed in args.seeds:
            for algo in args.algos:
                if (algo, m, seed) in done:
                    continue
                env = gym.make("Maze2DMultiGoal-v0", m=m, n_goals=2)
                free = len(env.unwrapped.free_cells())  # type: ignore[attr-defined]
                steps = int(budgets[algo] * free / BASE_FREE_CELLS)
                kwargs = json.loads(args.hyperparams) if algo == "hrlmg" else {}
                start = time.time()
                model = ALGORITHMS[algo](env, seed=seed, **kwargs)  # type: ignore[call-arg]
                model.learn(steps)
                result = evaluate(
                    model, gym.make("Maze2DMultiGoal-v0", m=m, n_goals=2), args.eval_episodes, 10_000 + seed
                )
                record = {"algo": algo, "m": m, "seed": seed, "steps": steps, **result}
                record["wall_time_s"] = round(time.time() - start, 1)
                records.append(record)
                with path.open("a") as file:
                    file.write(json.dumps(record) + "\n")
                print(json.dumps(record), flush=True)
    table = summary_table(records)
    (out / "sweep.md").write_text(table + "\n")
    print(table)


if __name__ == "__main__":
    main()
