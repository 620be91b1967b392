"""benchmarks/goal_chain_diagnosis.py: the split of multi-goal success along the goal chain adds up."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from sb3_hrlmg import HRLMG

ROOT = Path(__file__).resolve().parents[1]


def test_chain_report_links_add_up() -> None:
    spec = importlib.util.spec_from_file_location(
        "goal_chain_diagnosis", ROOT / "benchmarks" / "goal_chain_diagnosis.py"
    )
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["goal_chain_diagnosis"] = module
    spec.loader.exec_module(module)

    model = HRLMG("PointMultiGoal-v0", seed=0, selector="nearest")
    report = module.chain_report(model, "PointMultiGoal-v0", n_goals=2, episodes=4, seed=0)
    first, second = report["links"]
    assert first["episodes_at_start"] == 4
    assert second["episodes_at_start"] == first["reached"]
    assert report["goals_reached"] * 4 == first["reached"] + second["reached"]
    assert report["success_rate"] * 4 == second["reached"]
    assert report["failed_fallen"] + report["failed_standing"] == 4 - second["reached"]
    assert "goal 2" in module.format_report(report)
