# The paper's Fig. 4: HRL-MG against tabular Q-learning on the maze for several difficulties m.
#
# The maze sweep's protocol (benchmarks/maze_sweep.py): 2 goals, a step budget of 80,000 primitive
# steps for the 49 free cells of m = 0 grown with the free cells (budget x free cells / 49), the same for
# both algorithms; 4 seeds; the final row's 20 deterministic test episodes are the figure's point (a test
# after every 100 training episodes gives the curve). `max_batches` is only an upper bound here: the step
# budget ends every run. The `qlearning_10x` groups give Q-learning ten times the budget (the README
# found it needs about that much on the small mazes). HRL-MG: its defaults on the maze
# (sb3_hrlmg/defaults.py) on 8 mazes stepped together (n_envs: 8); its budget counts the steps of all 8. A test checks these budgets against the
# sweep's rule (sb3_hrlmg.reproduce.maze_step_budget).
description: >-
  Fig. 4: HRL-MG and Q-learning on Maze2DMultiGoal-v0 with 2 goals for m in {0, 5, 10, 15, 19}, 4 seeds,
  80,000 steps per 49 free cells (Q-learning also with 10x), 20 deterministic test episodes.
defaults:
  env: Maze2DMultiGoal-v0
  seeds: [0, 1, 2, 3]
  protocol: {batch_episodes: 100, test_episodes: 20, max_batches: 100000}
groups:
  hrlmg_m0: {algo: hrlmg, env_kwargs: {m: 0, n_goals: 2}, n_envs: 8, protocol: {max_steps: 80000}, paper: {success_rate: 1.0, text: "100%"}}
  hrlmg_m5: {algo: hrlmg, env_kwargs: {m: 5, n_goals: 2}, n_envs: 8, protocol: {max_steps: 324897}, paper: {success_rate: 1.0, text: "100%"}}
  hrlmg_m10: {algo: hrlmg, env_kwargs: {m: 10, n_goals: 2}, n_envs: 8, protocol: {max_steps: 733061}}
  hrlmg_m15: {algo: hrlmg, env_kwargs: {m: 15, n_goals: 2}, n_envs: 8, protocol: {max_steps: 1304489}}
  hrlmg_m19: {algo: hrlmg, env_kwargs: {m: 19, n_goals: 2}, n_envs: 8, protocol: {max_steps: 1879183}}
  qlearning_m0: {algo: qlearning, env_kwargs: {m: 0, n_goals: 2}, protocol: {max_steps: 80000}, paper: {success_rate: 1.0, text: "100%"}}
  qlearning_m5: {algo: qlearning, env_kwargs: {m: 5, n_goals: 2}, protocol: {max_steps: 324897}, paper: {success_rate: 1.0, text: "100%"}}
  qlearning_m10: {algo: qlearning, env_kwargs: {m: 10, n_goals: 2}, protocol: {max_steps: 733061}}
  qlearning_m15: {algo: qlearning, env_kwargs: {m: 15, n_goals: 2}, protocol: {max_steps: 1304489}}
  qlearning_m19: {algo: qlearning, env_kwargs: {m: 19, n_goals: 2}, protocol: {max_steps: 1879183}}
  qlearning_10x_m0: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 0, n_goals: 2}, protocol: {max_steps: 800000}}
  qlearning_10x_m5: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 5, n_goals: 2}, protocol: {max_steps: 3248979}}
  qlearning_10x_m10: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 10, n_goals: 2}, protocol: {max_steps: 7330612}}
  qlearning_10x_m15: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 15, n_goals: 2}, protocol: {max_steps: 13044897}}
  qlearning_10x_m19: {algo: qlearning, label: "Q-learning, 10x steps", env_kwargs: {m: 19, n_goals: 2}, protocol: {max_steps: 18791836}}
