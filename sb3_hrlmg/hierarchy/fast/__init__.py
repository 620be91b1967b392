"""Speed kernels of the goal hierarchy: the same arithmetic as SB3's, with less Python per update.

* :mod:`~sb3_hrlmg.hierarchy.fast.actor_critic`: a DDPG/TD3 level's training phase, batched.
* :mod:`~sb3_hrlmg.hierarchy.fast.dqn`: a DQN level's training phase (its inputs, and its updates in
  numpy or through autograd), checked against SB3's ``DQN.train``.
* :mod:`~sb3_hrlmg.hierarchy.fast.encoding`: one-hot cell encodings of states and goals.
* :mod:`~sb3_hrlmg.hierarchy.fast.numpy_mlp`: acting and goal values on numpy copies of the policies.
"""
