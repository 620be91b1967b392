"""The batch protocol of sb3_hrlmg.experiments.protocol: the planned budget (schedules that decay over the run) and
the test metrics beyond success."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from sb3_hrlmg.analysis.evaluation import EpisodeRecord, episode_metrics, follows_nearest_order, nearest_first_order
from sb3_hrlmg.experiments.checkpoints import (
    checkpoint_dir,
    curve_finished,
    final_model_path,
    find_checkpoint_model,
    is_finished,
)
from sb3_hrlmg.experiments.protocol import train_cell
from sb3_hrlmg.experiments.spec import BatchProtocol
from sb3_hrlmg.hrlmg import HRLMG

POINT = {"max_episode_steps": 30}
HYPER = {"learning_starts": 0, "gradient_steps": 1, "batch_size": 32, "buffer_size": 5000}


def read_rows(out: Path) -> list[dict]:
    return [json.loads(line) for line in (out / "curve_seed0.jsonl").read_text().splitlines()]


def test_planned_budget_makes_the_selector_epsilon_decay(tmp_path: Path) -> None:
    protocol = BatchProtocol(batch_episodes=2, test_episodes=2, max_batches=3)
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path)
    rows = read_rows(tmp_path)
    assert [row["planned_timesteps"] for row in rows] == [3 * 2 * 30] * 3
    rates = [row["selector_exploration_rate"] for row in rows]
    assert rates == sorted(rates, reverse=True) and rates[-1] < 0.9, rates  # decays (final 0.05 by 30%)
    assert rows[-1]["progress_remaining"] < rows[0]["progress_remaining"] < 1.0
    for key in ("success_rate", "goals_reached", "goals_fraction", "ep_len", "path_length", "nearest_order_rate"):
        assert key in rows[-1], key
    assert "nearest_choice_rate" in rows[-1]
    state = json.loads((checkpoint_dir(tmp_path, 0) / "state.json").read_text())
    assert state["planned_timesteps"] == 180 and state["protocol"]["max_batches"] == 3
    assert is_finished(tmp_path, 0, protocol) and not is_finished(tmp_path, 0, BatchProtocol(2, 2, 4))


def test_a_fresh_clone_knows_a_finished_run_by_its_curve(tmp_path: Path) -> None:
    # a repository keeps the curve files and the final models, not the checkpoints (their buffers are large)
    protocol = BatchProtocol(batch_episodes=2, test_episodes=1, max_batches=2)
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path)
    assert final_model_path(tmp_path, 0).is_file()
    curve = (tmp_path / "curve_seed0.jsonl").read_text()
    shutil.rmtree(checkpoint_dir(tmp_path, 0))
    assert curve_finished(tmp_path, 0, protocol) and is_finished(tmp_path, 0, protocol)
    assert not is_finished(tmp_path, 0, BatchProtocol(2, 1, 3))
    # actuator transfer and --evaluate-only find the final model
    assert find_checkpoint_model(tmp_path, 0) == final_model_path(tmp_path, 0)
    assert HRLMG.load(find_checkpoint_model(tmp_path, 0)).num_timesteps > 0
    # resuming a finished run without its checkpoint trains nothing and keeps the curve
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path, resume=True)
    assert (tmp_path / "curve_seed0.jsonl").read_text() == curve and not checkpoint_dir(tmp_path, 0).exists()
    # a partial last line (killed while writing) is not a finished row
    (tmp_path / "curve_seed0.jsonl").write_text(curve.splitlines()[0] + "\n" + curve.splitlines()[1][:20])
    assert not curve_finished(tmp_path, 0, protocol)
    assert not curve_finished(tmp_path / "nothing", 0, protocol)


def test_a_run_started_before_the_planned_budget_keeps_the_old_behaviour(tmp_path: Path) -> None:
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, BatchProtocol(2, 1, 1), tmp_path)
    # make the checkpoint look like one written before planned_timesteps existed
    state_file = checkpoint_dir(tmp_path, 0) / "state.json"
    state = json.loads(state_file.read_text())
    for row in state["rows"]:
        del row["planned_timesteps"]
    state_file.write_text(json.dumps(state))
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, {}, 0, BatchProtocol(2, 1, 2), tmp_path, resume=True)
    rows = read_rows(tmp_path)
    assert [row["batch"] for row in rows] == [1, 2]
    assert rows[1]["planned_timesteps"] is None
    assert rows[1]["selector_exploration_rate"] > 0.99  # learn(10**12): the schedule stays at its start


def test_a_step_budget_cuts_the_last_batch(tmp_path: Path) -> None:
    protocol = BatchProtocol(batch_episodes=100, test_episodes=1, max_batches=5, max_steps=45)
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path)
    rows = read_rows(tmp_path)
    assert len(rows) == 1 and rows[0]["timesteps"] == 45 and rows[0]["planned_timesteps"] == 45
    assert rows[0]["train_episodes"] <= 2  # counted, not batch x batch_episodes
    assert is_finished(tmp_path, 0, protocol)


def test_a_run_on_two_environments_counts_the_episodes_of_both_and_resumes(tmp_path: Path) -> None:
    protocol = BatchProtocol(batch_episodes=3, test_episodes=1, max_batches=1)
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path, n_envs=2)
    (row,) = read_rows(tmp_path)
    # both 30-step episodes end together: 2 at step 30, 2 more at step 60, the batch ends there
    assert row["n_envs"] == 2 and row["timesteps"] == 2 * 60 and row["train_episodes"] == 4
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, BatchProtocol(3, 1, 2), tmp_path, resume=True, n_envs=2)
    rows = read_rows(tmp_path)
    assert [row["batch"] for row in rows] == [1, 2] and rows[1]["train_episodes"] == 8
    assert rows[1]["timesteps"] == 4 * 60
    with pytest.raises(ValueError, match="n_envs must be an integer >= 1"):
        train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path / "bad", n_envs=0)


def test_the_runners_share_of_the_cores_sets_training_threads_and_a_resume_takes_the_new_one(tmp_path: Path) -> None:
    from sb3_hrlmg.experiments.backends import cell_training_threads

    assert [cell_training_threads(workers, 2) for workers in (1, 2, 3)] == [None, 1, 1]
    assert [cell_training_threads(workers, 16) for workers in (1, 2, 4, 32)] == [None, 8, 4, 1]
    protocol = BatchProtocol(batch_episodes=2, test_episodes=1, max_batches=1)
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path, resume=True, training_threads=1)
    assert read_rows(tmp_path)[-1]["hyperparams"]["training_threads"] == 1
    # resumed alone: the algorithm's default, not the checkpoint's value
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, BatchProtocol(2, 1, 2), tmp_path, resume=True)
    assert read_rows(tmp_path)[-1]["hyperparams"]["training_threads"] is None
    # a cell that gives its own value keeps it
    own, out = {**HYPER, "training_threads": 2}, tmp_path / "own"
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, own, 0, protocol, out, resume=True, training_threads=1)
    assert read_rows(out)[-1]["hyperparams"]["training_threads"] == 2


def test_a_stock_cell_trains_on_one_torch_thread_and_gives_the_caller_its_own_back(tmp_path: Path) -> None:
    import torch as th

    from sb3_hrlmg.experiments.protocol import STOCK_TORCH_THREADS

    seen: list[int] = []
    protocol = BatchProtocol(batch_episodes=2, test_episodes=1, max_batches=1)
    previous = th.get_num_threads()
    th.set_num_threads(2)
    try:
        stock = {"learning_starts": 0, "gradient_steps": 1, "batch_size": 32, "buffer_size": 5000}
        # the fault hook runs between a checkpoint's writes, after the batch's updates and tests
        train_cell("ddpg_her", "PointMultiGoal-v0", POINT, stock, 0, protocol, tmp_path / "ddpg",
                   fault=lambda point: seen.append(th.get_num_threads()))  # fmt: skip
        assert seen and set(seen) == {STOCK_TORCH_THREADS} and th.get_num_threads() == 2
        # a hierarchy keeps torch's setting outside its learn (which sets its own torch_num_threads)
        seen.clear()
        train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path / "hrlmg",
                   fault=lambda point: seen.append(th.get_num_threads()))  # fmt: skip
        assert set(seen) == {2}
    finally:
        th.set_num_threads(previous)


def test_training_environment_kwargs_leave_the_test_episodes_alone(tmp_path: Path) -> None:
    protocol = BatchProtocol(batch_episodes=2, test_episodes=2, max_batches=1)
    train_cell(
        "hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path, train_env_kwargs={"max_episode_steps": 10}
    )
    (row,) = read_rows(tmp_path)
    assert row["timesteps"] == 2 * 10  # the training episodes' limit
    assert row["success_rate"] == 0.0 and row["ep_len"] == 30  # the test episodes' own


def test_qlearning_cells_take_n_envs_as_agents_side_by_side(tmp_path: Path) -> None:
    maze = {"m": 0, "n_goals": 2}
    protocol = BatchProtocol(batch_episodes=40, test_episodes=2, max_batches=2)
    train_cell("qlearning", "Maze2DMultiGoal-v0", maze, {}, 0, protocol, tmp_path, n_envs=8)
    rows = read_rows(tmp_path)
    assert [row["batch"] for row in rows] == [1, 2]
    assert all(row["n_envs"] == 8 and row["hyperparams"]["n_agents"] == 8 for row in rows)
    assert 40 <= rows[0]["train_episodes"] < 40 + 8 and rows[-1]["timesteps"] % 8 == 0
    with pytest.raises(ValueError, match="qlearning's n_agents is the cell's n_envs"):
        train_cell("qlearning", "Maze2DMultiGoal-v0", maze, {"n_agents": 4}, 0, protocol, tmp_path / "x", n_envs=8)


def test_max_batches_zero_tests_the_model_as_built_and_trains_nothing(tmp_path: Path) -> None:
    # a 5-goal model from a 2-goal run's actuator under the nearest-first rule, as it comes
    source = tmp_path / "source"
    train_cell("hrlmg", "PointMultiGoal-v0", {"n_goals": 2, **POINT}, HYPER, 0, BatchProtocol(2, 1, 1), source)
    protocol = BatchProtocol(batch_episodes=2, test_episodes=3, max_batches=0)
    out = tmp_path / "as_built"
    five = {"n_goals": 5, **POINT}
    nearest = {**HYPER, "selector": "nearest", "horizon": 4}  # the source's horizon (its goals' step limit)
    train_cell(
        "hrlmg", "PointMultiGoal-v0", five, nearest, 0, protocol, out, actuator_from=final_model_path(source, 0),
        resume=True,
    )  # fmt: skip
    (row,) = read_rows(out)
    assert (row["batch"], row["train_episodes"], row["timesteps"], row["planned_timesteps"]) == (0, 0, 0, 0)
    assert row["n_goals"] == 5 and 0.0 <= row["goals_fraction"] <= 1.0
    assert is_finished(out, 0, protocol) and curve_finished(out, 0, protocol)
    curve = (out / "curve_seed0.jsonl").read_text()
    train_cell("hrlmg", "PointMultiGoal-v0", five, nearest, 0, protocol, out, resume=True)
    assert (out / "curve_seed0.jsonl").read_text() == curve  # finished: not tested again


def test_bad_protocol_fields_are_named() -> None:
    with pytest.raises(ValueError, match="batch_episodes must be an integer >= 1"):
        BatchProtocol(batch_episodes=0)
    with pytest.raises(ValueError, match="max_batches must be an integer >= 0, got -1"):
        BatchProtocol(max_batches=-1)
    with pytest.raises(ValueError, match=r"unknown field\(s\) \['episodes'\]"):
        BatchProtocol.from_mapping({"episodes": 3})


def test_a_converged_run_stops_at_its_streak_and_counts_as_finished(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from sb3_hrlmg.experiments import protocol as protocol_module

    # test success per batch: the streak of 2 at >= 0.9 is met at batch 5 (0.9, 1.0)
    rates = iter([0.5, 0.95, 0.8, 0.9, 1.0, 1.0, 1.0])
    real_evaluate = protocol_module.evaluate

    def scripted(model: object, env: object, n_episodes: int) -> dict:
        return {**real_evaluate(model, env, n_episodes), "success_rate": next(rates)}  # type: ignore[arg-type]

    monkeypatch.setattr(protocol_module, "evaluate", scripted)
    protocol = BatchProtocol(
        batch_episodes=2, test_episodes=1, max_batches=7, converged_success=0.9, converged_batches=2
    )
    train_cell("hrlmg", "PointMultiGoal-v0", POINT, HYPER, 0, protocol, tmp_path)
    assert [row["success_rate"] for row in read_rows(tmp_path)] == [0.5, 0.95, 0.8, 0.9, 1.0]
    assert is_finished(tmp_path, 0, protocol) and not is_finished(tmp_path, 0, BatchProtocol(2, 1, 7))
    shutil.rmtree(checkpoint_dir(tmp_path, 0))
    assert curve_finished(tmp_path, 0, protocol)
    assert not protocol.converged([{"success_rate": 1.0}]) and not BatchProtocol().converged(
        [{"success_rate": 1.0}] * 9
    )
    with pytest.raises(ValueError, match=r"converged_success must be None or a number in \(0, 1\], got 0"):
        BatchProtocol(converged_success=0)
    with pytest.raises(ValueError, match="converged_batches must be an integer >= 1"):
        BatchProtocol(converged_batches=0)


def record(reach: list[tuple[int, int]], chosen: list[tuple[int, int]], fell: bool | None = None) -> EpisodeRecord:
    path = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 3.0]])
    goals = np.array([[1.0, 0.0], [2.0, 3.0]])
    return EpisodeRecord(
        success=len(reach) == 2, goals_reached=len(reach), length=3, path=path, reach_order=reach,
        goals=goals, start=path[0], chosen_goals=chosen, fell_over=fell,
    )  # fmt: skip


def test_episode_metrics_beyond_success() -> None:
    assert nearest_first_order(np.zeros(2), np.array([[5.0, 0.0], [1.0, 0.0], [3.0, 0.0]])) == [1, 2, 0]
    nearest = record([(0, 1), (1, 3)], [(0, 0), (1, 1)], fell=False)
    far_first = record([(1, 3)], [(0, 1)], fell=True)
    assert follows_nearest_order(nearest) and not follows_nearest_order(far_first)
    assert nearest.path_length == pytest.approx(5.0)
    metrics = episode_metrics([nearest, far_first])
    assert metrics["success_rate"] == 0.5 and metrics["goals_reached"] == 1.5
    assert metrics["goals_fraction"] == 0.75 and metrics["ep_len"] == 3
    assert metrics["fell_over_rate"] == 0.5 and metrics["nearest_order_rate"] == 0.5
    # choices: goal 0 at the start (nearest), goal 1 once goal 0 is reached (the only one left); the
    # second episode's goal 1 at the start (goal 0 is nearer)
    assert metrics["nearest_choice_rate"] == pytest.approx(2 / 3)
    assert "fell_over_rate" not in episode_metrics([record([], [])])
