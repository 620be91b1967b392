"""python -m sb3_hrlmg.reproduce: the experiment grids, their ordering and checks, --dry-run, n_envs, the
smoke experiment end to end (a stopped cell resumed, the table written) on Ray's local instance and on
the process-pool backend, adopted runs, the Fig. 4 figure from the tables, and --help."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

import sb3_hrlmg
from sb3_hrlmg.analysis.plotting import success_against_m
from sb3_hrlmg.experiments import adoption, backends, estimate, protocol, spec, tables
from sb3_hrlmg.experiments.checkpoints import STATE_FILE, checkpoint_dir
from sb3_hrlmg.experiments.protocol import train_cell
from sb3_hrlmg.experiments.spec import BatchProtocol, load_experiment, maze_step_budget, parse_experiment
from sb3_hrlmg.hierarchy.training_threads import available_cores
from sb3_hrlmg.registry import ALGORITHMS
from sb3_hrlmg.reproduce import main

ROOT = Path(__file__).resolve().parents[1]


def test_every_shipped_grid_parses_with_registered_envs_and_known_algorithms() -> None:
    names = spec.experiment_names()
    assert {"table3", "fig5", "fig4", "fig4_room", "smoke"} <= set(names)
    for name in names:
        experiment = load_experiment(name)
        assert experiment.groups and experiment.cells()
        for group in experiment.groups:
            package_ids = {**sb3_hrlmg.ENV_ENTRY_POINTS, **sb3_hrlmg.envs.ROBOTICS_ENV_IDS}
            assert group.algo in ALGORITHMS and group.env_id in package_ids
            gym.spec(group.env_id)


def test_the_paper_grids_hold_the_papers_cells() -> None:
    table3 = load_experiment("table3")
    goals = {
        (g.env_id, g.env_kwargs["n_goals"])
        for g in table3.groups
        if "selector" not in g.hyperparams and not g.actuator_from
    }
    assert goals == {("AntMultiGoal-v0", n) for n in (2, 5, 10)} | {("AntFourRoomsMultiGoal-v0", n) for n in (2, 5, 8)}
    assert all(len(g.seeds) >= 2 for g in table3.groups)
    rules = {
        (g.env_kwargs["n_goals"], g.hyperparams.get("selector"))
        for g in table3.groups
        if "selector" in g.hyperparams and g.env_id == "AntMultiGoal-v0"
    }
    assert rules == {(n, rule) for n in (5, 10) for rule in ("nearest", "listed")}
    # the adopted runs are the cells' own data (test_the_adopted_runs_are_the_cells_own_data): no shipped
    # grid names a folder to adopt from outside its own results (hac_published's defaults groups take
    # the runs of its "_full" groups, whose settings are HAC's defaults)
    for name in spec.experiment_names():
        for group in load_experiment(name).groups:
            assert group.adopt is None or group.adopt.startswith(f"results/reproduce/{name}/"), group.name
    # four rooms: the seeds of the four-rooms defaults' runs, which every four-rooms group shares (transfer)
    fourrooms_seeds = {tuple(g.seeds) for g in table3.groups if g.env_id == "AntFourRoomsMultiGoal-v0"}
    assert fourrooms_seeds == {(0, 1)}
    assert {g.protocol.max_batches for g in table3.groups if g.name.endswith("_as_built")} == {0}
    # every swap row has its paired learned row on the same source (transfer_selector)
    swapped = {g.actuator_from for g in table3.groups if "_swap_" in g.name}
    learned = {g.actuator_from for g in table3.groups if g.hyperparams.get("transfer_selector")}
    assert swapped == learned and swapped
    fig5 = load_experiment("fig5")
    # HAC twice: its published defaults, and the package's earlier ones that the first runs had
    assert sorted(g.algo for g in fig5.groups) == ["ddpg_her", "hac", "hac"] + ["hrlmg"] * 7
    assert all(g.env_kwargs == {"n_goals": 2} for g in fig5.groups)
    # the paper's three methods with 3 seeds; beside them HRL-MG with one actor (asynchronous, the lag bound
    # of its first runs and today's) and with three actuator levels (the horizon rule's H and H = 10, the latter
    # also with one actor, and bottom H = 23 under a middle H = 5), 2 seeds each
    beyond_names = (
        "hrlmg_async",
        "hrlmg_async_lag1",
        "hrlmg_3levels",
        "hrlmg_3levels_h10",
        "hrlmg_3levels_h10_async",
        "hrlmg_3levels_mh5_async",
    )
    beyond = {g.name: g for g in fig5.groups if g.name in beyond_names}
    assert all(len(g.seeds) >= 3 for g in fig5.groups if g.name not in beyond)
    assert (beyond["hrlmg_async"].hyperparams, beyond["hrlmg_async"].seeds) == (
        {"n_actors": 1, "max_actor_lag": 2},
        (0, 1),
    )
    assert (beyond["hrlmg_async_lag1"].hyperparams, beyond["hrlmg_async_lag1"].seeds) == (
        {"n_actors": 1, "max_actor_lag": 1},
        (0, 1),
    )
    assert (beyond["hrlmg_3levels"].hyperparams, beyond["hrlmg_3levels"].seeds) == ({"actuator_levels": 3}, (0, 1))
    assert beyond["hrlmg_3levels_h10"].hyperparams == {"actuator_levels": 3, "horizon": 10}
    assert beyond["hrlmg_3levels_h10_async"].hyperparams == {"actuator_levels": 3, "horizon": 10, "n_actors": 1}
    assert beyond["hrlmg_3levels_mh5_async"].hyperparams["middle_horizon"] == 5
    fig4 = load_experiment("fig4")
    assert {g.env_kwargs["m"] for g in fig4.groups} == {0, 5, 10, 15, 19}
    assert {g.algo for g in fig4.groups} == {"hrlmg", "qlearning"}
    assert maze_step_budget(80_000, {"m": 5, "n_goals": 2}) == int(80_000 * 199 / 49)  # 21 x 21: 199 free cells
    assert maze_step_budget(5_000_000, {"m": 5, "n_goals": 2, "layout": "room"}) == int(5e6 * 361 / 49)
    # Fig. 4 on the calibrated room and on the perfect maze, one protocol: one budget for both methods,
    # Q-learning also at the calibration's 10x
    room = load_experiment("fig4_room")
    for grid, layout in ((room, {"layout": "room"}), (fig4, {})):
        assert {g.env_kwargs["m"] for g in grid.groups} == {0, 5, 10, 15, 19}
        for group in grid.groups:
            assert dict(group.env_kwargs) == {"m": group.env_kwargs["m"], "n_goals": 2, **layout}, group.name
            assert len(group.seeds) == 4 and group.protocol.test_episodes == 20
            base = 5_000_000 if "10x" in group.name else 500_000
            assert group.protocol.max_steps == maze_step_budget(base, group.env_kwargs), group.name
            # HRL-MG: the maze's defaults on 8 environments with the update cap, to convergence or budget
            if group.algo == "hrlmg":
                assert (group.n_envs, dict(group.hyperparams)) == (8, {"max_updates_per_step": 0.1})
                assert group.protocol.converged_success == 0.95
            else:
                assert (group.n_envs, group.protocol.batch_episodes) == (1024, 200_000), group.name
                assert group.protocol.converged_success is None


GRID = {
    "defaults": {"algo": "hrlmg", "env": "PointMultiGoal-v0", "seeds": [0, 1]},
    "groups": {"big": {"env_kwargs": {"n_goals": 5}, "actuator_from": "small"}, "small": {}},
}


def test_actuator_from_cells_run_after_their_source() -> None:
    experiment = parse_experiment("grid", GRID)
    names = [cell.name for cell in experiment.cells()]
    assert names.index("small_s0") < names.index("big_s0") and names.index("small_s1") < names.index("big_s1")
    assert {cell.actuator_from for cell in experiment.cells() if cell.group == "big"} == {"small_s0", "small_s1"}
    assert [cell.name for cell in experiment.select(["big_s1"])] == ["small_s1", "big_s1"]  # the source comes along
    with pytest.raises(ValueError, match="cycle"):
        parse_experiment("loop", {**GRID, "groups": {"a": {"actuator_from": "b"}, "b": {"actuator_from": "a"}}})


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"groups": {"g": {"algo": "ppo"}}}, r"group g: field algo is 'ppo'; choose one of"),
        ({"groups": {"g": {"env": "Nope-v0"}}}, r"group g: field env is 'Nope-v0', not a registered"),
        ({"groups": {"g": {"n_goal": 3}}}, r"group g: unknown field\(s\) \['n_goal'\]"),
        ({"groups": {"g": {"protocol": {"batches": 3}}}}, r"field protocol: .*unknown field\(s\) \['batches'\]"),
        ({"groups": {"g": {"seeds": []}}}, r"group g: field seeds must be a non-empty list"),
        ({"groups": {"g": {"actuator_from": "h"}}}, r"group g: field actuator_from is 'h'; name another group"),
        ({"groups": {"g": {"algo": "hac", "actuator_from": "h"}, "h": {}}}, r"actuator_from needs algo hrlmg"),
        (
            {"groups": {"g": {"algo": "ddpg_her", "n_envs": 4}}},
            r"group g: field n_envs is 4, but algo 'ddpg_her' trains on one environment here; n_envs > 1 needs "
            r"algo hrlmg or hac",
        ),
        ({"groups": {"g": {"n_envs": 0}}}, r"group g: field n_envs must be an integer >= 1, got 0"),
        (
            {"defaults": {**GRID["defaults"], "n_envs": True}},
            r"group big: field n_envs must be an integer >= 1, got True",
        ),
    ],
)
def test_bad_grid_fields_are_named(change: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_experiment("bad", {**GRID, **change})


def test_n_envs_reaches_train_cell_and_the_estimate(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    experiment = parse_experiment("vec", {**GRID, "groups": {"vec": {"algo": "hac", "n_envs": 3}, "one": {}}})
    cells = {cell.name: cell for cell in experiment.cells()}
    assert (cells["vec_s0"].n_envs, cells["one_s0"].n_envs) == (3, 1)
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(protocol, "train_cell", lambda *args, **kwargs: calls.append(kwargs))
    protocol.run_cell(cells["vec_s0"], str(tmp_path))
    assert calls[0]["n_envs"] == 3 and calls[0]["run_args"]["n_envs"] == 3
    # the dry run's bound: a batch's last step may end up to n_envs episodes at once
    cost = estimate.estimate(cells["vec_s0"], tmp_path)
    assert cost.train_steps == cells["vec_s0"].protocol.step_bound(cost.step_limit, 3)
    assert cost.train_steps > estimate.estimate(cells["one_s0"], tmp_path).train_steps


def test_train_env_kwargs_reach_the_training_envs_only(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    grid = {
        **GRID,
        "defaults": {**GRID["defaults"], "train_env_kwargs": {"max_episode_steps": 50}},
        "groups": {"plain": {"train_env_kwargs": {}}, "falls": {"train_env_kwargs": {"n_goals": 1}}},
    }
    cells = {cell.name: cell for cell in parse_experiment("train", grid).cells()}
    # merged key by key over the defaults, like env_kwargs
    assert dict(cells["plain_s0"].train_env_kwargs) == {"max_episode_steps": 50}
    assert dict(cells["falls_s0"].train_env_kwargs) == {"max_episode_steps": 50, "n_goals": 1}
    calls: list[dict[str, Any]] = []
    monkeypatch.setattr(protocol, "train_cell", lambda *args, **kwargs: calls.append(kwargs))
    protocol.run_cell(cells["falls_s0"], str(tmp_path))
    assert calls[0]["train_env_kwargs"] == {"max_episode_steps": 50, "n_goals": 1}
    assert "training:" in estimate.dry_run_text(parse_experiment("train", grid), list(cells.values()), tmp_path, 2)
    with pytest.raises(ValueError, match="train_env_kwargs must be a mapping"):
        parse_experiment("bad", {**GRID, "groups": {"g": {"train_env_kwargs": [1]}}})


def test_qlearning_agents_are_estimated_at_their_measured_speed() -> None:
    maze = "Maze2DMultiGoal-v0"
    speeds = estimate.measured_speeds()  # speeds.yml
    one = estimate.steps_per_second("qlearning", maze, 1)
    agents, rate = speeds.agent_steps_per_second[("qlearning", maze)]
    assert one == speeds.steps_per_second[("qlearning", maze)]
    assert estimate.steps_per_second("qlearning", maze, agents) == rate > one
    assert estimate.steps_per_second("qlearning", maze, agents - 1) == one  # fewer agents: the slow side
    # environments in a DummyVecEnv keep the one-environment speed
    assert estimate.steps_per_second("hrlmg", maze, 8) == speeds.steps_per_second[("hrlmg", maze)]
    assert estimate.steps_per_second("hrlmg", "NoSuchEnv-v0") == speeds.default
    # every measured pair is one of the registry's algorithms on a registered environment
    assert {algo for algo, _ in speeds.steps_per_second} <= set(ALGORITHMS)
    package_ids = {*sb3_hrlmg.ENV_ENTRY_POINTS, *sb3_hrlmg.envs.ROBOTICS_ENV_IDS}
    assert {env_id.split("[")[0] for _, env_id in speeds.steps_per_second} <= package_ids


def test_an_entry_for_an_env_keyword_comes_before_the_environments_own() -> None:
    ant_maze = "sb3_hrlmg/AntMaze_UMaze-v5"
    speeds = estimate.measured_speeds().steps_per_second
    key = estimate.speed_key(ant_maze, "frame_skip", 30)
    assert key == "sb3_hrlmg/AntMaze_UMaze-v5[frame_skip=30]" and ("hrlmg", key) in speeds
    own = estimate.steps_per_second("hrlmg", ant_maze, 1, {"n_goals": 1})
    assert own == speeds[("hrlmg", ant_maze)]
    thirty = estimate.steps_per_second("hrlmg", ant_maze, 1, {"n_goals": 1, "frame_skip": 30})
    assert thirty == speeds[("hrlmg", key)] < own  # 6 times the physics per action
    # a value without an entry falls back on the environment's
    assert estimate.steps_per_second("hrlmg", ant_maze, 1, {"frame_skip": 7}) == own


def test_an_unknown_experiment_lists_the_known_ones() -> None:
    with pytest.raises(ValueError, match=r"unknown experiment 'table4': choose one of \[.*'table3'"):
        load_experiment("table4")
    with pytest.raises(SystemExit, match="unknown experiment"):
        main(["table4", "--dry-run"])


def test_table_only_tabulates_a_grid_that_has_not_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["smoke", "--table-only", "--out", str(tmp_path)]) == 0
    table = json.loads((tmp_path / "smoke" / "table.json").read_text())
    assert [group["finished"] for group in table["groups"]] == [0, 0]
    assert not any(path.is_dir() for path in (tmp_path / "smoke").iterdir())  # no cell trained


def test_dry_run_lists_the_cells_and_their_cost(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["smoke", "--dry-run", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "point_n2_s0" in text and "point_n2_nearest_s0" in text
    assert "| 2 x 2 (2) | 30 | 120 | 120 |" in text  # batches x episodes (tests), step limit, steps
    assert "To run: 2 of 2 cells" in text
    assert not (tmp_path / "smoke").exists() or not any((tmp_path / "smoke").iterdir())
    assert main(["table3", "--dry-run", "--out", str(tmp_path), "--only", "ant_reacher_n10_from_n2"]) == 0
    text = capsys.readouterr().out
    assert "| ant_reacher_n2_s1 |" in text.split("ant_reacher_n10_from_n2_s1")[0]
    # in the repository's results the 2-goal source is an adopted run, a finished cell: nothing to run
    assert main(["table3", "--dry-run", "--out", str(ROOT / "results" / "reproduce"), "--only", "ant_reacher_n2"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if line.startswith("| ant_reacher_n2_s")]
    assert len(rows) == 2 and all(row.endswith("| finished |") for row in rows)


def test_a_stopped_cells_estimate_is_its_remaining_steps_at_its_last_batches_speed(tmp_path: Path) -> None:
    experiment = load_experiment("fig4_room")
    cell = next(c for c in experiment.cells() if c.name == "hrlmg_m0_s0")
    folder = spec.cell_folder(tmp_path, cell)
    folder.mkdir(parents=True)
    # 1,000 steps/s for the first batch, then 100 steps/s: episodes got short, updates per step grew
    rows = [{"batch": 1, "timesteps": 10_000, "wall_time_s": 10.0}]
    rows += [
        {"batch": b, "timesteps": 10_000 + 1_000 * (b - 1), "wall_time_s": 10.0 + 10.0 * (b - 1)} for b in (2, 3, 4, 5)
    ]
    (folder / "curve_seed0.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    # the curve without its checkpoint (a fresh clone: checkpoints are gitignored) starts again
    cost = estimate.estimate(cell, tmp_path)
    assert cost.status == "restarts (curve to batch 5, no checkpoint), at 100 steps/s"
    assert cost.seconds == pytest.approx(cost.train_steps / 100.0)
    checkpoint = checkpoint_dir(folder, 0)
    checkpoint.mkdir()
    (checkpoint / STATE_FILE).write_text(json.dumps({"batch": 5, "num_timesteps": 14_000, "rows": rows}))
    cost = estimate.estimate(cell, tmp_path)
    assert cost.status == "stopped at batch 5, at 100 steps/s"
    assert cost.seconds == pytest.approx((cost.train_steps - 14_000) / 100.0)
    assert estimate.measured_steps_per_second(rows[:1]) == pytest.approx(1_000.0)  # one batch: from step 0
    assert estimate.measured_steps_per_second([]) is None


def run_smoke(out: Path, backend: str, capsys: pytest.CaptureFixture[str]) -> None:
    """The smoke grid: one cell stopped after its first batch, then the whole grid, then again."""
    common = ["smoke", "--out", str(out), "--backend", backend, "--max-parallel", "2"]
    assert main([*common, "--only", "point_n2", "--max-batches", "1"]) == 0
    root = out / "smoke"
    first = [json.loads(line) for line in (root / "point_n2_s0" / "curve_seed0.jsonl").read_text().splitlines()]
    assert [row["batch"] for row in first] == [1]
    # --only runs one cell, but the table stays the whole grid's (the other group not started yet)
    partial = json.loads((root / "table.json").read_text())["groups"]
    assert [(group["group"], group["finished"]) for group in partial] == [("point_n2", 1), ("point_n2_nearest", 0)]
    assert main(common) == 0  # resumes point_n2_s0, runs point_n2_nearest_s0
    for cell in ("point_n2_s0", "point_n2_nearest_s0"):
        rows = [json.loads(line) for line in (root / cell / "curve_seed0.jsonl").read_text().splitlines()]
        assert [row["batch"] for row in rows] == [1, 2], cell
        assert rows[1]["timesteps"] > rows[0]["timesteps"]
    resumed = [json.loads(line) for line in (root / "point_n2_s0" / "curve_seed0.jsonl").read_text().splitlines()]
    assert resumed[0] == first[0]
    table = json.loads((root / "table.json").read_text())
    assert [group["group"] for group in table["groups"]] == ["point_n2", "point_n2_nearest"]
    assert all(group["finished"] == 1 and "success_rate" in group["metrics"] for group in table["groups"])
    assert "| point_n2_nearest | HRL-MG, nearest selector |" in (root / "table.md").read_text()
    assert (root / "curves.png").stat().st_size > 0  # both groups' curves: 2 batches each
    capsys.readouterr()
    assert main([*common, "--quiet"]) == 0  # everything finished: nothing runs
    assert capsys.readouterr().out.startswith("table:")
    # --table-only rewrites the table from the folders and trains nothing
    expected = (root / "table.json").read_text()
    (root / "table.json").unlink()
    (root / "table.md").unlink()
    assert main(["smoke", "--out", str(out), "--table-only"]) == 0
    assert "| point_n2_nearest | HRL-MG, nearest selector |" in capsys.readouterr().out
    assert json.loads((root / "table.json").read_text())["groups"] == json.loads(expected)["groups"]


def test_smoke_experiment_end_to_end_on_processes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run_smoke(tmp_path, "processes", capsys)


def _children(pid: int) -> list[int]:
    """The live processes whose parent is ``pid`` (from /proc)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                # the parent is the 2nd field after the command name, which is in parentheses
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                found.append(int(entry.name))
    return found


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads the process tree from /proc")
@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGKILL], ids=["sigterm", "kill-9"])
def test_stopping_the_command_ends_the_process_pools_workers(tmp_path: Path, stop: signal.Signals) -> None:
    """SIGTERM: the command stops its workers; kill -9 (no clean-up of its own): each worker ends itself."""
    command = [sys.executable, "-m", "sb3_hrlmg.reproduce", "smoke", "--backend", "processes", "--max-parallel", "1"]
    # a smoke cell that would run for hours, so that its worker is busy when the command is stopped
    command += ["--max-batches", "100000", "--out", str(tmp_path), "--quiet"]
    parent = subprocess.Popen(command, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    workers: list[int] = []

    def alive() -> list[int]:
        return [pid for pid in workers if Path(f"/proc/{pid}").exists() and "Z" not in _state(pid)]

    try:
        curve = tmp_path / "smoke" / "point_n2_s0" / "curve_seed0.jsonl"
        deadline = time.time() + 240
        while not curve.exists() and time.time() < deadline and parent.poll() is None:
            time.sleep(0.5)
        assert curve.exists(), parent.stderr.read().decode() if parent.stderr else "no curve"
        workers = _children(parent.pid)
        assert workers, "the pool started no worker"
        parent.send_signal(stop)
        assert parent.wait(timeout=60) != 0
        deadline = time.time() + 30
        while alive() and time.time() < deadline:
            time.sleep(0.5)
        assert not alive(), f"workers {alive()} outlived the command"
    finally:
        if parent.poll() is None:
            parent.kill()
        for pid in workers:  # whatever the outcome, leave no training process behind
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return "Z"


@pytest.fixture()
def local_ray() -> Iterator[None]:
    ray = pytest.importorskip("ray")
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths are limited to 107 characters
    try:
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, logging_level="warning", _temp_dir=temp)
    except Exception as error:  # Ray's raylet gives up after 30 s when the machine is very busy
        shutil.rmtree(temp, ignore_errors=True)
        pytest.skip(f"Ray's local instance did not start: {error}")
    try:
        yield
    finally:
        ray.shutdown()
        shutil.rmtree(temp, ignore_errors=True)


