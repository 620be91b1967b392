"""The paper's Fig. 4 from the runner's tables: test success against the maze's size m, one line per method.

Reads the ``table.json`` that ``python -m sb3_hrlmg.reproduce fig4_room`` (or ``fig4``) writes and draws,
per method (a group's label), the mean success of its finished seeds at each m with their standard
deviation as a band, and the paper's values where a group lists them (a dashed line per label). One
panel per table, so the calibrated room and the perfect maze sit side by side. A group none of whose
seeds has finished is drawn as an open marker (its latest batches), one with no batch not at all.

Example (the README's figure)::

    python benchmarks/plot_fig4.py results/reproduce/fig4_room/table.json results/reproduce/fig4/table.json \\
        --out results/fig4.png
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sb3_hrlmg.plotting import new_figure


def series(table: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """Per label, the points ``{"m", "mean", "std", "partial", "seeds", "paper"}`` of its groups, sorted by
    m; ``mean`` and ``std`` are None for a group with no batch yet (its paper value still drawn)."""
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


def plot_tables(tables: Sequence[dict[str, Any]], out: str | Path) -> None:
    """Draw one panel per table (see the module docstring) into ``out``."""
    figure = new_figure((5.2 * len(tables), 4.0))
    axes = figure.subplots(1, len(tables), squeeze=False)[0]
    for ax, table in zip(axes, tables, strict=True):
        every_m: set[int] = set()
        for index, (label, all_points) in enumerate(series(table).items()):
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
        ax.set_ylabel("test success (20 deterministic episodes)")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    figure.tight_layout()
    figure.savefig(out, dpi=110)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("tables", nargs="+", help="the runner's table.json files, one panel each")
    parser.add_argument("--out", required=True, help="the figure's path (.png)")
    args = parser.parse_args(argv)
    tables = [json.loads(Path(path).read_text()) for path in args.tables]
    plot_tables(tables, args.out)
    print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
