"""The RL-Zoo runner used as a user would: ``python -m sb3_hrlmg.train`` / ``sb3_hrlmg.enjoy`` in a
temporary folder with tiny budgets, plus the registry they rely on (``sb3_hrlmg.zoo``)."""

from __future__ import annotations

import inspect
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pytest
import yaml

import sb3_hrlmg
from sb3_hrlmg import HRLMG, zoo
from sb3_hrlmg.train import prepare_argv

ENV_ID = "PointMultiGoal-v0"
#: short episodes keep every run to seconds (the zoo's --env-kwargs replaces the config's env_kwargs)
ENV_KWARGS = ["--env-kwargs", "max_episode_steps:50", "n_goals:2"]
#: the tiny training run of the tests (zoo flags), for hrlmg
TRAIN_FLAGS = [
    "--algo",
    "hrlmg",
    "--env",
    ENV_ID,
    "-n",
    "400",
    "-f",
    "logs",
    "--tensorboard-log",
    "tb",
    "--eval-freq",
    "200",
    "--eval-episodes",
    "2",
    "--save-freq",
    "200",
    "-params",
    "learning_starts:50",
    "batch_size:32",
    "gradient_steps:2",
    "learning_rate:0.0005",  # the zoo makes a ConstantSchedule of it: the adapter's job
    "--seed",
    "0",
    "--num-threads",
    "1",
    *ENV_KWARGS,
]


