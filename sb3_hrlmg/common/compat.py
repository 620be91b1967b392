"""What the package's older files need to load: the one place that knows former module paths and formats.

Saved models and replay buffers pickle classes by their module path (an SB3 zip's ``policy_class``,
a buffer pickle's buffer class). The modules of :mod:`sb3_hrlmg.hierarchy` lived in
``sb3_hrlmg.common`` until December 2026, so files saved before then name those paths:
:func:`install_module_aliases` makes each old path an alias of its new module, and such files load
unchanged. Nothing new is saved under the old paths.
"""

from __future__ import annotations

import importlib
import sys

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