# took 18 min (62 s of CPU) on a 2-core machine busy with other training runs, at nice 10; not timed idle
@pytest.mark.timeout(1800)
def test_smoke_experiment_end_to_end_on_ray(
    local_ray: None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    run_smoke(tmp_path, "ray", capsys)


TINY = {
    "algo": "hrlmg",
    "env": "PointMultiGoal-v0",
    "env_kwargs": {"n_goals": 2, "max_episode_steps": 30},
    "hyperparams": {"learning_starts": 0, "gradient_steps": 1, "batch_size": 32, "buffer_size": 10000},
    "seeds": [0],
    "protocol": {"batch_episodes": 2, "test_episodes": 2, "max_batches": 1},
}


def test_adopted_runs_are_checked_and_copied_not_trained(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # a run made outside the runner: python -m sb3_hrlmg.learning_curve's record of its arguments
    made = tmp_path / "made_elsewhere"
    run_args = {
        "algo": "hrlmg", "env": "PointMultiGoal-v0", "n_goals": 2, "env_kwargs": '{"max_episode_steps": 30}',
        "train_env_kwargs": "{}", "batch_episodes": 2, "test_episodes": 2, "max_batches": 1,
        "max_steps": 10**9, "n_envs": 1,
    }  # fmt: skip
    # trained beside another run (the runner's share of the cores): a speed-only setting, adopted all the same
    train_cell(
        "hrlmg", "PointMultiGoal-v0", TINY["env_kwargs"], TINY["hyperparams"], 0,
        BatchProtocol(batch_episodes=2, test_episodes=2, max_batches=1), made, run_args=run_args,
        training_threads=1,
    )  # fmt: skip
    assert json.loads((made / "curve_seed0.jsonl").read_text().splitlines()[0])["hyperparams"]["training_threads"] == 1
    monkeypatch.setattr(protocol, "train_cell", lambda *args, **kwargs: pytest.fail("an adopted cell trained"))
    groups = {
        "same": {"adopt": str(made)},
        "other_updates": {"adopt": str(made), "hyperparams": {**TINY["hyperparams"], "gradient_steps": 2}},
        "longer": {"adopt": str(made), "protocol": {**TINY["protocol"], "max_batches": 2}},
        "other_tests": {"adopt": str(made), "protocol": {**TINY["protocol"], "test_episodes": 3}},
    }
    experiment = parse_experiment("adopt", {"defaults": TINY, "groups": groups})
    root = tmp_path / "out" / "adopt"
    results, failed = backends.run_experiment(experiment, experiment.cells(), root, backend="inline", verbose=False)
    assert [result.name for result in results] == ["same_s0"] and results[0].finished
    assert (root / "same_s0" / "curve_seed0.jsonl").read_text() == (made / "curve_seed0.jsonl").read_text()
    assert (root / "same_s0" / "final_model_seed0.zip").is_file()
    record = json.loads((root / "same_s0" / "adopted_seed0.json").read_text())
    assert record["source"] == str(made) and record["final_model"] is True
    assert "hyperparameter gradient_steps is 1, the cell's 2" in failed["other_updates_s0"]
    assert "does not reach the protocol's end (2 batches)" in failed["longer_s0"]
    assert "protocol is" in failed["other_tests_s0"] and "'test_episodes': 3" in failed["other_tests_s0"]
    table = tables.write_table(experiment, experiment.cells(), root)[0].read_text()
    assert f"adopted: the runs of `{made}`" in table
    # --dry-run costs an adopted cell nothing; --no-adopt trains it
    assert f"| adopt from {made} |" in estimate.dry_run_text(experiment, experiment.cells(), tmp_path / "x", 1)
    assert all(cell.adopt is None for cell in spec.without_adoption(experiment.cells()))


def test_cells_side_by_side_get_their_share_of_the_cores_and_a_cell_alone_the_default(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    submitted: list[tuple[str, int | None]] = []

    class RecordingPool:  # the processes backend's interface, training inline
        def __init__(self, workers: int) -> None:
            self.workers = workers

        def parallel(self) -> int:
            return self.workers

        def submit(self, cell: Any, root: str, source_model: str | None, training_threads: int | None) -> Any:
            submitted.append((cell.name, training_threads))
            return backends._InlineBackend().submit(cell, root, source_model, training_threads)

        def wait(self, handles: list[Any]) -> list[Any]:
            return list(handles)

        def result(self, handle: Any) -> Any:
            return handle.result()

        def close(self) -> None:
            pass

    monkeypatch.setattr(backends, "_ProcessBackend", RecordingPool)
    experiment = parse_experiment("share", {"defaults": {**TINY, "seeds": [0, 1, 2]}, "groups": {"g": {}}})
    root = tmp_path / "share"
    first = experiment.select(["g_s0"])
    _, failed = backends.run_experiment(experiment, first, root, backend="processes", max_parallel=2, verbose=False)
    rest = experiment.select(["g_s1", "g_s2"])
    _, failed_rest = backends.run_experiment(experiment, rest, root, backend="processes", max_parallel=2, verbose=False)
    assert not failed and not failed_rest
    share = backends.cell_training_threads(2, available_cores())
    assert submitted == [("g_s0", None), ("g_s1", share), ("g_s2", share)]
    rows = [json.loads(line) for line in (root / "g_s1" / "curve_seed1.jsonl").read_text().splitlines()]
    assert rows[-1]["hyperparams"]["training_threads"] == share


def test_a_group_adopts_another_groups_cells_once_they_have_run(tmp_path: Path) -> None:
    # hac_published's defaults groups: "{seed}" in adopt names the same seed's cell of a group of equal
    # settings, listed after it; that cell trains first in the same call, then its run is adopted
    root = tmp_path / "out" / "siblings"
    groups = {"copy": {"adopt": str(root / "trained_s{seed}")}, "trained": {}}
    experiment = parse_experiment("siblings", {"defaults": {**TINY, "seeds": [0, 1]}, "groups": groups})
    assert [cell.adopt for cell in experiment.group("copy").cells()] == [str(root / f"trained_s{n}") for n in (0, 1)]
    cells = experiment.select(["copy_s1", "trained_s1"])
    results, failed = backends.run_experiment(experiment, cells, root, backend="inline", verbose=False)
    assert not failed and sorted(result.name for result in results) == ["copy_s1", "trained_s1"]
    assert (root / "copy_s1" / "curve_seed1.jsonl").read_text() == (
        root / "trained_s1" / "curve_seed1.jsonl"
    ).read_text()
    # a source outside the call that has not run: the adoption says so, and nothing trains
    _, failed = backends.run_experiment(
        experiment, experiment.select(["copy_s0"]), root, backend="inline", verbose=False
    )
    assert "no curve_seed0.jsonl there" in failed["copy_s0"]


def test_adopt_is_a_folder_and_excludes_actuator_transfer() -> None:
    with pytest.raises(ValueError, match=r"group g: field adopt must be a folder"):
        parse_experiment("bad", {"defaults": TINY, "groups": {"g": {"adopt": 3}}})
    with pytest.raises(ValueError, match=r"fields adopt and actuator_from exclude each other"):
        parse_experiment("bad", {"defaults": TINY, "groups": {"g": {"adopt": "x", "actuator_from": "h"}, "h": {}}})


def test_recorded_settings_read_the_runners_rows_too() -> None:
    cell = parse_experiment("one", {"defaults": TINY, "groups": {"g": {}}}).cells()[0]
    row = {"run_args": json.loads(json.dumps({"cell": cell.name, **dataclasses.asdict(cell)}, default=str))}
    assert adoption.recorded_settings(row) == {
        "algo": "hrlmg",
        "env": "PointMultiGoal-v0",
        "env_kwargs": {"n_goals": 2, "max_episode_steps": 30},
        "train_env_kwargs": {},
        "n_envs": 1,
        # the fields a row predates (here the convergence stop) at their defaults
        "protocol": {"batch_episodes": 2, "test_episodes": 2, "max_batches": 1, "max_steps": 10**9}
        | {"converged_success": None, "converged_batches": 5},
    }
    with pytest.raises(ValueError, match="no run_args"):
        adoption.recorded_settings({})


def test_a_groups_numbers_average_its_finished_seeds_only(tmp_path: Path) -> None:
    grid = {
        "description": "two seeds, one stopped part-way",
        "defaults": {"algo": "hrlmg", "env": "PointMultiGoal-v0", "seeds": [0, 1], "protocol": {"max_batches": 2}},
        "groups": {"point": {"env_kwargs": {"n_goals": 2}}},
    }
    experiment = parse_experiment("two_seeds", grid)
    cells = experiment.cells()

    def write(seed: int, successes: list[float]) -> None:
        folder = spec.cell_folder(tmp_path, next(c for c in cells if c.seed == seed))
        folder.mkdir(parents=True, exist_ok=True)
        rows = [
            {"batch": b + 1, "timesteps": 100 * (b + 1), "wall_time_s": 1.0, "success_rate": rate}
            for b, rate in enumerate(successes)
        ]
        (folder / f"curve_seed{seed}.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))

    write(1, [0.0])  # stopped at batch 1 of 2: nothing finished yet, its latest batch is shown
    (partial,) = tables.summarize_groups(experiment, cells, tmp_path)
    assert partial.partial and partial.metrics["success_rate"]["mean"] == 0.0
    assert "partial: no seed finished" in tables.markdown_table(experiment, [partial])
    write(0, [0.5, 1.0])  # seed 0 finished: the mean is its number alone
    (summary,) = tables.summarize_groups(experiment, cells, tmp_path)
    assert not summary.partial and summary.counted == ["point_s0"]
    assert summary.metrics["success_rate"] == {"mean": 1.0, "std": 0.0, "per_seed": [1.0]}
    assert summary.timesteps_per_cell == 200.0
    table = tables.markdown_table(experiment, [summary])
    assert "| 2 (1) |" in table and "1 unfinished seed(s) not in the mean" in table


def test_untrained_rows_on_one_source_are_compared_paired_by_seed(tmp_path: Path) -> None:
    tested = {"protocol": {"max_batches": 0}, "actuator_from": "big", "env_kwargs": {"n_goals": 3}}
    grid = {
        "description": "a model under its learned selector and under a rule, on the same test episodes",
        "defaults": {"algo": "hrlmg", "env": "PointMultiGoal-v0", "seeds": [0, 1], "protocol": {"max_batches": 1}},
        "groups": {
            "big": {"env_kwargs": {"n_goals": 3}},
            "rule": {**tested, "hyperparams": {"selector": "nearest"}},
            "learned": {**tested, "hyperparams": {"transfer_selector": True}},
            "other_count": {**tested, "env_kwargs": {"n_goals": 4}},
        },
    }
    experiment = parse_experiment("pairs", grid)
    cells = experiment.cells()
    results = {("rule", 0): (1.0, 300), ("rule", 1): (0.8, 500), ("learned", 0): (0.9, 400), ("learned", 1): (0.8, 700)}
    for (group, seed), (success, length) in results.items() | {("other_count", 0): (0.0, 9)}.items():
        folder = spec.cell_folder(tmp_path, next(c for c in cells if c.group == group and c.seed == seed))
        folder.mkdir(parents=True)
        row = {"batch": 0, "timesteps": 0, "wall_time_s": 1.0, "success_rate": success, "ep_len": length}
        (folder / f"curve_seed{seed}.jsonl").write_text(json.dumps(row) + "\n")
    summaries = tables.summarize_groups(experiment, cells, tmp_path)
    comparisons = tables.paired_comparisons(summaries)
    # the 4-goal row has no partner on its test environment; the learned selector is the reference
    assert {key: [s.group.name for s in members] for key, members in comparisons.items()} == {
        "big, 3 goals": ["learned", "rule"]
    }
    lines = tables.paired_comparison_lines(summaries)
    assert "| big, 3 goals | 0, 1 | learned | 0.85 | - | 550 | - |" in lines
    # per-seed differences: success +0.1 and 0.0, episode length -100 and -200
    assert "| big, 3 goals | 0, 1 | rule | 0.90 | +0.05 ± 0.05 | 400 | -150 ± 50 |" in lines
    assert "paired by seed" in tables.markdown_table(experiment, summaries)


#: the groups of the shipped grids whose cells are runs made outside the runner, adopted
ADOPTED = {
    "fig5": ("hrlmg",),
    "table3": ("ant_reacher_n2", "ant_fourrooms_n2"),
    "hac_published": ("hac_reacher_n1", "hac_fourrooms_n1"),
}


def test_the_adopted_runs_are_the_cells_own_data() -> None:
    # each adopted cell's folder in the repository's results holds the run and its record (the source and
    # the commits it ran at): the grids need no other folder, and the table still says so
    for name, groups in ADOPTED.items():
        experiment = load_experiment(name)
        root = ROOT / "results" / "reproduce" / name
        cells = [cell for group in groups for cell in experiment.group(group).cells()]
        for cell in cells:
            folder = spec.cell_folder(root, cell)
            record = json.loads((folder / f"adopted_seed{cell.seed}.json").read_text())
            result = protocol.cell_result(root, cell)
            assert result.finished and result.adopted_from == record["source"], cell.name
            assert record["source_commits"] and isinstance(record["final_model"], bool), cell.name
        table = tables.markdown_table(experiment, tables.summarize_groups(experiment, cells, root))
        assert table.count("adopted: the runs of `results/") == len(groups), name


def test_hacs_defaults_groups_are_the_full_groups() -> None:
    # HAC's defaults are the "_full" configuration, so its defaults cells take those runs: the same resolved
    # settings, and each seed's cell adopts the same seed's run
    experiment = load_experiment("hac_published")
    for task in ("reacher", "fourrooms"):
        defaults, full = experiment.group(f"hac_{task}_n1"), experiment.group(f"hac_{task}_n1_full")
        assert adoption.cell_hyperparameters(defaults.cells()[0]) == adoption.cell_hyperparameters(full.cells()[0])
        assert [cell.adopt for cell in defaults.cells()] == [
            f"results/reproduce/hac_published/{cell.name}" for cell in full.cells()
        ]
        # the runs before the change keep their settings: written out, not HAC's defaults
        faithful = adoption.cell_hyperparameters(experiment.group(f"hac_{task}_n1_faithful").cells()[0])
        assert (faithful["her_ratio"], faithful["limit_top_level_in_training"]) == (0.8, False)


def test_help_names_every_shipped_experiment(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    shipped = {path.stem for path in (ROOT / "sb3_hrlmg" / "experiments" / "configs").glob("*.yml")}
    assert "fig4_room" in shipped and set(spec.experiment_names()) == shipped
    for name in shipped:
        assert name in text.split("The experiments shipped with the package:")[1], name
    assert "--figure-m" in text and "--no-adopt" in text


def _m_group(label: str, m: int, rates: list[float] | None, paper: float | None = None) -> dict[str, Any]:
    metrics = (
        {} if rates is None else {"success_rate": {"mean": sum(rates) / len(rates), "std": 0.0, "per_seed": rates}}
    )
    paper_entry = None if paper is None else {"success_rate": paper, "text": ""}
    return {"label": label, "env_kwargs": {"m": m, "n_goals": 2}, "metrics": metrics, "paper": paper_entry}


def test_fig4_is_drawn_from_the_tables(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    table = {
        "experiment": "fig4_room",
        "groups": [
            _m_group("HRL-MG", 5, [1.0, 0.9], paper=1.0),
            _m_group("HRL-MG", 0, [1.0], paper=1.0),
            _m_group("HRL-MG", 19, None, paper=0.8),  # not run yet: its paper value only
            _m_group("Q-learning", 5, [0.0, 0.0]),
            {"label": "point", "env_kwargs": {"n_goals": 2}, "metrics": {}},  # no m: left out
        ],
    }
    lines = success_against_m(table)
    assert set(lines) == {"HRL-MG", "Q-learning"}
    assert [point["m"] for point in lines["HRL-MG"]] == [0, 5, 19]
    assert lines["HRL-MG"][1]["mean"] == pytest.approx(0.95) and lines["HRL-MG"][2]["mean"] is None
    assert lines["HRL-MG"][2]["paper"] == 0.8 and lines["Q-learning"][0]["seeds"] == 2
    # the command: both grids' tables (nothing trained yet: their paper values), one panel each
    figure = tmp_path / "fig4.png"
    argv = ["fig4_room", "fig4", "--table-only", "--quiet", "--out", str(tmp_path), "--figure-m", str(figure)]
    assert main(argv) == 0
    assert figure.stat().st_size > 0 and f"figure: {figure}" in capsys.readouterr().out
    assert {path.parent.name for path in tmp_path.glob("*/table.json")} == {"fig4_room", "fig4"}


def test_the_table_counts_batches_of_the_protocol_the_cells_ran_under(tmp_path: Path) -> None:
    experiment = load_experiment("smoke")
    cells = spec.with_protocol(experiment.cells(), max_batches=7)  # --max-batches 7
    summaries = tables.summarize_groups(experiment, cells, tmp_path)
    assert summaries and all(summary.group.protocol.max_batches == 7 for summary in summaries)
    planned = {group.protocol.max_batches for group in experiment.groups}
    assert 7 not in planned  # the grid file's own count is another


def test_the_table_shows_each_cells_curve_at_the_quarters_of_the_protocol(tmp_path: Path) -> None:
    assert tables.milestone_batches(20) == [5, 10, 15, 20]
    assert tables.milestone_batches(5) == [1, 2, 4, 5]
    assert tables.milestone_batches(2) == []
    experiment = parse_experiment(
        "quarters", {"defaults": {**TINY, "protocol": {"max_batches": 4}}, "groups": {"g": {}}}
    )
    (cell,) = experiment.cells()
    folder = tmp_path / cell.name
    folder.mkdir(parents=True)
    rows = [{"batch": b, "success_rate": b / 10, "timesteps": 100 * b, "wall_time_s": 36.0 * b} for b in (1, 2, 3)]
    (folder / f"curve_seed{cell.seed}.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    lines = tables.milestone_lines(experiment, [cell], tmp_path)
    # best batch 0.30; fewer than 5 batches so far: the mean of those there are
    assert lines[-1] == f"| {cell.name} | 0.10 | 0.20 | 0.30 | - | 0.30 | 0.20 | 300 | 0.03 h |"
    # a curve that fell from its best: the best, and the mean of its last 5 batches only
    successes = (0.1, 0.9, 0.5, 0.5, 0.5, 0.5, 0.6)
    rows = [
        {"batch": b, "success_rate": s, "timesteps": 100 * b, "wall_time_s": 36.0 * b}
        for b, s in enumerate(successes, start=1)
    ]
    (folder / f"curve_seed{cell.seed}.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    lines = tables.milestone_lines(experiment, [cell], tmp_path)
    assert "| best | last 5 | steps | wall-clock |" in lines[-3]
    assert lines[-1] == f"| {cell.name} | 0.10 | 0.90 | 0.50 | 0.50 | 0.90 | 0.52 | 700 | 0.07 h |"


def test_a_step_bounded_cell_is_shown_at_the_quarters_of_its_budget(tmp_path: Path) -> None:
    protocol = {"max_batches": 100_000, "max_steps": 1_000, "converged_success": 0.9, "converged_batches": 2}
    experiment = parse_experiment("steps", {"defaults": {**TINY, "protocol": protocol}, "groups": {"g": {}}})
    (cell,) = experiment.cells()
    folder = tmp_path / cell.name
    folder.mkdir(parents=True)
    # batches of 200 steps; converged at batch 3 (600 steps), before the budget's last quarters
    rows = [
        {"batch": b, "success_rate": s, "timesteps": 200 * b, "wall_time_s": 36.0 * b}
        for b, s in ((1, 0.1), (2, 0.9), (3, 1.0))
    ]
    (folder / f"curve_seed{cell.seed}.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    lines = tables.milestone_lines(experiment, [cell], tmp_path)
    assert "| cell | budget | 25% of the steps | 50% of the steps | 75% of the steps | 100% of the steps |" in lines[-3]
    assert lines[-1] == f"| {cell.name} | 1,000 | 0.90 | 1.00 | 1.00 | 1.00 | 600 | 0.03 h |"
    assert not any("batch 25000" in line for line in lines)
