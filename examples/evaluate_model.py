"""Evaluate a saved HRL-MG or HAC model: a report, top-down path plots and, optionally, a video.

The model is loaded from its ``.zip`` (the algorithm is read from the file unless ``--algo`` is
given), ``--episodes`` deterministic episodes are played with :func:`sb3_hrlmg.analysis.evaluation.run_episodes`
and written to ``--out``:

* ``report.json``: the command's settings, the success rate, the mean and std of the goals reached,
  the episode length and return, the files written, and every episode's record (path, goal order,
  subgoals), in the layout of :func:`sb3_hrlmg.analysis.evaluation.evaluation_report` (the one
  ``python -m sb3_hrlmg.enjoy --report --json`` writes);
* ``episode_<k>.png``: the first ``--plots`` episodes from above (walls, goals numbered in the order
  reached, the path in red, the subgoals proposed in green);
* with ``--video``: ``episode_0.mp4`` (``episode_0.gif`` when no ffmpeg is available), the first
  evaluation episode played again on a rendering environment with the hierarchy's subgoals shown as
  green markers. MuJoCo renders headless with ``MUJOCO_GL=egl``.

Usage::

    python examples/evaluate_model.py --model hrlmg_point.zip --env PointMultiGoal-v0 --episodes 50 \\
        --out outputs/eval_point --video
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # before mujoco is imported

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import sb3_hrlmg  # registers the environments
from sb3_hrlmg.analysis.evaluation import EpisodeRecord, evaluation_report, format_summary, run_episodes, summarize
from sb3_hrlmg.analysis.plotting import plot_episode
from sb3_hrlmg.registry import algorithm_names, entry_of, get_algorithm


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--model", type=Path, required=True, help="the saved model (.zip)")
    parser.add_argument(
        "--algo", choices=algorithm_names(hierarchical=True), default=None, help="default: read from the zip"
    )
    parser.add_argument("--env", default="PointMultiGoal-v0", help="environment id (default: PointMultiGoal-v0)")
    parser.add_argument("--n-goals", type=int, default=None, help="goals per episode (default: the model's)")
    parser.add_argument("--env-kwargs", default="{}", help="JSON dict of extra environment kwargs")
    parser.add_argument("--max-episode-steps", type=int, default=None, help="step limit (default: the env's)")
    parser.add_argument("--episodes", type=int, default=10, help="evaluation episodes (default: 10)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first reset (default: 0)")
    parser.add_argument("--stochastic", action="store_true", help="act with exploration noise")
    parser.add_argument("--plots", type=int, default=5, help="path plots of the first episodes (default: 5)")
    parser.add_argument("--out", type=Path, default=Path("outputs/evaluation"), help="output folder (created)")
    parser.add_argument("--video", action="store_true", help="also render the first episode to a video")
    parser.add_argument("--video-size", type=int, default=480, help="frame width and height, MuJoCo ids")
    parser.add_argument("--fps", type=int, default=None, help="video frame rate (default: 30; the maze's 10)")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error("--episodes must be >= 1")
    if not args.model.exists() and args.model.with_suffix(".zip").exists():
        args.model = args.model.with_suffix(".zip")
    if not args.model.exists():
        parser.error(f"--model {args.model} does not exist")
    return args


def make_env(args: argparse.Namespace, n_goals: int, render: bool) -> gym.Env:
    kwargs: dict[str, Any] = {"n_goals": n_goals, **json.loads(args.env_kwargs)}
    if args.max_episode_steps is not None:
        kwargs["max_episode_steps"] = args.max_episode_steps
    if render:
        kwargs["render_mode"] = "rgb_array"
        if not args.env.startswith("Maze"):
            kwargs.setdefault("width", args.video_size)
            kwargs.setdefault("height", args.video_size)
    return gym.make(args.env, **kwargs)


def write_video(frames: list[np.ndarray], path: Path, fps: int) -> Path:
    """An MP4 through imageio-ffmpeg, else a GIF; returns the file written."""
    import imageio.v3 as iio

    # H.264 in yuv420p wants sizes that are multiples of 16: pad with the edge colour
    height, width = frames[0].shape[:2]
    pad = ((0, -height % 16), (0, -width % 16), (0, 0))
    images = np.stack([np.pad(np.asarray(frame)[..., :3], pad, mode="edge") for frame in frames]).astype(np.uint8)
    try:
        import imageio_ffmpeg  # noqa: F401

        out = path.with_suffix(".mp4")
        iio.imwrite(out, images, fps=fps, codec="libx264", plugin="FFMPEG")
    except Exception as error:  # no ffmpeg: a GIF needs only pillow
        print(f"  no MP4 ({type(error).__name__}: {error}); writing a GIF")
        out = path.with_suffix(".gif")
        iio.imwrite(out, images, duration=1000 / fps, loop=0)
    return out


def episode_line(index: int, record: EpisodeRecord) -> str:
    order = " -> ".join(f"{goal}@{step}" for goal, step in record.reach_order) or "none"
    outcome = "success" if record.success else "failure"
    return (
        f"  episode {index:3d}: {outcome}, {record.goals_reached}/{len(record.goals)} goals, {record.length} steps, "
        f"goals reached (index@step): {order}, {len(record.subgoals)} subgoals"
    )


def main(argv: list[str] | None = None) -> dict[str, Any]:
    args = parse_args(argv)
    if args.algo is None:
        model = sb3_hrlmg.load(args.model, device="cpu")  # the class that saved the zip
    else:
        model = get_algorithm(args.algo).cls.load(args.model, device="cpu")
    entry = entry_of(model)
    algo = entry.name if entry is not None else type(model).__name__.lower()
    space: Any = model.observation_space
    n_goals = args.n_goals or int(space["reached"].n)
    env = make_env(args, n_goals, render=False)
    args.out.mkdir(parents=True, exist_ok=True)
    deterministic = not args.stochastic
    print(f"{algo.upper()} {args.model} on {args.env} with {n_goals} goals: {args.episodes} episodes, seed {args.seed}")

    started = time.time()
    records = run_episodes(model, env, args.episodes, deterministic=deterministic, seed=args.seed)
    elapsed = time.time() - started
    for index, record in enumerate(records):
        print(episode_line(index, record))
    summary = summarize(records)
    print("evaluation: " + format_summary(summary))

    plots = []
    for index, record in enumerate(records[: args.plots]):
        title = (
            f"{algo.upper()} on {args.env}, episode {index}: "
            f"{record.goals_reached}/{len(record.goals)} goals, {record.length} steps"
        )
        plots.append(str(plot_episode(record, env, args.out / f"episode_{index}.png", title=title)))
    if plots:
        print(f"path plots: {', '.join(plots)}")

    video = None
    if args.video:
        render_env = make_env(args, n_goals, render=True)
        (replay,) = run_episodes(model, render_env, 1, deterministic=deterministic, seed=args.seed, render=True)
        fps = args.fps or (10 if args.env.startswith("Maze") else 30)
        video = str(write_video(replay.frames, args.out / "episode_0", fps))
        render_env.close()
        print(f"video: {video} ({len(replay.frames)} frames, {replay.length} steps, {replay.goals_reached} goals)")
    env.close()

    env_kwargs = {"n_goals": n_goals, **json.loads(args.env_kwargs)}
    if args.max_episode_steps is not None:
        env_kwargs["max_episode_steps"] = args.max_episode_steps
    report = evaluation_report(
        records,
        algo=algo,
        env_id=args.env,
        model_path=args.model,
        env_kwargs=env_kwargs,
        n_goals=n_goals,
        deterministic=deterministic,
        seed=args.seed,
        elapsed_s=elapsed,
        files={"plots": plots, "video": video},
    )
    report_path = args.out / "report.json"
    report_path.write_text(json.dumps(report, indent=1))
    print(f"report: {report_path}")
    return report


if __name__ == "__main__":
    main(sys.argv[1:])
