"""Speed kernels of the goal hierarchy: the same arithmetic as SB3's, with less Python per update.

* :mod:`~sb3_hrlmg.hierarchy.fast.actor_critic`: a DDPG/TD3 level's update, batched.
* :mod:`~sb3_hrlmg.hierarchy.fast.dqn`: a DQN level's update, checked against SB3's ``DQN.train``.
* :mod:`~sb3_hrlmg.hierarchy.fast.encoding`: one-hot cell encodings of states and goals.
"""
