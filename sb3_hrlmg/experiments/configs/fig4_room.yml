# The paper's Fig. 4 on the calibrated maze: Maze2DMultiGoal-v0 with layout="room" (the open grid, on
# which our tabular Q-learning follows the paper's Q-learning curve in the room calibration).
#
# Budgets, per 49 free cells and grown with the free cells (sb3_hrlmg.experiments.spec.maze_step_budget):
# * 5,000,000: the calibration's budget, Q-learning's (`qlearning_10x_*`); with it Q-learning made
#   1.00 / 1.00 / 0.70 / 0.10 at m = 0 / 5 / 10 / 15 (the paper's Q-learning: 100 / 100 / ~80 / ~0).
# * 500,000, a tenth of it: the budget both methods get (`hrlmg_*`, `qlearning_*`). HRL-MG at the
#   calibration's own budget would need 37M-225M steps per cell at m = 5-19, days per seed at its
#   ~2,700 steps/s alone on 2 cores; a tenth is up to 22.5M steps per cell at m = 19 (--dry-run).
# HRL-MG: its maze defaults (sb3_hrlmg/defaults.py) on 8 mazes stepped together, with at most 0.1
# updates per level per primitive step (max_updates_per_step: the 40 per episode of a long episode, fewer
# once the episodes are short), and each cell ends once 5 test batches in a row reach 0.95
# (converged_success): a converged policy's short episodes made the budget's last millions of steps the
# dearest (one session's Fig. 4 cells). Q-learning runs every budget to its end. Q-learning: 1024 agents
# side by side in numpy (QLearning's n_agents), batches of 200,000 episodes so that the tests and
# checkpoints cost little beside training (as in the calibration). Paper numbers: HRL-MG's curve (100%
# up to m = 5, about 90% at m = 10, above 80% up to m = 19) and Q-learning's for the 10x rows.
description: >-
  Fig. 4 on the calibrated maze (layout room): HRL-MG and Q-learning on Maze2DMultiGoal-v0 with 2 goals
  for m in {0, 5, 10, 15, 19}, 4 seeds, 500,000 steps per 49 free cells for both (Q-learning also with
  10x, the calibration's budget), 20 deterministic test episodes; an HRL-MG cell ends early once 5 test
  batches in a row reach 0.95.
defaults:
  env: Maze2DMultiGoal-v0
  seeds: [0, 1, 2, 3]
  protocol: {batch_episodes: 100, test_episodes: 20, max_batches: 100000}
groups:
  hrlmg_m0: {algo: hrlmg, env_kwargs: {m: 0, n_goals: 2, layout: room}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 826530, converged_success: 0.95}, paper: {success_rate: 1.0, text: "100%"}}
  hrlmg_m5: {algo: hrlmg, env_kwargs: {m: 5, n_goals: 2, layout: room}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 3683673, converged_success: 0.95}, paper: {success_rate: 1.0, text: "100%"}}
  hrlmg_m10: {algo: hrlmg, env_kwargs: {m: 10, n_goals: 2, layout: room}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 8581632, converged_success: 0.95}, paper: {success_rate: 0.9, text: "about 90%"}}
  hrlmg_m15: {algo: hrlmg, env_kwargs: {m: 15, n_goals: 2, layout: room}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 15520408, converged_success: 0.95}, paper: {success_rate: 0.8, text: "> 80%"}}
  hrlmg_m19: {algo: hrlmg, env_kwargs: {m: 19, n_goals: 2, layout: room}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 22540816, converged_success: 0.95}, paper: {success_rate: 0.8, text: "> 80%"}}
  qlearning_m0: {algo: qlearning, env_kwargs: {m: 0, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 826530, batch_episodes: 200000}}
  qlearning_m5: {algo: qlearning, env_kwargs: {m: 5, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 3683673, batch_episodes: 200000}}
  qlearning_m10: {algo: qlearning, env_kwargs: {m: 10, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 8581632, batch_episodes: 200000}}
  qlearning_m15: {algo: qlearning, env_kwargs: {m: 15, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 15520408, batch_episodes: 200000}}
  qlearning_m19: {algo: qlearning, env_kwargs: {m: 19, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 22540816, batch_episodes: 200000}}
  qlearning_10x_m0: {algo: qlearning, label: "Q-learning, 10x steps (the calibration)", env_kwargs: {m: 0, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 8265306, batch_episodes: 200000}, paper: {success_rate: 1.0, text: "100% (Q-learning)"}}
  qlearning_10x_m5: {algo: qlearning, label: "Q-learning, 10x steps (the calibration)", env_kwargs: {m: 5, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 36836734, batch_episodes: 200000}, paper: {success_rate: 1.0, text: "100% (Q-learning)"}}
  qlearning_10x_m10: {algo: qlearning, label: "Q-learning, 10x steps (the calibration)", env_kwargs: {m: 10, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 85816326, batch_episodes: 200000}, paper: {success_rate: 0.8, text: "about 80% (Q-learning)"}}
  qlearning_10x_m15: {algo: qlearning, label: "Q-learning, 10x steps (the calibration)", env_kwargs: {m: 15, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 155204081, batch_episodes: 200000}, paper: {success_rate: 0.0, text: "about 0 (Q-learning)"}}
  qlearning_10x_m19: {algo: qlearning, label: "Q-learning, 10x steps (the calibration)", env_kwargs: {m: 19, n_goals: 2, layout: room}, n_envs: 1024, protocol: {max_steps: 225408163, batch_episodes: 200000}, paper: {success_rate: 0.0, text: "about 0 (Q-learning)"}}
