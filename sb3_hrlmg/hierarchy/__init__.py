"""The goal hierarchy that HRL-MG and HAC share: the algorithm base, the actuator, its levels and their buffers.

* :mod:`~sb3_hrlmg.hierarchy.algorithm`: :class:`HierarchicalAlgorithm`, the SB3 ``BaseAlgorithm``
  both algorithms subclass (``collect_rollouts``, ``train``, ``learn``; ``predict`` delegates to the policy).
* :mod:`~sb3_hrlmg.hierarchy.actuator`: :class:`GoalHierarchy`, the levels composed per environment row.
* :mod:`~sb3_hrlmg.hierarchy.levels`: :class:`GoalLevel`, one level, its learner and its buffer's protocol.
* :mod:`~sb3_hrlmg.hierarchy.settings`, :mod:`~sb3_hrlmg.hierarchy.buffers`,
  :mod:`~sb3_hrlmg.hierarchy.policies`, :mod:`~sb3_hrlmg.hierarchy.selectors`,
  :mod:`~sb3_hrlmg.hierarchy.option_env`.
* :mod:`~sb3_hrlmg.hierarchy.fast`: the speed kernels (batched updates, numpy acting, encodings).
"""
