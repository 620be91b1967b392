from sb3_hrlmg.hrlmg.hrlmg import HRLMG
from sb3_hrlmg.hrlmg.policies import HierarchyPolicy, MultiInputPolicy

__all__ = ["HRLMG", "HierarchyPolicy", "MultiInputPolicy"]
