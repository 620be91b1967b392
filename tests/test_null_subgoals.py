"""``null_subgoal_redraws``: a continuous level does not keep a proposal the level below already achieves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sb3_hrlmg import HAC, HRLMG
from sb3_hrlmg.hierarchy.settings import ActuatorSettings

PUBLISHED_POINT = Path(__file__).resolve().parent.parent / "models" / "hrlmg_point2.zip"


def upper_proposing_where_it_stands(redraws: int) -> tuple[HRLMG, np.ndarray, np.ndarray]:
    """An HRL-MG on the point task whose upper level's policy outputs the achieved subgoal itself."""
    model = HRLMG("PointMultiGoal-v0", seed=0, null_subgoal_redraws=redraws, learning_starts=0)
    obs, _ = model.env.envs[0].reset(seed=1)  # type: ignore[union-attr]
    state = obs["observation"]
    achieved = model.actuator.projections[0](state)
    upper = model.upper
    null_output = upper.scale(achieved)
    upper._network = lambda inputs: np.tile(null_output, (inputs.shape[0], 1))  # type: ignore[method-assign]
    return model, state, achieved


def test_a_null_proposal_is_drawn_again_until_the_level_below_has_not_achieved_it() -> None:
    model, state, achieved = upper_proposing_where_it_stands(redraws=10)
    test = model.goal_spec.subgoal_test  # type: ignore[union-attr]
    for seed in range(20):
        subgoal, scaled = model.upper.act(
            state, state[:2], False, np.random.default_rng(seed), achieved_subgoal=achieved
        )
        assert not test(achieved, subgoal), seed
        np.testing.assert_allclose(model.upper.unscale(scaled), subgoal)


def test_without_redraws_the_proposal_and_the_random_stream_are_unchanged() -> None:
    model, state, achieved = upper_proposing_where_it_stands(redraws=0)
    rng = np.random.default_rng(3)
    subgoal, _ = model.upper.act(state, state[:2], False, rng, achieved_subgoal=achieved)
    assert model.goal_spec.subgoal_test(achieved, subgoal)  # type: ignore[union-attr]
    assert rng.random() == np.random.default_rng(3).random()  # no draw was taken


def test_the_bottom_level_never_redraws() -> None:
    model = HRLMG("PointMultiGoal-v0", seed=0, null_subgoal_redraws=5)
    assert model.bottom.child_goal_test is None and model.upper.child_goal_test is not None
    assert model.upper.config.null_subgoal_redraws == 5 and model.null_subgoal_redraws == 5


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3"])
def test_bad_redraw_counts_are_named(bad: object) -> None:
    with pytest.raises(ValueError, match="null_subgoal_redraws must be an integer >= 0"):
        ActuatorSettings(null_subgoal_redraws=bad)  # type: ignore[arg-type]


def test_defaults_hrlmg_redraws_and_the_hac_baseline_keeps_every_proposal() -> None:
    assert HRLMG("PointMultiGoal-v0").upper.config.null_subgoal_redraws == 10
    assert HAC("PointMultiGoal-v0").level1.config.null_subgoal_redraws == 0


def test_a_saved_model_keeps_its_redraws_and_takes_others_at_load(tmp_path: Path) -> None:
    path = tmp_path / "model.zip"
    HRLMG("PointMultiGoal-v0", seed=0, null_subgoal_redraws=3).save(path)
    assert HRLMG.load(path).upper.config.null_subgoal_redraws == 3
    loaded = HRLMG.load(path, null_subgoal_redraws=7)
    assert loaded.null_subgoal_redraws == 7 and loaded.upper.config.null_subgoal_redraws == 7


def test_a_model_saved_before_the_setting_loads_as_it_was_trained() -> None:
    # models/hrlmg_point2.zip predates null_subgoal_redraws: it was trained and evaluated without redraws
    assert HRLMG.load(PUBLISHED_POINT).null_subgoal_redraws == 0
    assert HRLMG.load(PUBLISHED_POINT, null_subgoal_redraws=10).upper.config.null_subgoal_redraws == 10


