# RL-Zoo hyperparameters of the DDPG + HER baseline: stock SB3 with HerReplayBuffer on the flat
# goal-env view sb3_hrlmg.baselines.her.FlatGoalEnv (goals taken one at a time in listed
# order; reward 0 on reaching the current target, else -1). One entry per environment id.
#
# Algorithm per entry: DDPG for the four continuous-action ids; DQN for Maze2DMultiGoal-v0 (DDPG
# needs continuous actions; its entry is the same recipe with DQN, i.e. make_dqn_her). Run the maze
# entry with `--algo dqn` and the others with `--algo ddpg`, e.g.
#   python -m rl_zoo3.train --algo ddpg --env PointMultiGoal-v0 --conf-file zoo_configs/ddpg_her.yml --gym-packages sb3_hrlmg
#   python -m rl_zoo3.train --algo dqn --env Maze2DMultiGoal-v0 --conf-file zoo_configs/ddpg_her.yml --gym-packages sb3_hrlmg
#
# The settings are make_ddpg_her's / make_dqn_her's defaults, which follow HRL-MG's actuator levels
# (3 x 64 networks, learning rate 1e-3, gamma 0.98, tau 0.05, batch 1024, 40 updates after every
# episode, Gaussian action noise 0.2); n_timesteps, env_kwargs and learning_starts are those of
# zoo_configs/hrlmg.yml, so both methods get the same step budget on the same tasks.

AntMultiGoal-v0:
  n_timesteps: !!float 2e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  env_wrapper: sb3_hrlmg.baselines.her.FlatGoalEnv
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(n_sampled_goal=4, goal_selection_strategy='future')"
  policy_kwargs: "dict(net_arch=[64, 64, 64])"
  learning_rate: !!float 1e-3
  buffer_size: 1000000
  learning_starts: 25000
  batch_size: 1024
  tau: 0.05
  gamma: 0.98
  train_freq: [1, "episode"]
  gradient_steps: 40
  noise_type: normal
  noise_std: 0.2

AntFourRoomsMultiGoal-v0:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  env_wrapper: sb3_hrlmg.baselines.her.FlatGoalEnv
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(n_sampled_goal=4, goal_selection_strategy='future')"
  policy_kwargs: "dict(net_arch=[64, 64, 64])"
  learning_rate: !!float 1e-3
  buffer_size: 1000000
  learning_starts: 40000
  batch_size: 1024
  tau: 0.05
  gamma: 0.98
  train_freq: [1, "episode"]
  gradient_steps: 40
  noise_type: normal
  noise_std: 0.2

PointMultiGoal-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  env_wrapper: sb3_hrlmg.baselines.her.FlatGoalEnv
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(n_sampled_goal=4, goal_selection_strategy='future')"
  policy_kwargs: "dict(net_arch=[64, 64, 64])"
  learning_rate: !!float 1e-3
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 1024
  tau: 0.05
  gamma: 0.98
  train_freq: [1, "episode"]
  gradient_steps: 40
  noise_type: normal
  noise_std: 0.2

PointFourRoomsMultiGoal-v0:
  n_timesteps: !!float 5e5
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  env_wrapper: sb3_hrlmg.baselines.her.FlatGoalEnv
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(n_sampled_goal=4, goal_selection_strategy='future')"
  policy_kwargs: "dict(net_arch=[64, 64, 64])"
  learning_rate: !!float 1e-3
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 1024
  tau: 0.05
  gamma: 0.98
  train_freq: [1, "episode"]
  gradient_steps: 40
  noise_type: normal
  noise_std: 0.2

# DQN + HER (run with --algo dqn): the maze has Discrete(4) actions
Maze2DMultiGoal-v0:
  n_timesteps: !!float 5e5
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {m: 5, n_goals: 2}
  env_wrapper: sb3_hrlmg.baselines.her.FlatGoalEnv
  replay_buffer_class: HerReplayBuffer
  replay_buffer_kwargs: "dict(n_sampled_goal=4, goal_selection_strategy='future')"
  policy_kwargs: "dict(net_arch=[64, 64, 64])"
  learning_rate: !!float 1e-3
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  gamma: 0.98
  train_freq: [1, "episode"]
  gradient_steps: 40
  target_update_interval: 1000
  exploration_fraction: 0.3
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
