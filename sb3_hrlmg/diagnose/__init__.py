"""Diagnoses of trained models, of the tasks and of learning curves: where episodes are lost, and why.

One command runs them all, ``python -m sb3_hrlmg.diagnose <name> [flags]`` (``--help`` lists them,
``<name> --help`` gives a diagnosis's flags). Each diagnosis is a module with
``add_arguments(parser)`` (its flags) and ``run(args)``, and functions that return its report as a
dict for use from Python (``goal_chain.chain_report(model, ...)``). Models are loaded with
:func:`~sb3_hrlmg.diagnose.common.load_hierarchy`, which reads their class from the file.

>>> sorted(DIAGNOSES)
['falls', 'goal-chain', 'layout', 'levels', 'stalls', 'upper-choices', 'walls', 'windows']
"""

from __future__ import annotations

#: the command names and the modules of ``sb3_hrlmg.diagnose`` that run them (listed in this order)
DIAGNOSES: dict[str, str] = {
    "goal-chain": "goal_chain",
    "upper-choices": "upper_choices",
    "falls": "falls",
    "stalls": "stalls",
    "levels": "levels",
    "layout": "layout",
    "walls": "walls",
    "windows": "windows",
}

__all__ = ["DIAGNOSES"]
