# RL-Zoo-style hyperparameters of tabular Q-learning (sb3_hrlmg.qlearning.QLearning), the HRL-MG
# paper's Fig. 4 baseline. `env_kwargs` are passed to gym.make; everything else to the QLearning
# constructor. The table is keyed by (agent cell, next unreached goal cell in listed order) and
# each stretch towards one target is learnt as its own segment (goal_segments), see the class
# docstring. m = 5 as in zoo_configs/hrlmg.yml; larger m needs far more steps (the table has
# free cells^2 x 4 entries).

Maze2DMultiGoal-v0:
  n_timesteps: !!float 1e7
  policy: TabularPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {m: 5, n_goals: 2}
  learning_rate: 1.0
  gamma: 0.99
  goal_segments: true
  exploration_fraction: 0.5
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
