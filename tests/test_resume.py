"""A run stopped after a batch and resumed from its checkpoint is the uninterrupted run, curve row for row."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from sb3_hrlmg.experiments.protocol import train_cell
from sb3_hrlmg.experiments.spec import BatchProtocol

POINT = {"max_episode_steps": 30}
# past learning_starts from the first batch: every learner updates, the selector explores and learns
HYPER = dict(learning_starts=0, gradient_steps=2, batch_size=32, buffer_size=5000, selector_learning_starts=2)
PROTOCOL = BatchProtocol(batch_episodes=3, test_episodes=3, max_batches=4)
#: what differs between two identical runs: the clock, the memory and where and how they were run
RUN_KEYS = {"wall_time_s", "peak_rss_mb", "commit", "run_args"}


class Killed(Exception):
    """Stands for a kill of the process after a checkpoint."""


def rows(out: Path) -> list[dict[str, Any]]:
    lines = (out / "curve_seed0.jsonl").read_text().splitlines()
    return [{key: value for key, value in json.loads(line).items() if key not in RUN_KEYS} for line in lines]


@pytest.mark.parametrize("algo", ["hrlmg", "hac"])
def test_a_resumed_run_is_the_uninterrupted_run(algo: str, tmp_path: Path) -> None:
    hyper = HYPER if algo == "hrlmg" else {k: v for k, v in HYPER.items() if not k.startswith("selector")}
    whole, stopped = tmp_path / "whole", tmp_path / "stopped"
    train_cell(algo, "PointMultiGoal-v0", POINT, hyper, 0, PROTOCOL, whole)

    saved = 0

    def kill_after_second_checkpoint(point: str) -> None:
        nonlocal saved
        if point == "checkpoint_saved":
            saved += 1
            if saved == 2:
                raise Killed

    with pytest.raises(Killed):
        train_cell(algo, "PointMultiGoal-v0", POINT, hyper, 0, PROTOCOL, stopped, fault=kill_after_second_checkpoint)
    train_cell(algo, "PointMultiGoal-v0", POINT, hyper, 0, PROTOCOL, stopped, resume=True)

    expected, got = rows(whole), rows(stopped)
    assert [row["batch"] for row in got] == [1, 2, 3, 4]
    # the test episodes differ from batch to batch, so equality is not vacuous
    assert len({row["path_length"] for row in expected}) > 1
    assert got == expected
