"""What the package's older files need to load: the one place that knows former module paths and formats.

Saved models and replay buffers pickle classes by their module path (an SB3 zip's ``policy_class``,
a buffer pickle's buffer class). The modules of :mod:`sb3_hrlmg.hierarchy` lived in
``sb3_hrlmg.common`` until December 2026, so files saved before then name those paths:
:func:`install_module_aliases` makes each old path an alias of its new module, and such files load
unchanged. Nothing new is saved under the old paths. A model saved before one of today's settings
existed loads with the value it was trained with (:data:`LEGACY_SETTING_VALUES`).
"""

from __future__ import annotations

import importlib
import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

#: settings added after models were first saved, with the value that reproduces a model saved
#: before the setting existed (it was trained and evaluated so)
LEGACY_SETTING_VALUES: Mapping[str, Any] = {
    "null_subgoal_redraws": 0,
    "null_subgoal_redraw_noise": "exploration",
    "redraw_without_progress": False,
    "deterministic_action_scale": 1.0,
    "terminate_on_fall": False,
    "max_updates_per_step": math.inf,
    "propose_reachable_goal": False,
    "avoid_repeated_subgoals": False,
    "subgoal_penalty_rule": "missed",
    "penalty_replay_weight": 1.0,
    "free_space_subgoals": False,
    "subgoal_search": 0,
}


def legacy_settings(saved: Mapping[str, Any]) -> dict[str, Any]:
    """The settings fields of a saved model, with each field it predates at its legacy value.

    A model saved before 24 December 2026 without ``top_buffer_size``, or with ``None`` there, gave its
    top level the capacity of every other level, ``buffer_size``; it is written so, since ``None`` now
    takes the environment's default (and models saved since hold a number).
    """
    values = dict(saved)
    for name, value in LEGACY_SETTING_VALUES.items():
        values.setdefault(name, value)
    if values.get("top_buffer_size") is None and values.get("buffer_size") is not None:
        values["top_buffer_size"] = values["buffer_size"]
    return values


#: former module path -> current module path
MOVED_MODULES: dict[str, str] = {
    "sb3_hrlmg.common.base": "sb3_hrlmg.hierarchy.algorithm",
    "sb3_hrlmg.common.hierarchy": "sb3_hrlmg.hierarchy.actuator",
    "sb3_hrlmg.common.levels": "sb3_hrlmg.hierarchy.levels",
    "sb3_hrlmg.common.settings": "sb3_hrlmg.hierarchy.settings",
    "sb3_hrlmg.common.buffers": "sb3_hrlmg.hierarchy.buffers",
    "sb3_hrlmg.common.policies": "sb3_hrlmg.hierarchy.policies",
    "sb3_hrlmg.common.selectors": "sb3_hrlmg.hierarchy.selectors",
    "sb3_hrlmg.common.wrappers": "sb3_hrlmg.hierarchy.option_env",
    "sb3_hrlmg.common.dqn_update": "sb3_hrlmg.hierarchy.fast.dqn",
    "sb3_hrlmg.common.actor_critic_update": "sb3_hrlmg.hierarchy.fast.actor_critic",
    "sb3_hrlmg.common.encoding": "sb3_hrlmg.hierarchy.fast.encoding",
    "sb3_hrlmg.common.flat_goal_env": "sb3_hrlmg.baselines.her",
}


def install_module_aliases() -> None:
    """Register every former module path in ``sys.modules`` as its current module (idempotent)."""
    for old, new in MOVED_MODULES.items():
        if old not in sys.modules:
            sys.modules[old] = importlib.import_module(new)


# ------------------------------------------------------------------- old result and checkpoint formats
#: the ``learn`` budget of every batch of a run whose curve rows predate the planned budget (rows
#: without ``planned_timesteps``): resumed, such a run goes on as it started, its schedules at their start
LEGACY_BATCH_BUDGET = 10**12


def predates_planned_budget(rows: Sequence[Mapping[str, Any]]) -> bool:
    """Whether a run's curve rows were written before runs planned their budget (no ``planned_timesteps``)."""
    return bool(rows) and "planned_timesteps" not in rows[0]


def old_checkpoint_zip(out: str | Path, seed: int) -> Path:
    """The model of a checkpoint of the layout before checkpoint folders: ``OUT/checkpoint_seed<seed>.zip``,
    written apart from ``OUT/buffers_seed<seed>.pkl`` (so the two cannot be checked against each other:
    a resume refuses it, an evaluation still reads the model)."""
    return Path(out) / f"checkpoint_seed{seed}.zip"
