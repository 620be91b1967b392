"""Defaults that depend on the environment: ``learn()``'s training budget and per-environment
hyperparameters.

``HRLMG("AntMultiGoal-v0").learn()`` trains the configuration listed here for that environment
for the default budget. A constructor argument whose default is ``None`` and that appears in
:data:`ENVIRONMENT_DEFAULTS` takes the value listed for the environment's id (``env.spec.id``),
else the value in :data:`GENERIC_DEFAULTS`; an argument given explicitly always wins. A value
written :class:`PerGoal` counts per desired goal of the episode (HAC's counts of episodes, kept in
steps: a 2-goal episode is twice a 1-goal one). The zoo configs (``zoo_configs/*.yml``) carry the
same values, for their entry's goal count, and a test keeps them in step.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class PerGoal:
    """A default counted per desired goal: ``value`` times the episode's goal count.

    :param value: the count for a one-goal episode (steps or transitions).
    """

    value: int

    def for_goals(self, n_goals: int) -> int:
        """The count for episodes of ``n_goals`` desired goals."""
        return self.value * int(n_goals)


#: training episodes of ``learn()`` without ``total_timesteps``: the paper's protocol, 20 batches of
#: 100 training episodes. Counted as primitive steps at the episode step limit (the most those
#: episodes can take), since ``learn`` counts steps.
DEFAULT_TRAINING_EPISODES = 2_000

#: the Gymnasium-Robotics mazes that ``sb3_hrlmg.envs`` registers with n goals (the ``robotics`` extra): the
#: one list of their ids, which ``sb3_hrlmg.envs.ROBOTICS_ENV_IDS`` maps to the mazes they wrap
MAZE_NAMES = ("UMaze", "Open", "Medium", "Large")
POINT_MAZE_IDS = tuple(f"sb3_hrlmg/PointMaze_{name}-v3" for name in MAZE_NAMES)
ANT_MAZE_IDS = tuple(f"sb3_hrlmg/AntMaze_{name}-v5" for name in MAZE_NAMES)

# HRL-MG on the Gymnasium-Robotics mazes: the settings every robotics cell of the results page ran with
# (sb3_hrlmg/experiments/configs/robotics.yml). At most 0.1 updates per level per primitive step, the
# maze's rule (ablation M4): a successful point-maze episode of 150 steps would otherwise cost 40. On the
# ant, which falls over under random whole-range torques in 98% of 500-step episodes and cannot get up
# (benchmarks/ant_falls.py): half-range torques (20% falls), training episodes that end on a fall, and
# deterministic torques at 0.6 (on a first AntMaze model test falls 60% -> none at the same success,
# results/reproduce/robotics/antmaze_test_torques.json)
_POINT_MAZE_HRLMG: Mapping[str, Any] = {"max_updates_per_step": 0.1}
_ANT_MAZE_HRLMG: Mapping[str, Any] = {
    "max_updates_per_step": 0.1,
    "terminate_on_fall": True,
    "primitive_action_scale": 0.5,
    "deterministic_action_scale": 0.6,
}

#: values of the environment-dependent arguments where the environment has no entry below
GENERIC_DEFAULTS: Mapping[str, Mapping[str, Any]] = {
    # null_subgoal_redraws: beyond the paper for HRL-MG (the stalls of ablation A1 on the results page); the HAC
    # baseline keeps every proposal, as published
    # 40 updates of batch 1024 per level after every episode: HAC's values
    "HRLMG": {"learning_starts": 5_000, "null_subgoal_redraws": 10, "gradient_steps": 40, "batch_size": 1024},
    # HAC's levels keep 500k transitions where the environment lists no published memory
    "HAC": {
        "learning_starts": 5_000,
        "null_subgoal_redraws": 0,
        "gradient_steps": 40,
        "batch_size": 1024,
        "buffer_size": 500_000,
    },
}

#: per algorithm class and environment id: the best configuration we have measured (the README's
#: results name the runs behind each entry)
ENVIRONMENT_DEFAULTS: Mapping[str, Mapping[str, Mapping[str, Any]]] = {
    "HRLMG": {
        # HAC's "no updates in the first 25 episodes" (the README's Ant runs). Beyond the paper, measured
        # on the final models of three runs (the results page, ablations A2 and A3): the
        # deterministic policy's torques at 0.8 (test falls 15-27% -> 3-9%) and redraws where the
        # bottom level stood still under a subgoal (stalls 3-17% -> 0). 80 updates per episode: a
        # 2-goal episode is twice HAC's 1-goal one, so 80 keeps HAC's updates per primitive step
        # (one seed: batch 10 0.98 against 0.76 with 40, ablation A4 on the results page)
        "AntMultiGoal-v0": {
            "learning_starts": 25_000,
            "gradient_steps": 80,
            "deterministic_action_scale": 0.8,
            "redraw_without_progress": True,
        },
        # about HAC's four-rooms learning start (30 episodes, 42,000 steps at 2 goals) with the reacher's
        # three kept factors: not ablated on four rooms for HRL-MG; on HAC's four rooms, 80 updates and
        # torques at 0.8 gave 0.66 / 0.38 at 1M steps against 0.20 for HAC's earlier defaults (the
        # results page, ablation R3).
        # Training episodes end on a fall: without it HRL-MG's 2-goal four-rooms tests fell over in
        # 20-50% of episodes (the results page, ablation R1); HAC on the reacher trained
        # so fell in 0-2% (ablation R1). Deterministic torques at 0.6, not the
        # reacher's 0.8: on the final model of the 2-goal four-rooms run with these defaults 0.61 ->
        # 0.78 (test falls 0.25 -> 0.03, 100 episodes); falls at 2-4% on every four-rooms model measured
        # (the results page, ablation R2); a test-time setting, training is unchanged
        "AntFourRoomsMultiGoal-v0": {
            "learning_starts": 40_000,
            "gradient_steps": 80,
            "deterministic_action_scale": 0.6,
            "redraw_without_progress": True,
            "terminate_on_fall": True,
        },
        # HAC's 40 updates per episode, of a quarter of its batch: on the 2-goal m = 5 maze as much
        # success per step as 40 x 1024 at a fraction of the cost; fewer updates (10 or 20) learned
        # far slower (the results page, ablation M3). At most 0.1 updates per level per
        # primitive step: the 40 of a long episode (up to 400 steps) unchanged, fewer once episodes
        # are short, where a converged policy's 20-step episodes made learn 3.4x slower per step
        # (the results page, ablation M4); every Fig. 4 room cell of HRL-MG ran with it
        "Maze2DMultiGoal-v0": {"batch_size": 256, "max_updates_per_step": 0.1},
        **{env_id: _POINT_MAZE_HRLMG for env_id in POINT_MAZE_IDS},
        **{env_id: _ANT_MAZE_HRLMG for env_id in ANT_MAZE_IDS},
    },
    # HAC's published ant tasks, per goal (docs/hac_audit.md, items 26 and 27): no updates in the first 25
    # (reacher) / 30 (four rooms) episodes of 500 / 700 steps, a bottom level that keeps about its last
    # 500 episodes (265k / 365k steps) and a top level about as many (12,500 / 15,000 of our rows: one per
    # proposal, where HAC stored three copies and a penalty). With these and HAC's replay mix and top-level
    # limit (HAC's signature), 1 goal at 1M steps, 2 seeds: reacher 0.89 +- 0.03, four rooms 0.67 +- 0.13
    # (the results page, "HAC as published"). Measured with 2 levels; with 3, the middle level takes
    # buffer_size as well
    "HAC": {
        "AntMultiGoal-v0": {
            "learning_starts": PerGoal(12_500),
            "buffer_size": PerGoal(265_000),
            "top_buffer_size": PerGoal(12_500),
        },
        "AntFourRoomsMultiGoal-v0": {
            "learning_starts": PerGoal(21_000),
            "buffer_size": PerGoal(365_000),
            "top_buffer_size": PerGoal(15_000),
        },
    },
}


def environment_defaults(algorithm: str, env_id: str | None, n_goals: int = 1) -> dict[str, Any]:
    """The environment-dependent arguments of ``algorithm`` (a class name) on ``env_id``, for
    episodes of ``n_goals`` desired goals (:class:`PerGoal` values are multiplied out)."""
    if int(n_goals) < 1:
        raise ValueError(f"n_goals must be >= 1, got {n_goals!r}")
    values = dict(GENERIC_DEFAULTS.get(algorithm, {}))
    if env_id is not None:
        values.update(ENVIRONMENT_DEFAULTS.get(algorithm, {}).get(env_id, {}))
    return {name: value.for_goals(n_goals) if isinstance(value, PerGoal) else value for name, value in values.items()}


def default_total_timesteps(max_episode_steps: int) -> int:
    """``learn()``'s budget in primitive steps: :data:`DEFAULT_TRAINING_EPISODES` full-length episodes."""
    return DEFAULT_TRAINING_EPISODES * int(max_episode_steps)
