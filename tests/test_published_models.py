"""The trained models published in models/ load without training and reproduce their recorded success.

Each card in ``models/models.json`` records the command that trained the model, its commit and
hyperparameters, and a deterministic evaluation. This test evaluates every model with
``sb3_hrlmg.enjoy --model`` on other episodes (another seed) and checks that the success rate lies
within the sampling spread of the recorded one (three binomial standard errors of both estimates).
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import pytest

from sb3_hrlmg import enjoy

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
CARDS = json.loads((ROOT / "models" / "models.json").read_text())
#: episodes per model here: the Ant's are 1,000 steps long, so fewer of them
EPISODES = {"AntMultiGoal-v0": 20, "AntFourRoomsMultiGoal-v0": 20}


@pytest.mark.parametrize("card", CARDS, ids=[card["name"] for card in CARDS])
def test_published_model_reproduces_its_success_rate(card: dict, tmp_path: Path) -> None:
    assert (ROOT / card["file"]).is_file(), f"{card['file']} is listed in models/models.json but missing"
    for key in ("trained_by", "commit", "hyperparams", "evaluation"):
        assert card.get(key), f"card {card['name']} lacks {key}"
    episodes = EPISODES.get(card["env"], 50)
    env_kwargs = [f"{key}:{value}" for key, value in card["env_kwargs"].items()]
    report_path = tmp_path / "report.json"
    argv = ["--algo", card["algo"], "--env", card["env"], "--model", str(ROOT / card["file"])]
    argv += ["--n-eval-episodes", str(episodes), "--seed", "12345", "--json", str(report_path), "--verbose", "0"]
    enjoy.main([*argv, "--env-kwargs", *env_kwargs])
    report = json.loads(report_path.read_text())
    recorded = card["evaluation"]
    p, n = recorded["success_rate"], recorded["episodes"]
    spread = 3.0 * math.sqrt(max(p * (1.0 - p), 0.05) * (1.0 / n + 1.0 / episodes))
    assert abs(report["success_rate"] - p) <= spread, (report["success_rate"], p, spread)
