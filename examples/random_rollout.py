"""A random-policy rollout in each environment, drawn from above and rendered.

For every environment id (or the one given with ``--env``) one episode is played with uniformly
random actions for at most ``--steps`` steps. Two files are written per environment into ``--out``:

* ``<id>_topdown.png``: the arena walls, the desired goals (reached ones in yellow, numbered in the
  order reached), the start and the achieved (x, y) path (``sb3_hrlmg.analysis.plotting.plot_episode``);
* ``<id>_frame.png``: one ``render_mode="rgb_array"`` frame at the end of the rollout, where
  rendering works on this machine (MuJoCo renders offscreen with ``MUJOCO_GL=egl``, the default
  here when the variable is unset).

Usage::

    python examples/random_rollout.py                                 # every environment
    python examples/random_rollout.py --env AntMultiGoal-v0 --n-goals 5 --steps 500 --out /tmp/ro
"""

from __future__ import annotations

import os

# Headless by default; both must be set before mujoco / matplotlib are imported.
os.environ.setdefault("MUJOCO_GL", "egl")
import matplotlib

matplotlib.use("Agg")

import argparse
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np

import sb3_hrlmg
from sb3_hrlmg.analysis.evaluation import EpisodeRecord, EpisodeRecorder
from sb3_hrlmg.analysis.plotting import plot_episode


def make_env(env_id: str, n_goals: int | None, render: bool) -> gym.Env:
    kwargs: dict[str, Any] = {} if n_goals is None else {"n_goals": n_goals}
    if render:
        kwargs["render_mode"] = "rgb_array"
    return gym.make(env_id, **kwargs)


def rollout(
    env_id: str, n_goals: int | None, steps: int, seed: int, render: bool
) -> tuple[EpisodeRecord, gym.Env, np.ndarray | None, str | None]:
    """One random episode: its record, the (closed) environment, the last frame or why there is none."""
    try:
        env = make_env(env_id, n_goals, render)
    except Exception as error:  # an environment without rgb_array support still gets its plot
        if not render:
            raise
        print(f"  {env_id}: cannot make with render_mode='rgb_array' ({error}); plotting only")
        return rollout(env_id, n_goals, steps, seed, render=False)

    env.action_space.seed(seed)
    recorder = EpisodeRecorder(env)
    recorder.start(*env.reset(seed=seed))
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        recorder.step(obs, float(reward), info)
        if terminated or truncated:
            break

    frame, render_error = None, None
    if render:
        try:
            image = env.render()
            frame = None if image is None else np.asarray(image)
        except Exception as error:  # no GL on this machine: the plot is still useful
            render_error = f"{type(error).__name__}: {error}"
    env.close()
    return recorder.finish(), env, frame, render_error


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--env", default=None, help="one environment id (default: every registered id)")
    parser.add_argument("--n-goals", type=int, default=None, help="goals per episode (default: env default)")
    parser.add_argument("--steps", type=int, default=300, help="at most this many steps (default: 300)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the reset and the actions (default: 0)")
    parser.add_argument("--out", type=Path, default=Path("outputs/random_rollout"), help="output folder (created)")
    parser.add_argument("--no-render", action="store_true", help="skip the rendered frames")
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps must be >= 1")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    ids = [args.env] if args.env else list(sb3_hrlmg.ENV_ENTRY_POINTS)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"random rollouts ({args.steps} steps at most, seed {args.seed}, MUJOCO_GL={os.environ['MUJOCO_GL']})")
    for env_id in ids:
        record, env, frame, render_error = rollout(env_id, args.n_goals, args.steps, args.seed, not args.no_render)
        topdown = args.out / f"{env_id}_topdown.png"
        status = "all goals reached" if record.success else f"{record.goals_reached}/{len(record.goals)} reached"
        plot_episode(record, env, topdown, title=f"{env_id}\nrandom policy, {record.length} steps, {status}")
        print(
            f"  {env_id}: {record.length} steps, {record.goals_reached}/{len(record.goals)} goals reached -> {topdown}"
        )
        if frame is not None:
            frame_path = args.out / f"{env_id}_frame.png"
            plt.imsave(frame_path, frame)
            print(f"  {env_id}: rendered frame {frame.shape[1]}x{frame.shape[0]} -> {frame_path}")
        elif render_error:
            print(f"  {env_id}: rendering failed ({render_error}); only the top-down plot was written")
    print(f"files are in {args.out.resolve()}")


if __name__ == "__main__":
    main()
