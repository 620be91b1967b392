"""A random-policy rollout in each environment, drawn from above and rendered.

For every environment id (or the one given with ``--env``) one episode is played with uniformly
random actions for at most ``--steps`` steps. Two files are written per environment into ``--out``:

* ``<id>_topdown.png``: the arena walls, the desired goals (reached ones in another colour), the
  start and the achieved (x, y) path;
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

import sb3_hrlmg


@dataclass
class Rollout:
    """What one random episode produced."""

    env_id: str
    path: np.ndarray  # (T + 1, 2): achieved (x, y) after reset and after every step
    goals: np.ndarray  # (n_goals, goal_dim)
    reached: np.ndarray  # (n_goals,) at the end
    walls: np.ndarray  # (k, 4): [x_min, y_min, x_max, y_max]
    goal_low: np.ndarray  # (2,) goal-space bounds in x, y
    goal_high: np.ndarray
    steps: int
    success: bool
    frame: np.ndarray | None
    render_error: str | None
    y_down: bool  # the maze's y grows downwards, as in its rendered image


def wall_rectangles(unwrapped: Any) -> np.ndarray:
    """The arena's walls in the goal plane, from the maze itself or from a MuJoCo arena."""
    if hasattr(unwrapped, "wall_rectangles"):
        walls = unwrapped.wall_rectangles()
    elif hasattr(unwrapped, "arena"):
        walls = unwrapped.arena.wall_rectangles()
    else:
        walls = np.zeros((0, 4))
    return np.asarray(walls, dtype=np.float64).reshape(-1, 4)


def make_env(env_id: str, n_goals: int | None, render: bool) -> gym.Env:
    kwargs: dict[str, Any] = {} if n_goals is None else {"n_goals": n_goals}
    if render:
        kwargs["render_mode"] = "rgb_array"
    return gym.make(env_id, **kwargs)


def rollout(env_id: str, n_goals: int | None, steps: int, seed: int, render: bool) -> Rollout:
    try:
        env = make_env(env_id, n_goals, render)
    except Exception as error:  # an environment without rgb_array support still gets its plot
        if not render:
            raise
        print(f"  {env_id}: cannot make with render_mode='rgb_array' ({error}); plotting only")
        return rollout(env_id, n_goals, steps, seed, render=False)

    env.action_space.seed(seed)
    obs, info = env.reset(seed=seed)
    goals = np.array(obs["desired_goals"])
    path = [np.array(obs["achieved_goal"][:2])]
    t = 0
    for t in range(1, steps + 1):  # noqa: B007 (t is the number of steps taken)
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        path.append(np.array(obs["achieved_goal"][:2]))
        if terminated or truncated:
            break

    frame, render_error = None, None
    if render:
        try:
            image = env.render()
            frame = None if image is None else np.asarray(image)
        except Exception as error:  # no GL on this machine: the plot is still useful
            render_error = f"{type(error).__name__}: {error}"

    unwrapped: Any = env.unwrapped
    goal_space = unwrapped.goal_spec.goal_space
    result = Rollout(
        env_id=env_id,
        path=np.stack(path),
        goals=goals,
        reached=np.array(obs["reached"], dtype=bool),
        walls=wall_rectangles(unwrapped),
        goal_low=np.asarray(goal_space.low[:2], dtype=np.float64),
        goal_high=np.asarray(goal_space.high[:2], dtype=np.float64),
        steps=t,
        success=bool(info.get("is_success", False)),
        frame=frame,
        render_error=render_error,
        y_down=env_id.startswith("Maze"),
    )
    env.close()
    return result


def plot_topdown(result: Rollout, out: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 6))
    for x_min, y_min, x_max, y_max in result.walls:
        ax.add_patch(Rectangle((x_min, y_min), x_max - x_min, y_max - y_min, color="0.35", lw=0))
    ax.plot(result.path[:, 0], result.path[:, 1], "-", color="tab:blue", lw=1, alpha=0.8, label="path")
    ax.plot(*result.path[0], "o", color="tab:blue", ms=9, label="start")
    ax.plot(*result.path[-1], "x", color="tab:blue", ms=9, mew=2, label="end")
    open_goals, done_goals = result.goals[~result.reached], result.goals[result.reached]
    ax.scatter(open_goals[:, 0], open_goals[:, 1], marker="*", s=260, c="gold", edgecolors="k", label="goal")
    if len(done_goals):
        ax.scatter(
            done_goals[:, 0],
            done_goals[:, 1],
            marker="*",
            s=260,
            c="tab:green",
            edgecolors="k",
            label="reached",
        )
    for i, goal in enumerate(result.goals):
        ax.annotate(str(i), goal[:2], textcoords="offset points", xytext=(7, 7))

    # Axis limits: the walls where there are any, else the goal-space bounds, else the data.
    points = [result.path, result.goals[:, :2]]
    if len(result.walls):
        points += [result.walls[:, :2], result.walls[:, 2:]]
    else:
        bounds = np.stack([result.goal_low, result.goal_high])
        if np.all(np.isfinite(bounds)):
            points.append(bounds)
    everything = np.concatenate(points)
    low, high = everything.min(axis=0), everything.max(axis=0)
    margin = 0.03 * float(np.max(high - low) or 1.0)
    ax.set_xlim(low[0] - margin, high[0] + margin)
    ax.set_ylim(low[1] - margin, high[1] + margin)
    if result.y_down:
        ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    status = "all goals reached" if result.success else f"{int(result.reached.sum())}/{len(result.goals)} reached"
    ax.set_title(f"{result.env_id}\nrandom policy, {result.steps} steps, {status}", fontsize=10)
    ax.legend(loc="best", fontsize=8, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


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
        result = rollout(env_id, args.n_goals, args.steps, args.seed, render=not args.no_render)
        topdown = args.out / f"{env_id}_topdown.png"
        plot_topdown(result, topdown)
        print(
            f"  {env_id}: {result.steps} steps, {int(result.reached.sum())}/{len(result.goals)} goals reached"
            f" -> {topdown}"
        )
        if result.frame is not None:
            frame_path = args.out / f"{env_id}_frame.png"
            plt.imsave(frame_path, result.frame)
            print(f"  {env_id}: rendered frame {result.frame.shape[1]}x{result.frame.shape[0]} -> {frame_path}")
        elif result.render_error:
            print(f"  {env_id}: rendering failed ({result.render_error}); only the top-down plot was written")
    print(f"files are in {args.out.resolve()}")


if __name__ == "__main__":
    main()