def test_gaussian_redraws_stay_near_the_policy_and_exploration_redraws_may_jump() -> None:
    # every exploratory draw uniform (random_action_prob 1): "exploration" redraws land anywhere in the
    # subgoal box; "gaussian" ones only ever add the policy's noise to its null proposal
    spreads = {}
    for noise in ("exploration", "gaussian"):
        model = HRLMG(
            "PointMultiGoal-v0", seed=0, null_subgoal_redraws=1, random_action_prob=1.0, null_subgoal_redraw_noise=noise
        )
        obs, _ = model.env.envs[0].reset(seed=1)  # type: ignore[union-attr]
        state = obs["observation"]
        achieved = model.actuator.projections[0](state)
        null_output = model.upper.scale(achieved)
        model.upper._network = lambda inputs, out=null_output: np.tile(out, (inputs.shape[0], 1))  # type: ignore[method-assign]
        draws = [
            model.upper.act(state, state[:2], False, np.random.default_rng(seed), achieved_subgoal=achieved)[1]
            for seed in range(50)
        ]
        spreads[noise] = float(np.abs(np.array(draws) - null_output).max())
    noise_std = ActuatorSettings().action_noise_std
    assert spreads["gaussian"] < 5 * noise_std < spreads["exploration"]


def test_a_model_saved_before_the_redraw_noise_loads_with_exploration_redraws() -> None:
    assert HRLMG.load(PUBLISHED_POINT).null_subgoal_redraw_noise == "exploration"
    with pytest.raises(ValueError, match="null_subgoal_redraw_noise must be one of"):
        ActuatorSettings(null_subgoal_redraw_noise="uniform")


def bottom_subgoals_of_a_still_robot(redraw_without_progress: bool, steps: int) -> list[np.ndarray]:
    """The bottom level's subgoal at each of ``steps`` deterministic predictions, on a point whose
    bottom level never moves it (zero actions) and whose upper level always proposes the same far subgoal."""
    model = HRLMG(
        "PointMultiGoal-v0", seed=0, horizon=3, learning_starts=0, redraw_without_progress=redraw_without_progress
    )
    bottom, upper = model.actuator.levels
    bottom._network = lambda inputs: np.zeros((inputs.shape[0], 2))  # type: ignore[method-assign]
    upper._network = lambda inputs: np.full((inputs.shape[0], 2), 0.5)  # type: ignore[method-assign]
    env = model.env.envs[0]  # type: ignore[union-attr]
    obs, _ = env.reset(seed=1)
    state, start, subgoals = None, np.array([True]), []
    for _ in range(steps):
        batch = {key: np.asarray(value)[None] for key, value in obs.items()}
        action, state = model.predict(batch, state=state, episode_start=start, deterministic=True)
        subgoals.append(state[0, model.actuator.subgoal_slice(0)].copy())
        obs, *_ = env.step(action[0])
        start = np.array([False])
    return subgoals


def test_a_level_whose_child_made_no_progress_draws_its_next_proposal_again() -> None:
    horizon = 3
    kept = bottom_subgoals_of_a_still_robot(False, 2 * horizon + 1)
    redrawn = bottom_subgoals_of_a_still_robot(True, 2 * horizon + 1)
    # without the rule the same state gives the same proposal after every missed attempt
    assert all(np.array_equal(kept[0], subgoal) for subgoal in kept)
    # with it, the first proposal is the policy's, the next ones (from the unchanged state) are drawn again
    np.testing.assert_array_equal(redrawn[0], kept[0])
    assert all(np.array_equal(redrawn[k], redrawn[0]) for k in range(horizon))
    assert not np.array_equal(redrawn[horizon], redrawn[0])
    assert not np.array_equal(redrawn[2 * horizon], redrawn[horizon])


def test_redraw_without_progress_is_on_for_the_ant_reacher_and_off_elsewhere_and_for_old_models() -> None:
    assert HRLMG("AntMultiGoal-v0").actuator.redraw_without_progress
    assert not HAC("AntMultiGoal-v0").actuator.redraw_without_progress
    assert not HRLMG("PointMultiGoal-v0").actuator.redraw_without_progress
    assert not HRLMG.load(PUBLISHED_POINT).redraw_without_progress
    # the published model keeps every proposal (null_subgoal_redraws 0): the rule needs redraws too
    loaded = HRLMG.load(PUBLISHED_POINT, redraw_without_progress=True, null_subgoal_redraws=10)
    assert loaded.actuator.redraw_without_progress
