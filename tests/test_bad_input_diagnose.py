"""``python -m sb3_hrlmg.diagnose`` given an environment its diagnosis does not support, or one that does not
fit the model: a usage error that names the flag and the accepted ids, not a traceback from deep inside.

The inputs are kept here so that they can be run again (see tests/test_bad_input.py).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from sb3_hrlmg.diagnose.__main__ import main

MODELS = Path(__file__).resolve().parent.parent / "models"
POINT, MAZE = str(MODELS / "hrlmg_point2.zip"), str(MODELS / "hrlmg_maze5.zip")
FITS_POINT = "environments whose observations and actions fit the model: PointMultiGoal-v0, PointFourRoomsMultiGoal-v0"

USAGE_ERRORS: list[tuple[str, list[str], str]] = [
    # the falls read an ant's 5-D subgoals and its falls
    (
        "falls on the point",
        ["falls", "precursors", "--model", POINT, "--env", "PointMultiGoal-v0", "--episodes", "1"],
        "--env 'PointMultiGoal-v0': this diagnosis supports AntMultiGoal-v0, AntFourRoomsMultiGoal-v0",
    ),
    (
        "falls proxy of a point model",
        ["falls", "proxy", "--model", POINT, "--env", "AntMultiGoal-v0", "--episodes", "1", "--z-range", "0.3:0.8"],
        r"--env AntMultiGoal-v0 does not fit the model: it has states of shape \(29,\) \(the model's: \(4,\)\)",
    ),
    (
        "levels, bands that do not increase",
        ["levels", "--model", POINT, "--env", "PointMultiGoal-v0", "--trials", "1", "--bins", "1", "0.5"],
        "--bins 1 0.5: need at least 2 edges, increasing, the first >= 0",
    ),
    (
        "levels, a range upside down",
        ["levels", "--model", POINT, "--env", "PointMultiGoal-v0", "--min-dist", "2", "--max-dist", "1"],
        "--min-dist 2 --max-dist 1: need 0 <= --min-dist <= --max-dist",
    ),
    (
        "goal-chain of a maze model on the ant",
        ["goal-chain", "--model", MAZE, "--env", "AntMultiGoal-v0", "--episodes", "1"],
        "whose observations and actions fit the model: Maze2DMultiGoal-v0",
    ),
    (
        "goal-chain, unknown id",
        ["goal-chain", "--model", POINT, "--env", "PointMultiGoal-v9", "--episodes", "1"],
        "--env 'PointMultiGoal-v9' is not a registered environment id; the package's are AntMultiGoal-v0, ",
    ),
    (
        "goal-chain, another goal count",
        ["goal-chain", "--model", POINT, "--env", "PointMultiGoal-v0", "--n-goals", "3", "--episodes", "1"],
        "--n-goals 3: this model's selector chooses among 2 goals; pass --n-goals 2",
    ),
    (
        "stalls of a point model on the maze",
        ["stalls", "--model", POINT, "--env", "Maze2DMultiGoal-v0", "--episodes", "1", "--redraws", "0"],
        FITS_POINT,
    ),
    (
        "levels of a maze model on the ant",
        ["levels", "--model", MAZE, "--env", "AntMultiGoal-v0", "--trials", "1"],
        r"actions Box\(-1.0, 1.0, \(8,\), float32\) \(the model's: Discrete\(4\)\)",
    ),
    (
        "upper-choices of a point model",
        ["upper-choices", "--model", POINT, "--pairs", "10"],
        "--model: the model's top level proposes continuous subgoals; upper-choices reads a maze model",
    ),
    (
        "upper-choices on another maze",
        ["upper-choices", "--model", MAZE, "--pairs", "10"],
        r"--env-kwargs \{\}: this maze's free cells are not those of the model's maze \(199 free cells on a 21 x 21 "
        r"grid, m = 5\)",
    ),
    (
        "levels, --env-kwargs with another goal count than the model's",
        ["levels", "--model", POINT, "--env", "PointMultiGoal-v0", "--env-kwargs", '{"n_goals": 3}', "--trials", "1"],
        r"--env-kwargs n_goals=3 \(the model's: 2\): leave it out, the diagnosis sets it from the model",
    ),
    (
        "walls outside the Gymnasium-Robotics mazes",
        ["walls", "--model", POINT, "--env", "PointMultiGoal-v0", "--episodes", "1"],
        "--env 'PointMultiGoal-v0': this diagnosis supports sb3_hrlmg/AntMaze_Large-v5",
    ),
    ("layout beyond m = 19", ["layout", "--m", "25", "--episodes", "10"], r"argument --m: must be in \[0, 19\]"),
]


@pytest.mark.parametrize("argv, match", [c[1:] for c in USAGE_ERRORS], ids=[c[0] for c in USAGE_ERRORS])
def test_an_environment_the_diagnosis_cannot_read_is_a_usage_error(
    argv: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    error = capsys.readouterr().err
    assert "Traceback" not in error
    assert re.search(match, error), error


def test_env_kwargs_may_repeat_what_the_diagnosis_reads_from_the_model(capsys: pytest.CaptureFixture[str]) -> None:
    main(["levels", "--model", POINT, "--env", "PointMultiGoal-v0", "--env-kwargs", '{"n_goals": 2}', "--trials", "2"])
    assert "bottom level: reached" in capsys.readouterr().out
