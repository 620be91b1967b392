"""benchmarks/plot_fig4.py: success against m from the runner's tables."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from benchmark_scripts import load_benchmark

plot_fig4 = load_benchmark("plot_fig4")


def group(label: str, m: int, rates: list[float] | None, paper: float | None = None) -> dict[str, Any]:
    metrics = (
        {} if rates is None else {"success_rate": {"mean": sum(rates) / len(rates), "std": 0.0, "per_seed": rates}}
    )
    return {
        "label": label,
        "env_kwargs": {"m": m, "n_goals": 2},
        "metrics": metrics,
        "partial": False,
        "paper": None if paper is None else {"success_rate": paper, "text": ""},
    }


def test_series_per_method_sorted_by_m_and_the_figure_is_written(tmp_path: Path) -> None:
    table = {
        "experiment": "fig4_room",
        "groups": [
            group("HRL-MG", 5, [1.0, 0.9], paper=1.0),
            group("HRL-MG", 0, [1.0], paper=1.0),
            group("HRL-MG", 19, None, paper=0.8),  # not run yet: its paper value only
            group("Q-learning", 5, [0.0, 0.0]),
        ],
    }
    lines = plot_fig4.series(table)
    assert [point["m"] for point in lines["HRL-MG"]] == [0, 5, 19]
    assert lines["HRL-MG"][1]["mean"] == 0.95 and lines["HRL-MG"][2]["mean"] is None
    assert lines["HRL-MG"][2]["paper"] == 0.8 and lines["Q-learning"][0]["seeds"] == 2
    out = tmp_path / "fig4.png"
    assert plot_fig4.main([str(path) for path in _write(tmp_path, [table, table])] + ["--out", str(out)]) == 0
    assert out.stat().st_size > 0


def _write(folder: Path, tables: list[dict[str, Any]]) -> list[Path]:
    paths = []
    for index, table in enumerate(tables):
        path = folder / f"table{index}.json"
        path.write_text(json.dumps(table))
        paths.append(path)
    return paths