def run_module(module: str, args: list[str], cwd: Path, check: bool = True) -> subprocess.CompletedProcess[str]:
    """``python -m module args...`` in ``cwd``; on an unexpected exit status the output is shown."""
    result = subprocess.run(
        [sys.executable, "-m", module, *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")},
    )
    if check and result.returncode != 0:
        pytest.fail(
            f"{module} {' '.join(args)} exited {result.returncode}:\n{result.stdout[-3000:]}\n{result.stderr[-5000:]}"
        )
    return result


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One tiny HRL-MG training run in the zoo layout; returns the folder it ran in."""
    workdir = tmp_path_factory.mktemp("zoo_hrlmg")
    run_module("sb3_hrlmg.train", TRAIN_FLAGS, workdir)
    return workdir


# ------------------------------------------------------------------------------------------ registry
def test_register_with_zoo_fills_the_zoo_tables() -> None:
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
    from rl_zoo3.utils import ALGOS

    registered = zoo.register_with_zoo()
    assert "hrlmg" in registered
    assert ALGOS["hrlmg"] is registered["hrlmg"]
    assert issubclass(ALGOS["hrlmg"], HRLMG)
    assert zoo.register_with_zoo()["hrlmg"] is registered["hrlmg"]  # idempotent
    assert "hrlmg" in HYPERPARAMS_SAMPLER and "hrlmg" in HYPERPARAMS_CONVERTER
    # everything of the registry is either registered or has a reason
    assert set(zoo.ALGORITHMS) == set(registered) | set(zoo.UNAVAILABLE)


def test_unknown_and_unavailable_algorithms_say_so(monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(zoo.AlgorithmNotAvailableError, match="unknown algorithm 'nope'"):
        zoo.get_algorithm("nope")
    missing = zoo.ZooAlgorithm("missing", "sb3_hrlmg.no_such_module:Missing")
    monkeypatch.setitem(zoo.ALGORITHMS, "missing", missing)
    with pytest.raises(zoo.AlgorithmNotAvailableError, match="algorithm 'missing' is not available: ModuleNotFound"):
        zoo.get_algorithm("missing")
    with pytest.raises(zoo.AlgorithmNotAvailableError, match="algorithm 'missing' is not available"):
        prepare_argv(["--algo", "missing", "--env", ENV_ID])
    monkeypatch.delitem(zoo.ALGORITHMS, "missing")
    zoo.UNAVAILABLE.pop("missing", None)


def test_prepare_argv_fills_in_the_default_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    config = Path(sb3_hrlmg.__file__).resolve().parents[1] / "zoo_configs" / "hrlmg.yml"
    assert prepare_argv(["--env", ENV_ID]) == ["--algo", "hrlmg", "--env", ENV_ID, "-conf", str(config)]
    assert prepare_argv(["--algo", "hrlmg", "-conf", "mine.yml"]) == ["--algo", "hrlmg", "-conf", "mine.yml"]
    assert prepare_argv(["--algo", "ppo"]) == ["--algo", "ppo"]  # a stock zoo algorithm: the zoo's own config
    # stock DDPG / DQN on the package's environments: the installed DDPG + HER entries (a wheel has them too)
    baseline = str(config.with_name("ddpg_her.yml"))
    assert prepare_argv(["--algo", "ddpg", "--env", ENV_ID]) == ["--algo", "ddpg", "--env", ENV_ID, "-conf", baseline]
    maze = ["--algo", "dqn", "--env", "Maze2DMultiGoal-v0"]
    assert prepare_argv(maze) == [*maze, "-conf", baseline]
    assert prepare_argv(["--algo", "ddpg", "--env", "Pendulum-v1"]) == ["--algo", "ddpg", "--env", "Pendulum-v1"]
    # without the package data and the checkout's folder, -conf is required
    monkeypatch.setattr(zoo, "CONFIG_PACKAGE", "sb3_hrlmg.no_such_configs")
    monkeypatch.setattr(zoo, "CONFIG_DIR", tmp_path / "absent")
    monkeypatch.chdir(tmp_path)
    with pytest.raises(FileNotFoundError, match="-conf FILE"):
        prepare_argv(["--algo", "hrlmg"])


def test_optimize_without_pandas_fails_before_the_trials(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)  # makes `import pandas` raise ImportError
    with pytest.raises(ModuleNotFoundError, match="pip install pandas"):
        prepare_argv(["--algo", "hrlmg", "-optimize"])


def test_budget_at_or_below_learning_starts_warns_and_optimize_refuses(tmp_path: Path) -> None:
    import warnings

    from sb3_hrlmg import train

    # the config's learning_starts (5000 on the Point task)
    with pytest.warns(train.NoTrainingWarning, match=r"-n = 100 steps is at or below learning_starts = 5000 \("):
        prepare_argv(["--algo", "hrlmg", "--env", ENV_ID, "-n", "100"])
    # -params overrides it; equal counts too (the budget ends as training would start)
    with pytest.warns(train.NoTrainingWarning, match=r"-n = 200 steps .* learning_starts = 200 \(-params\)"):
        prepare_argv(["--algo", "hrlmg", "--env", ENV_ID, "-n", "200", "-params", "learning_starts:200"])
    # the constructor's default when the config has none
    config = tmp_path / "mine.yml"
    config.write_text(f"{ENV_ID}:\n  n_timesteps: 300\n  policy: MultiInputPolicy\n")
    with pytest.warns(train.NoTrainingWarning, match=r"n_timesteps of .*mine.yml = 300 .*\(the default of hrlmg\)"):
        prepare_argv(["--algo", "hrlmg", "--env", ENV_ID, "-conf", str(config)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        prepare_argv(["--algo", "hrlmg", "--env", ENV_ID, "-n", "201", "-params", "learning_starts:200"])

    # -optimize: every trial would score the untrained policy, so it does not start
    flags = ["--algo", "hrlmg", "--env", ENV_ID, "-optimize", "-n", "1000", "--n-trials", "2"]
    with pytest.raises(ValueError, match=r"-optimize refused: -n = 1000 .* learning_starts = 5000"):
        prepare_argv(flags)
    with pytest.raises(SystemExit, match=r"sb3_hrlmg.train: error: -optimize refused.*-params learning_starts:"):
        train.main(flags)


def sample(algo: str) -> tuple[dict[str, Any], dict[str, Any]]:
    """One random trial of an algorithm's sampler: (what it returns, the trial's raw parameters)."""
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_SAMPLER

    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    trial = study.ask()
    sampled = HYPERPARAMS_SAMPLER[algo](trial, 2, 1, {"using_her_replay_buffer": False, "her_kwargs": {}})
    return sampled, trial.params


def test_hrlmg_sampler_gives_constructor_arguments() -> None:
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER

    zoo.register_with_zoo()
    sampled, params = sample("hrlmg")
    assert set(sampled) == {
        "learning_rate",
        "horizon",
        "batch_size",
        "gradient_steps",
        "subgoal_test_rate",
        "her_ratio",
        "selector_learning_rate",
    }
    assert HYPERPARAMS_CONVERTER["hrlmg"](params) == sampled  # what --trial-id loads


@pytest.mark.parametrize(("algo", "module"), [("hac", "sb3_hrlmg.hac"), ("qlearning", "sb3_hrlmg.qlearning")])
def test_baseline_sampler_samples_only_constructor_arguments(algo: str, module: str) -> None:
    pytest.importorskip(module, reason=f"{algo} is not written yet")
    zoo.register_with_zoo()
    sampled, _ = sample(algo)
    raw_class = zoo.ALGORITHMS[algo].load()
    assert sampled and set(sampled) <= set(inspect.signature(raw_class).parameters)


# ------------------------------------------------------------------------------------------ train / enjoy
def test_train_writes_the_zoo_layout(trained: Path) -> None:
    run = trained / "logs" / "hrlmg" / f"{ENV_ID}_1"
    assert (run / f"{ENV_ID}.zip").is_file()
    assert (run / "best_model.zip").is_file()
    assert (run / "rl_model_200_steps.zip").is_file() and (run / "rl_model_400_steps.zip").is_file()
    config = yaml.load((run / ENV_ID / "config.yml").read_text(), Loader=yaml.UnsafeLoader)  # the zoo's own format
    assert config["learning_starts"] == 50 and config["env_kwargs"] == {"max_episode_steps": 50, "n_goals": 2}
    args = (run / ENV_ID / "args.yml").read_text()
    assert "hrlmg.yml" in args  # the default -conf was filled in
    monitor = (run / "0.monitor.csv").read_text().splitlines()
    assert monitor[1] == "r,l,t,is_success"  # the config's monitor_kwargs
    assert len(monitor) >= 3 and all(line.split(",")[1] == "50" for line in monitor[2:])
    evaluations = np.load(run / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [200, 400]
    assert evaluations["results"].shape == (2, 2) and evaluations["successes"].shape == (2, 2)
    events = list((trained / "tb" / ENV_ID).glob("HRLMG_1/events.out.tfevents.*"))
    assert events and events[0].stat().st_size > 0
    model = HRLMG.load(run / f"{ENV_ID}.zip")
    assert model.num_timesteps == 400 and model.batch_size == 32 and model.learning_rate == 0.0005


def test_plot_train_draws_the_success_rate(trained: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("seaborn", reason="rl_zoo3.plots needs seaborn (the [zoo] extra)")
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from rl_zoo3.plots.plot_train import plot_train

    shown = []
    monkeypatch.setattr(plt, "show", lambda: shown.append(plt.gcf()))
    monkeypatch.setattr(sys, "argv", ["plot_train", "-a", "hrlmg", "-e", ENV_ID, "-f", str(trained / "logs")])
    monkeypatch.setattr(sys, "argv", [*sys.argv, "-y", "success", "-w", "2"])  # 8 episodes in 400 steps
    plot_train()
    (figure,) = shown
    lines = figure.gca().get_lines()
    assert lines and len(lines[0].get_ydata()) > 0
    assert all(0.0 <= value <= 1.0 for value in lines[0].get_ydata())
    plt.close(figure)


def test_compare_reads_the_zoo_and_tensorboard_logs(trained: Path) -> None:
    from sb3_hrlmg.analysis.curves import read_curves

    (rows,) = read_curves(trained / "logs" / "hrlmg").values()  # evaluations.npz's successes
    assert [row["timesteps"] for row in rows] == [200, 400] and [row["train_episodes"] for row in rows] == [4, 8]
    (tb_rows,) = read_curves(trained / "tb").values()  # eval/success_rate of the same evaluations
    assert [row["timesteps"] for row in tb_rows] == [200, 400]
    assert [row["success_rate"] for row in tb_rows] == [row["success_rate"] for row in rows]


def test_enjoy_runs_the_zoo_script(trained: Path) -> None:
    result = run_module(
        "sb3_hrlmg.enjoy", ["--algo", "hrlmg", "--env", ENV_ID, "-f", "logs", "-n", "120", "--no-render"], trained
    )
    assert "Episode Length 50" in result.stdout
    assert "2 Episodes" in result.stdout and "Mean episode length: 50.00" in result.stdout


def test_enjoy_report_prints_and_writes_json(trained: Path) -> None:
    args = ["--algo", "hrlmg", "--env", ENV_ID, "-f", "logs", "--exp-id", "1", "--load-best", "--no-render"]
    result = run_module("sb3_hrlmg.enjoy", [*args, "--n-eval-episodes", "3", "--json", "out/report.json"], trained)
    assert "success rate:" in result.stdout and "goals reached:" in result.stdout
    assert "episode length: 50.0" in result.stdout
    report = json.loads((trained / "out" / "report.json").read_text())
    assert report["n_episodes"] == 3 and len(report["episodes"]) == 3
    assert report["n_goals"] == 2 and report["deterministic"] is True
    assert report["model_path"].endswith("best_model.zip")
    assert report["env_kwargs"] == {"max_episode_steps": 50, "n_goals": 2}  # rebuilt from the run's args.yml
    assert 0.0 <= report["success_rate"] <= 1.0 and 0.0 <= report["goals_reached_mean"] <= 2.0
    assert report["episode_length_mean"] == 50.0


def test_enjoy_and_evaluate_model_write_the_same_report_layout(trained: Path) -> None:
    from sb3_hrlmg.analysis.evaluation import EPISODE_KEYS, REPORT_KEYS

    args = ["--algo", "hrlmg", "--env", ENV_ID, "-f", "logs", "--exp-id", "1", "--n-eval-episodes", "1"]
    run_module("sb3_hrlmg.enjoy", [*args, "--json", "enjoy.json", "--verbose", "0"], trained)
    model = trained / "logs" / "hrlmg" / f"{ENV_ID}_1" / f"{ENV_ID}.zip"
    script = Path(__file__).resolve().parents[1] / "examples" / "evaluate_model.py"
    command = [sys.executable, str(script), "--model", str(model), "--env", ENV_ID, "--episodes", "1"]
    command += ["--max-episode-steps", "50", "--plots", "0", "--out", str(trained / "evaluated")]
    result = subprocess.run(command, cwd=trained, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    enjoyed = json.loads((trained / "enjoy.json").read_text())
    evaluated = json.loads((trained / "evaluated" / "report.json").read_text())
    assert tuple(enjoyed) == tuple(evaluated) == REPORT_KEYS
    assert set(EPISODE_KEYS) <= set(enjoyed["episodes"][0]) and set(EPISODE_KEYS) <= set(evaluated["episodes"][0])
    for key in ("algo", "env", "n_goals", "deterministic", "seed", "n_episodes", "episode_length_mean"):
        assert enjoyed[key] == evaluated[key], key


def test_enjoy_reports_a_missing_run(tmp_path: Path) -> None:
    result = run_module("sb3_hrlmg.enjoy", ["--algo", "hrlmg", "--env", ENV_ID, "--report"], tmp_path, check=False)
    assert result.returncode != 0 and "logs/hrlmg folder was not found" in result.stderr


def test_optimize_runs_trials_and_trial_id_loads_one(tmp_path: Path) -> None:
    pytest.importorskip("pandas", reason="rl_zoo3 writes its -optimize report with pandas")
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    study_flags = ["--storage", storage, "--study-name", "tiny"]
    common = ["--algo", "hrlmg", "--env", ENV_ID, "-f", "logs", "--seed", "0", "--num-threads", "1", *ENV_KWARGS]
    run_module(
        "sb3_hrlmg.train",
        [
            *common,
            "-n",
            "200",
            "-optimize",
            "--n-trials",
            "2",
            "--n-jobs",
            "1",
            "--sampler",
            "random",
            "--pruner",
            "median",
            "--n-startup-trials",
            "1",
            "--n-evaluations",
            "1",
            "--eval-episodes",
            "1",
            "--no-optim-plots",
            "-params",
            "learning_starts:50",
            "buffer_size:5000",
            *study_flags,
        ],
        tmp_path,
    )
    study = optuna.load_study(storage=storage, study_name="tiny")
    assert len(study.trials) == 2
    assert all(trial.state == optuna.trial.TrialState.COMPLETE for trial in study.trials)
    assert set(study.trials[1].params) >= {"horizon", "batch_size", "her_ratio"}
    assert list((tmp_path / "logs" / "hrlmg").glob(f"report_{ENV_ID}_2-trials-200-random-median_*.csv"))

    # train with trial 1's hyperparameters (the zoo ignores --trial-id 0)
    run_module(
        "sb3_hrlmg.train",
        [*common, "-n", "60", "--eval-freq", "-1", "-params", "learning_starts:50", *study_flags, "--trial-id", "1"],
        tmp_path,
    )
    runs = sorted((tmp_path / "logs" / "hrlmg").glob(f"{ENV_ID}_*/{ENV_ID}.zip"))
    model = HRLMG.load(runs[-1])
    assert model.horizon == study.trials[1].params["horizon"]
    assert model.batch_size == study.trials[1].params["batch_size"]


# ------------------------------------------------------------------------------------------ the baselines
BASELINES: dict[str, dict[str, Any]] = {
    "hac": {
        "module": "sb3_hrlmg.hac",
        "env": ENV_ID,
        "params": ["learning_starts:50", "batch_size:32", "gradient_steps:2"],
    },
    "ddpg_her": {
        "module": "sb3_hrlmg.baselines.her",
        "env": ENV_ID,
        "params": ["learning_starts:50", "batch_size:32"],
    },
    "qlearning": {"module": "sb3_hrlmg.qlearning", "env": "Maze2DMultiGoal-v0", "params": []},
}


@pytest.mark.parametrize("algo", sorted(BASELINES))
def test_baseline_trains_and_reports(algo: str, tmp_path: Path) -> None:
    spec = BASELINES[algo]
    pytest.importorskip(spec["module"], reason=f"{algo} is not written yet")
    config = zoo.default_config(algo)
    if config is None:
        pytest.skip(f"zoo_configs/{algo}.yml does not exist yet")
    entries = yaml.safe_load(config.read_text()) or {}
    if spec["env"] not in entries and "default" not in entries:
        pytest.skip(f"zoo_configs/{algo}.yml has no entry for {spec['env']}")
    env_kwargs = dict(entries.get(spec["env"], entries.get("default", {})).get("env_kwargs") or {})
    env_kwargs["max_episode_steps"] = 50
    kwargs_flags = ["--env-kwargs", *(f"{key}:{value!r}" for key, value in env_kwargs.items())]
    params = ["-params", *spec["params"]] if spec["params"] else []
    flags = ["--algo", algo, "--env", spec["env"], "-f", "logs", "--seed", "0", "--num-threads", "1", *kwargs_flags]
    run_module(
        "sb3_hrlmg.train", [*flags, "-n", "200", "--eval-freq", "100", "--eval-episodes", "1", *params], tmp_path
    )
    run = tmp_path / "logs" / algo / f"{spec['env']}_1"
    assert (run / f"{spec['env']}.zip").is_file() and (run / "evaluations.npz").is_file()
    assert (run / "0.monitor.csv").read_text().splitlines()[1] == "r,l,t,is_success"  # the config's monitor_kwargs
    result = run_module(
        "sb3_hrlmg.enjoy",
        ["--algo", algo, "--env", spec["env"], "-f", "logs", "--n-eval-episodes", "2", "--json", "report.json"],
        tmp_path,
    )
    assert "success rate:" in result.stdout
    assert json.loads((tmp_path / "report.json").read_text())["n_episodes"] == 2
