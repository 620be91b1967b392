"""HRL-MG's policy: the container of its three learners' SB3 policies."""

from sb3_hrlmg.hierarchy.policies import HierarchyPolicy

#: The one policy of HRLMG; the name is what SB3 and the RL Zoo pass as ``policy``.
MultiInputPolicy = HierarchyPolicy

__all__ = ["HierarchyPolicy", "MultiInputPolicy"]
