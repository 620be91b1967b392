"""Fingerprints of what the algorithms learn and how the published models act, for proving a refactor equal.

Run on the commit before a change and on the change, then compare the two JSON files::

    python tests/equality/fingerprint.py --out /tmp/before.json        # on the old commit
    python tests/equality/fingerprint.py --out /tmp/after.json         # on the change
    python tests/equality/fingerprint.py --compare /tmp/before.json /tmp/after.json

Each training case seeds everything, trains a short run past ``learning_starts`` (so that every
level's updates run) and records a SHA-256 of every learned tensor (``get_parameters()``: policies
and optimisers) and the step and episode counters. Each published model in ``models/`` plays seeded
episodes twice (deterministic and exploring) with the state passed back, and its actions are hashed
step for step. Only public API is used, so the script runs unchanged on both sides of a refactor.
Bit-identical numbers need the same machine and library versions on both sides.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[2]


def digest_parameters(model: Any) -> dict[str, str]:
    """One SHA-256 per entry of ``model.get_parameters()`` (state dicts of policies and optimisers)."""
    out: dict[str, str] = {}
    for name, state in sorted(model.get_parameters().items()):
        hasher = hashlib.sha256()
        for key, value in sorted(_flatten(state).items()):
            hasher.update(key.encode())
            hasher.update(value)
        out[name] = hasher.hexdigest()
    return out


def _flatten(state: Any, prefix: str = "") -> dict[str, bytes]:
    items: dict[str, bytes] = {}
    if isinstance(state, dict):
        for key, value in state.items():
            items.update(_flatten(value, f"{prefix}/{key}"))
    elif isinstance(state, list | tuple):
        for index, value in enumerate(state):
            items.update(_flatten(value, f"{prefix}/{index}"))
    elif isinstance(state, th.Tensor):
        items[prefix] = state.detach().cpu().contiguous().numpy().tobytes()
    else:
        items[prefix] = repr(state).encode()
    return items


def train_case(build: Callable[[], Any], steps: int) -> dict[str, Any]:
    th.set_num_threads(1)
    start = time.perf_counter()
    model = build()
    model.learn(total_timesteps=steps)
    return {
        "num_timesteps": int(model.num_timesteps),
        "episodes": int(model._episode_num),
        "parameters": digest_parameters(model),
        "seconds": round(time.perf_counter() - start, 1),
    }


def training_cases() -> dict[str, Callable[[], dict[str, Any]]]:
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_hrlmg import HAC, HRLMG, QLearning

    def hrlmg_point() -> dict[str, Any]:
        return train_case(
            lambda: HRLMG("PointMultiGoal-v0", seed=0, learning_starts=2_000, selector_learning_starts=8), 6_000
        )

    def hac_maze() -> dict[str, Any]:
        env = gym.make("Maze2DMultiGoal-v0", m=2, n_goals=2)
        return train_case(lambda: HAC(env, seed=0, learning_starts=1_000), 4_000)

    def hrlmg_maze() -> dict[str, Any]:
        env = gym.make("Maze2DMultiGoal-v0", m=2, n_goals=2)
        return train_case(lambda: HRLMG(env, seed=0, learning_starts=1_000, selector_learning_starts=8), 4_000)

    def qlearning_maze() -> dict[str, Any]:
        env = gym.make("Maze2DMultiGoal-v0", m=2, n_goals=2)
        start = time.perf_counter()
        model = QLearning(env, seed=0)
        model.learn(total_timesteps=20_000)
        table = np.asarray(model.q_table)
        return {
            "num_timesteps": int(model.num_timesteps),
            "episodes": int(model._episode_num),
            "q_table": hashlib.sha256(table.tobytes()).hexdigest(),
            "seconds": round(time.perf_counter() - start, 1),
        }

    def hrlmg_ant(n_envs: int) -> Callable[[], dict[str, Any]]:
        def case() -> dict[str, Any]:
            env = make_vec_env("AntMultiGoal-v0", n_envs=n_envs, seed=0)
            return train_case(
                lambda: HRLMG(
                    env, seed=0, learning_starts=400, gradient_steps=10, batch_size=128, selector_learning_starts=2
                ),
                5_000,
            )

        return case

    def hrlmg_point_3levels_vec() -> dict[str, Any]:
        env = make_vec_env("PointMultiGoal-v0", n_envs=2, seed=1)
        return train_case(
            lambda: HRLMG(
                env, seed=1, actuator_levels=3, learning_starts=40, batch_size=32, selector_learning_starts=4
            ),
            4_000,
        )

    return {
        "hrlmg_point": hrlmg_point,
        "hac_maze": hac_maze,
        "hrlmg_maze": hrlmg_maze,
        "qlearning_maze": qlearning_maze,
        "hrlmg_ant_n1": hrlmg_ant(1),
        "hrlmg_ant_n2": hrlmg_ant(2),
        "hrlmg_point_l3_n2": hrlmg_point_3levels_vec,
    }


def prediction_case(card: dict[str, Any], episodes: int) -> dict[str, Any]:
    """Play ``episodes`` seeded episodes of a published model, deterministic and exploring; hash the actions."""
    from sb3_hrlmg import HAC, HRLMG, QLearning

    th.set_num_threads(1)
    cls = {"hrlmg": HRLMG, "hac": HAC, "qlearning": QLearning}[card["algo"]]
    model = cls.load(str(ROOT / card["file"]), device="cpu")
    out: dict[str, Any] = {}
    for deterministic in (True, False):
        env = gym.make(card["env"], **card["env_kwargs"])
        hasher = hashlib.sha256()
        successes, steps = 0, 0
        model.set_random_seed(7)
        if hasattr(model, "_rng"):
            model._rng = np.random.default_rng(7)
        for episode in range(episodes):
            obs, _ = env.reset(seed=1_000 + episode)
            state, start = None, np.ones(1, dtype=bool)
            done = False
            while not done:
                action, state = model.predict(obs, state=state, episode_start=start, deterministic=deterministic)
                start = np.zeros(1, dtype=bool)
                hasher.update(np.asarray(action).tobytes())
                obs, _, terminated, truncated, info = env.step(action)
                steps += 1
                done = terminated or truncated
            successes += int(bool(info.get("is_success", False)))
        key = "deterministic" if deterministic else "exploring"
        out[key] = {"actions": hasher.hexdigest(), "steps": steps, "successes": successes}
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, help="write the fingerprints here (JSON)")
    parser.add_argument("--only", nargs="*", help="case names to run (default: all)")
    parser.add_argument("--episodes", type=int, default=3, help="episodes per published model and mode")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("BEFORE", "AFTER"))
    args = parser.parse_args(argv)
    if args.compare:
        before, after = (json.loads(path.read_text()) for path in args.compare)
        differ = 0
        for name in sorted(set(before) | set(after)):
            a, b = before.get(name), after.get(name)
            if a is None or b is None:
                print(f"{name:24s} only in {'AFTER' if a is None else 'BEFORE'}")
                continue
            a = {k: v for k, v in a.items() if k != "seconds"}
            b = {k: v for k, v in b.items() if k != "seconds"}
            same = a == b
            differ += not same
            print(f"{name:24s} {'identical' if same else 'DIFFERENT'}")
            if not same:
                for key in sorted(set(a) | set(b)):
                    if a.get(key) != b.get(key):
                        print(f"    {key}: {a.get(key)} != {b.get(key)}")
        return 1 if differ else 0
    cards = json.loads((ROOT / "models" / "models.json").read_text())
    cases: dict[str, Callable[[], dict[str, Any]]] = dict(training_cases())
    for card in cards:
        episodes = 1 if card["env"].startswith("Ant") else args.episodes
        cases[f"predict_{card['name']}"] = lambda card=card, episodes=episodes: prediction_case(card, episodes)
    results: dict[str, Any] = json.loads(args.out.read_text()) if args.out and args.out.exists() else {}
    for name, case in cases.items():
        if args.only and name not in args.only:
            continue
        results[name] = case()
        print(name, json.dumps(results[name]), flush=True)
        if args.out:
            args.out.write_text(json.dumps(results, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
