"""Figures: top-down episode plots (walls, goals, path, subgoals) and learning curves.

Figures are drawn on matplotlib's Agg canvas directly (``matplotlib.figure.Figure``, never
``pyplot``), so this module works headless and leaves the caller's pyplot backend alone.

* :func:`plot_arena`: the walls and bounds of an environment on an ``Axes``;
* :func:`plot_episode`: one :class:`~sb3_hrlmg.analysis.evaluation.EpisodeRecord` from above, like the
  paper's Figs. 6-7: goals in yellow numbered by the order they were reached (unreached ones hollow
  and grey), the start, the path as small red dots, the proposed subgoals in green;
* :func:`plot_learning_curves`: success rate against training episodes, mean over seeds with a
  min-max (or standard deviation) band, from the batch protocol's JSON-lines curve files;
* :func:`plot_success_against_m`: the paper's Fig. 4, test success against the maze's size m, one
  line per method and one panel per experiment table (``python -m sb3_hrlmg.reproduce fig4_room fig4
  --figure-m FIG.png``).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from sb3_hrlmg.analysis.curves import read_learning_curves
from sb3_hrlmg.analysis.evaluation import EpisodeRecord
from sb3_hrlmg.envs.maze import Maze2DMultiGoalEnv

#: one curve: seed label -> the rows of its curve file
Curves = dict[str, list[dict[str, Any]]]

GOAL_COLOR = "gold"
UNREACHED_COLOR = "0.55"
PATH_COLOR = "tab:red"
SUBGOAL_COLORS = ("limegreen", "darkgreen", "olivedrab")
WALL_COLOR = "0.35"


def new_figure(figsize: tuple[float, float] = (6.0, 6.0)) -> Figure:
    """A figure on an Agg canvas (no pyplot, no display needed)."""
    figure = Figure(figsize=figsize)
    FigureCanvasAgg(figure)
    return figure


def wall_rectangles(env: Any) -> np.ndarray:
    """The walls in the goal plane, ``(k, 4)`` rows ``[x_min, y_min, x_max, y_max]``.

    From the maze's ``wall_rectangles()`` or a MuJoCo task's ``arena.wall_rectangles()``; empty for
    an environment without either.
    """
    unwrapped = getattr(env, "unwrapped", env)
    if hasattr(unwrapped, "wall_rectangles"):
        walls = unwrapped.wall_rectangles()
    elif hasattr(unwrapped, "arena"):
        walls = unwrapped.arena.wall_rectangles()
    else:
        walls = np.zeros((0, 4))
    return np.asarray(walls, dtype=np.float64).reshape(-1, 4)


def y_points_down(env: Any) -> bool:
    """Whether the environment's y grows downwards in its images (the maze's cells are (column, row))."""
    return isinstance(getattr(env, "unwrapped", env), Maze2DMultiGoalEnv)


def _goal_bounds(env: Any) -> np.ndarray | None:
    unwrapped = getattr(env, "unwrapped", env)
    spec = getattr(unwrapped, "goal_spec", None)
    if spec is None:
        return None
    bounds = np.stack([np.asarray(spec.goal_space.low[:2]), np.asarray(spec.goal_space.high[:2])]).astype(float)
    return bounds if np.all(np.isfinite(bounds)) else None


def plot_arena(ax: Axes, env: Any, points: Sequence[np.ndarray] = ()) -> None:
    """Draw the walls of ``env`` and fit the axes to the arena.

    The limits span the walls where there are any, else the goal-space bounds, and every array of
    (x, y) ``points`` given (a path, goals); the maze's y axis is flipped to match its images.

    :param ax: the axes to draw on.
    :param env: the environment (wrappers allowed).
    :param points: extra ``(k, >=2)`` arrays the limits must include.
    """
    walls = wall_rectangles(env)
    for x_min, y_min, x_max, y_max in walls:
        ax.add_patch(Rectangle((x_min, y_min), x_max - x_min, y_max - y_min, color=WALL_COLOR, lw=0, zorder=1))
    extent = [np.asarray(p, dtype=float).reshape(-1, np.asarray(p).shape[-1])[:, :2] for p in points if len(p)]
    if len(walls):
        extent += [walls[:, :2], walls[:, 2:]]
    else:
        bounds = _goal_bounds(env)
        if bounds is not None:
            extent.append(bounds)
            x0, y0 = bounds[0]
            x1, y1 = bounds[1]
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls="--", ec="0.6", lw=1, zorder=1))
    if extent:
        everything = np.concatenate(extent)
        low, high = everything.min(axis=0), everything.max(axis=0)
        margin = 0.03 * float(np.max(high - low) or 1.0)
        ax.set_xlim(low[0] - margin, high[0] + margin)
        ax.set_ylim(low[1] - margin, high[1] + margin)
    if y_points_down(env):
        ax.invert_yaxis()
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")


def draw_episode(ax: Axes, record: EpisodeRecord, env: Any, show_subgoals: bool = True) -> None:
    """Draw one episode on ``ax`` (see :func:`plot_episode`)."""
    goals = np.asarray(record.goals, dtype=float).reshape(len(record.goals), -1)
    path = np.asarray(record.path, dtype=float).reshape(-1, 2)
    subgoals = [(level, np.asarray(sg, dtype=float)) for _, level, sg in record.subgoals] if show_subgoals else []
    points = [path, goals[:, :2]] + [sg[None, :2] for _, sg in subgoals]
    plot_arena(ax, env, points)

    if len(path):
        ax.plot(path[:, 0], path[:, 1], "-", color=PATH_COLOR, lw=0.6, alpha=0.35, zorder=2)
        ax.plot(path[:, 0], path[:, 1], ".", color=PATH_COLOR, ms=2.5, zorder=3, label="path")
        ax.plot(*path[-1], "x", color=PATH_COLOR, ms=9, mew=2, zorder=6, label="end")
    start = np.asarray(record.start, dtype=float)[:2]
    ax.plot(*start, "s", color="tab:blue", mec="k", ms=10, zorder=6, label="start")

    levels = sorted({level for level, _ in subgoals})
    for level in levels:
        xy = np.array([sg[:2] for lv, sg in subgoals if lv == level])
        color = SUBGOAL_COLORS[level % len(SUBGOAL_COLORS)]
        name = "subgoal" if len(levels) == 1 else f"subgoal for level {level} (from {level + 1})"
        ax.scatter(xy[:, 0], xy[:, 1], s=28, marker="o" if level == 0 else "D", c=color, ec="k", lw=0.4, zorder=4)
        ax.scatter([], [], s=28, marker="o" if level == 0 else "D", c=color, ec="k", lw=0.4, label=name)

    order = {index: rank for rank, (index, _) in enumerate(record.reach_order, start=1)}
    reached = np.array([i in order for i in range(len(goals))], dtype=bool)
    if reached.any():
        ax.scatter(goals[reached, 0], goals[reached, 1], s=340, c=GOAL_COLOR, ec="k", zorder=5, label="goal (reached)")
    if (~reached).any():
        ax.scatter(
            goals[~reached, 0],
            goals[~reached, 1],
            s=340,
            facecolors="none",
            edgecolors=UNREACHED_COLOR,
            linewidths=2,
            zorder=5,
            label="goal (not reached)",
        )
    for index, rank in order.items():
        ax.annotate(
            str(rank), (goals[index, 0], goals[index, 1]), ha="center", va="center", fontsize=9, weight="bold", zorder=7
        )
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)


def plot_episode(
    record: EpisodeRecord,
    env: Any,
    path: str | Path,
    title: str | None = None,
    show_subgoals: bool = True,
    dpi: int = 110,
) -> Path:
    """Save a top-down PNG of one episode (the paper's Figs. 6-7 style).

    :param record: the episode, from :func:`~sb3_hrlmg.analysis.evaluation.run_episodes`.
    :param env: its environment (for the walls and bounds).
    :param path: the PNG to write (folders are created).
    :param title: the title (default: the outcome).
    :param show_subgoals: draw the proposed subgoals.
    :return: ``path``.
    """
    figure = new_figure((7.8, 5.6))
    ax = figure.add_subplot()
    draw_episode(ax, record, env, show_subgoals=show_subgoals)
    outcome = "all goals reached" if record.success else f"{record.goals_reached}/{len(record.goals)} goals reached"
    ax.set_title(title or f"{outcome}, {record.length} steps", fontsize=10)
    figure.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=dpi)
    return out


# ------------------------------------------------------------------- learning curves
def _as_runs(
    folders_or_runs: Mapping[str, Any] | Sequence[Any] | str | Path, labels: Sequence[str] | None
) -> dict[str, Curves]:
    """Label -> curves, from folders/files, already-read curves, or a mapping of either."""
    if isinstance(folders_or_runs, str | Path):
        folders_or_runs = [folders_or_runs]
    if isinstance(folders_or_runs, Mapping):
        items = list(folders_or_runs.items())
        if labels is not None:
            items = [(label, value) for label, (_, value) in zip(labels, items, strict=True)]
    else:
        values = list(folders_or_runs)
        names = list(labels) if labels is not None else [_default_label(v, i) for i, v in enumerate(values)]
        if len(names) != len(values):
            raise ValueError(f"got {len(names)} labels for {len(values)} runs")
        items = list(zip(names, values, strict=True))
    runs: dict[str, Curves] = {}
    for label, value in items:
        curves = read_learning_curves(value) if isinstance(value, str | Path) else dict(value)
        if not curves:
            raise ValueError(f"run {label!r}: no curve rows found in {value}")
        runs[str(label)] = curves
    return runs


def _default_label(value: Any, index: int) -> str:
    return Path(value).name if isinstance(value, str | Path) else f"run {index}"


def aggregate_curves(curves: Curves, metric: str = "success_rate", x: str = "train_episodes") -> dict[str, np.ndarray]:
    """The seeds of one run on a common x grid.

    Where every seed has the same x values they are used as they are; otherwise each seed is
    interpolated onto the union of the x values up to the last one that every seed reached.

    :return: ``x``, ``mean``, ``std``, ``min``, ``max`` (1-D) and ``values`` ``(n_seeds, len(x))``.
    """
    series = []
    for rows in curves.values():
        xs = np.array([float(row[x]) for row in rows])
        ys = np.array([float(row[metric]) for row in rows])
        order = np.argsort(xs, kind="stable")
        series.append((xs[order], ys[order]))
    if not series:
        raise ValueError("no seeds to aggregate")
    if all(len(xs) == len(series[0][0]) and np.array_equal(xs, series[0][0]) for xs, _ in series):
        grid = series[0][0]
        values = np.stack([ys for _, ys in series])
    else:
        last = min(xs[-1] for xs, _ in series)
        grid = np.unique(np.concatenate([xs[xs <= last] for xs, _ in series]))
        values = np.stack([np.interp(grid, xs, ys) for xs, ys in series])
    return {
        "x": grid,
        "mean": values.mean(axis=0),
        "std": values.std(axis=0),
        "min": values.min(axis=0),
        "max": values.max(axis=0),
        "values": values,
    }


def plot_learning_curves(
    folders_or_runs: Mapping[str, Any] | Sequence[Any] | str | Path,
    path: str | Path,
    labels: Sequence[str] | None = None,
    metric: str = "success_rate",
    x: str = "train_episodes",
    band: str = "minmax",
    show_seeds: bool = True,
    title: str | None = None,
) -> Path:
    """Save a PNG of ``metric`` against ``x`` per run: the mean over seeds, a band, the seeds faintly.

    :param folders_or_runs: curve folders of the batch protocol (or single curve files), already
        read curves (:func:`~sb3_hrlmg.analysis.curves.read_learning_curves`), or a mapping label -> either.
    :param path: the PNG to write (folders are created).
    :param labels: legend labels, one per run (default: the mapping's keys or the folder names).
    :param metric: the curve column on the y axis (``success_rate``, ``goals_reached``, ``ep_len``).
    :param x: the curve column on the x axis (``train_episodes``, ``timesteps``, ``wall_time_s``).
    :param band: ``"minmax"`` (the range over seeds) or ``"std"`` (mean +- one standard deviation).
    :param show_seeds: also draw every seed as a thin line.
    :param title: the title.
    :return: ``path``.
    """
    if band not in ("minmax", "std"):
        raise ValueError(f"band must be 'minmax' or 'std', got {band!r}")
    runs = _as_runs(folders_or_runs, labels)
    figure = new_figure((7.0, 4.5))
    ax = figure.add_subplot()
    for index, (label, curves) in enumerate(runs.items()):
        color = f"C{index % 10}"
        agg = aggregate_curves(curves, metric, x)
        n_seeds = agg["values"].shape[0]
        if band == "minmax":
            low, high, band_name = agg["min"], agg["max"], "min-max"
        else:
            low, high, band_name = agg["mean"] - agg["std"], agg["mean"] + agg["std"], "± std"
        if show_seeds and n_seeds > 1:
            for values in agg["values"]:
                ax.plot(agg["x"], values, color=color, lw=0.6, alpha=0.3)
        if n_seeds > 1:
            ax.fill_between(agg["x"], low, high, color=color, alpha=0.2, lw=0)
        name = f"{label} (mean of {n_seeds} seeds, {band_name})" if n_seeds > 1 else f"{label} (1 seed)"
        ax.plot(
            agg["x"], agg["mean"], color=color, lw=1.8, marker="o" if len(agg["x"]) < 30 else None, ms=3, label=name
        )
    ax.set_xlabel(x.replace("_", " "))
    ax.set_ylabel(metric.replace("_", " "))
    if metric == "success_rate":
        ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    if title:
        ax.set_title(title, fontsize=10)
    figure.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110)
    return out


# ------------------------------------------------------------------- Fig. 4: success against m
def success_against_m(table: Mapping[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """Per method (a group's label), the points of an experiment table (the runner's ``table.json``)
    against the maze's size m, sorted by m: ``{"m", "mean", "std", "partial", "seeds", "paper"}``, where
    ``mean`` and ``std`` are ``None`` for a group with no batch yet (its paper value is still drawn).
    Groups without an ``m`` in their environment's keywords are left out."""
    points: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for group in table["groups"]:
        m = group["env_kwargs"].get("m")
        if m is None:
            continue
        success = group["metrics"].get("success_rate")
        paper = group.get("paper") or {}
        points[group["label"]].append(
            {
                "m": int(m),
                "mean": None if success is None else float(success["mean"]),
                "std": None if success is None else float(success["std"]),
                "partial": bool(group.get("partial", False)),
                "seeds": 0 if success is None else len(success["per_seed"]),
                "paper": paper.get("success_rate"),
            }
        )
    return {label: sorted(values, key=lambda point: point["m"]) for label, values in points.items()}


def plot_success_against_m(tables: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Draw the paper's Fig. 4 from experiment tables into ``path``: one panel per table, per method the
    mean test success of its finished seeds at each m with their standard deviation as a band, and the
    paper's values where a group lists them (dashed). A group none of whose seeds has finished is an
    open marker (its latest batches); one with no batch is not drawn.

    :param tables: the runner's ``table.json`` contents (:func:`sb3_hrlmg.experiments.tables.write_table`).
    :param path: the figure (``.png``).
    :return: its path.
    """
    figure = new_figure((5.2 * len(tables), 4.0))
    axes = figure.subplots(1, len(tables), squeeze=False)[0]
    for ax, table in zip(axes, tables, strict=True):
        every_m: set[int] = set()
        for index, (label, all_points) in enumerate(success_against_m(table).items()):
            color = f"C{index}"
            every_m.update(point["m"] for point in all_points)
            points = [point for point in all_points if point["mean"] is not None]
            ms = [point["m"] for point in points]
            means = [point["mean"] for point in points]
            low = [max(point["mean"] - point["std"], 0.0) for point in points]
            high = [min(point["mean"] + point["std"], 1.0) for point in points]
            ax.plot(ms, means, "-", color=color, label=label)
            ax.fill_between(ms, low, high, color=color, alpha=0.2, linewidth=0)
            for point in points:
                face = "none" if point["partial"] else color
                ax.plot(point["m"], point["mean"], "o", color=color, markerfacecolor=face)
            paper = [(point["m"], point["paper"]) for point in all_points if point["paper"] is not None]
            if paper:
                ax.plot(*zip(*paper, strict=True), "--", color=color, alpha=0.7, label=f"{label}: paper")
        ax.set_title(table["experiment"])
        ax.set_xticks(sorted(every_m))
        ax.set_xlabel("m (the maze is (11 + 2m) cells wide)")
        ax.set_ylabel("test success (deterministic episodes)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    figure.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110)
    return out


__all__ = [
    "aggregate_curves",
    "draw_episode",
    "new_figure",
    "plot_arena",
    "plot_episode",
    "plot_learning_curves",
    "plot_success_against_m",
    "success_against_m",
    "wall_rectangles",
    "y_points_down",
]
