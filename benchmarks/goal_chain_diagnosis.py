"""Where multi-goal episodes are lost: the first goal, the goals after it, or a fall.

Loads a trained HRL-MG or HAC model and plays deterministic episodes. Success on n goals is a
chain: the first goal is reached from a standing start, every later one from the state the previous
option ended in (moving, possibly tilted). This script splits the success rate along that chain:

* ``p(goal k | goal k-1)``: the share of episodes that reached k goals among those that reached k-1;
* the primitive steps each link took, and the (x, y) distance it had to cover;
* why failed episodes failed: the ant fell over (``info["fell_over"]`` at any step) or it was
  still standing when the step limit came.

If ``p(goal 2 | goal 1)`` is well below ``p(goal 1)`` although the second distance is no longer,
the start states that the second option inherits are what the actuator has not learned.

Example (a checkpoint of ``benchmarks/learning_curve.py``)::

    python benchmarks/goal_chain_diagnosis.py --model results/ant2_l3/checkpoint_seed0.zip \\
        --env AntMultiGoal-v0 --n-goals 2 --episodes 100 --json results/ant2_l3/chain_seed0.json
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_hrlmg  # noqa: F401  (registers the environments)
from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.evaluation import run_episodes


class FallRecorder(gym.Wrapper):
    """Remembers whether the robot fell over (``info["fell_over"]``) at any step of the episode."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.fell = False
        self.fell_at: int | None = None
        self._steps = 0

    def reset(self, **kwargs: Any) -> Any:
        self.fell, self.fell_at, self._steps = False, None, 0
        return super().reset(**kwargs)

    def step(self, action: Any) -> Any:
        result = super().step(action)
        self._steps += 1
        if bool(result[4].get("fell_over", False)) and not self.fell:
            self.fell, self.fell_at = True, self._steps
        return result


def chain_report(model: Any, env_id: str, n_goals: int, episodes: int, seed: int) -> dict[str, Any]:
    """Play ``episodes`` deterministic episodes and split their success along the goal chain."""
    env = FallRecorder(gym.make(env_id, n_goals=n_goals))
    falls: list[bool] = []
    fall_goals: list[int] = []  # goals already reached when the fall happened
    records = []
    for episode in range(episodes):
        record = run_episodes(model, env, n_episodes=1, seed=seed + episode)[0]
        records.append(record)
        falls.append(env.fell)
        if env.fell:
            fall_goals.append(sum(1 for _, step in record.reach_order if step < (env.fell_at or 0)))
    reached = np.array([record.goals_reached for record in records])
    links: list[dict[str, Any]] = []
    for k in range(1, n_goals + 1):
        before = int(np.sum(reached >= k - 1))
        after = int(np.sum(reached >= k))
        steps, distances = [], []
        for record in records:
            if record.goals_reached < k:
                continue
            start_step = 0 if k == 1 else record.reach_order[k - 2][1]
            goal_index, end_step = record.reach_order[k - 1]
            steps.append(end_step - start_step)
            distances.append(float(np.linalg.norm(record.goals[goal_index][:2] - record.path[start_step])))
        links.append(
            {
                "goal": k,
                "episodes_at_start": before,
                "reached": after,
                "p_given_previous": after / before if before else float("nan"),
                "steps_mean": float(np.mean(steps)) if steps else float("nan"),
                "distance_mean": float(np.mean(distances)) if distances else float("nan"),
            }
        )
    failed = reached < n_goals
    fell = np.array(falls)
    return {
        "env": env_id,
        "n_goals": n_goals,
        "episodes": episodes,
        "success_rate": float(np.mean(~failed)),
        "goals_reached": float(np.mean(reached)),
        "fell_over_rate": float(np.mean(fell)),
        "failed_fallen": int(np.sum(failed & fell)),
        "failed_standing": int(np.sum(failed & ~fell)),
        "falls_by_goals_reached_before": {str(k): fall_goals.count(k) for k in range(n_goals)},
        "links": links,
    }


def format_report(report: dict[str, Any]) -> str:
    lines = [
        f"{report['env']}, {report['n_goals']} goals, {report['episodes']} deterministic episodes: "
        f"success {report['success_rate']:.2f}, goals reached {report['goals_reached']:.2f}, "
        f"fell over in {report['fell_over_rate']:.2f}",
        f"failed episodes: {report['failed_fallen']} fallen, {report['failed_standing']} standing at the step limit; "
        f"falls after 0, 1, ... goals: {report['falls_by_goals_reached_before']}",
    ]
    for link in report["links"]:
        lines.append(
            f"  goal {link['goal']}: reached in {link['reached']} of {link['episodes_at_start']} "
            f"(p = {link['p_given_previous']:.2f}), {link['steps_mean']:.0f} steps on average "
            f"for an (x, y) distance of {link['distance_mean']:.1f}"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", required=True, help="a saved HRLMG or HAC model (.zip)")
    parser.add_argument("--algo", choices=["hrlmg", "hac"], default="hrlmg")
    parser.add_argument("--env", default="AntMultiGoal-v0")
    parser.add_argument("--n-goals", type=int, default=2)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=30_000, help="seed of the first episode (then +1 each)")
    parser.add_argument("--json", default=None, help="write the report here as JSON")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    algorithm = {"hrlmg": HRLMG, "hac": HAC}[args.algo]
    model = algorithm.load(args.model)
    report = chain_report(model, args.env, args.n_goals, args.episodes, args.seed)
    report["model"] = args.model
    print(format_report(report), flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")


if __name__ == "__main__":
    main()
