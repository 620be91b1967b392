# The paper's Fig. 4 on the perfect maze (Maze2DMultiGoal-v0's default layout, the harder task: our
# tabular Q-learning gets 0% there at m = 5 with 3.2M steps in the room calibration), with the
# protocol of fig4_room.yml (the calibrated room) so that the two layouts compare cell for cell.
#
# Budgets, per 49 free cells and grown with the free cells (sb3_hrlmg.experiments.spec.maze_step_budget; a
# perfect maze has fewer free cells than the room of the same m, so smaller budgets):
# * 500,000: the budget both methods get (`hrlmg_*`, `qlearning_*`);
# * 5,000,000: Q-learning's 10x rows (`qlearning_10x_*`), the calibration's budget.
# HRL-MG: its maze defaults (sb3_hrlmg/defaults.py) on 8 mazes stepped together, at most 0.1 updates per
# level per primitive step (max_updates_per_step), and a cell ends once 5 test batches in a row reach 0.95
# (converged_success). Q-learning: 1024 agents side by side in numpy (QLearning's n_agents), batches of
# 200,000 episodes, every budget to its end. Paper numbers: HRL-MG's curve and Q-learning's, as in
# fig4_room.
description: >-
  Fig. 4 on the perfect maze: HRL-MG and Q-learning on Maze2DMultiGoal-v0 with 2 goals for m in
  {0, 5, 10, 15, 19}, 4 seeds, 500,000 steps per 49 free cells for both (Q-learning also with 10x), 20
  deterministic test episodes; an HRL-MG cell ends early once 5 test batches in a row reach 0.95.
defaults:
  env: Maze2DMultiGoal-v0
  seeds: [0, 1, 2, 3]
  protocol: {batch_episodes: 100, test_episodes: 20, max_batches: 100000}
groups:
  hrlmg_m0: {algo: hrlmg, env_kwargs: {m: 0, n_goals: 2}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 500000, converged_success: 0.95}, paper: {success_rate: 1.0, text: "100%"}}
  hrlmg_m5: {algo: hrlmg, env_kwargs: {m: 5, n_goals: 2}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 2030612, converged_success: 0.95}, paper: {success_rate: 1.0, text: "100%"}}
  hrlmg_m10: {algo: hrlmg, env_kwargs: {m: 10, n_goals: 2}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 4581632, converged_success: 0.95}, paper: {success_rate: 0.9, text: "about 90%"}}
  hrlmg_m15: {algo: hrlmg, env_kwargs: {m: 15, n_goals: 2}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 8153061, converged_success: 0.95}, paper: {success_rate: 0.8, text: "> 80%"}}
  hrlmg_m19: {algo: hrlmg, env_kwargs: {m: 19, n_goals: 2}, n_envs: 8, hyperparams: {max_updates_per_step: 0.1}, protocol: {max_steps: 11744897, converged_success: 0.95}, paper: {success_rate: 0.8, text: "> 80%"}}
  qlearning_m0: {algo: qlearning, env_kwargs: {m: 0, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 500000, batch_episodes: 200000}}
  qlearning_m5: {algo: qlearning, env_kwargs: {m: 5, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 2030612, batch_episodes: 200000}}
  qlearning_m10: {algo: qlearning, env_kwargs: {m: 10, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 4581632, batch_episodes: 200000}}
  qlearning_m15: {algo: qlearning, env_kwargs: {m: 15, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 8153061, batch_episodes: 200000}}
  qlearning_m19: {algo: qlearning, env_kwargs: {m: 19, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 11744897, batch_episodes: 200000}}
  qlearning_10x_m0: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 0, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 5000000, batch_episodes: 200000}, paper: {success_rate: 1.0, text: "100% (Q-learning)"}}
  qlearning_10x_m5: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 5, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 20306122, batch_episodes: 200000}, paper: {success_rate: 1.0, text: "100% (Q-learning)"}}
  qlearning_10x_m10: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 10, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 45816326, batch_episodes: 200000}, paper: {success_rate: 0.8, text: "about 80% (Q-learning)"}}
  qlearning_10x_m15: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 15, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 81530612, batch_episodes: 200000}, paper: {success_rate: 0.0, text: "about 0 (Q-learning)"}}
  qlearning_10x_m19: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 19, n_goals: 2}, n_envs: 1024, protocol: {max_steps: 117448979, batch_episodes: 200000}, paper: {success_rate: 0.0, text: "about 0 (Q-learning)"}}
