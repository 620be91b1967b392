from sb3_hrlmg.hac.hac import HAC

__all__ = ["HAC"]
