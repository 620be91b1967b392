# RL-Zoo-style hyperparameters of the HAC baseline, one entry per environment id.
# HAC's defaults are the published code's (3 x 64 networks, Adam 1e-3, gamma 0.98, no target networks,
# 40 updates of batch 1024 per level after each episode, 30% random actions, subgoal testing 0.3 with the
# published penalty rule, HAC's replay mix, H top-level subgoals per goal in training). The horizon
# defaults to ceil(step limit per goal ** (1 / n_levels)): 23 for the Ant reacher with 2 levels, 27 four
# rooms. On the Ant tasks the pre-training and the levels' memory are HAC's per goal (sb3_hrlmg.defaults:
# reacher 12,500 steps, 265k / 12,500 transitions; four rooms 21,000, 365k / 15,000), left out here so that
# they follow `--env-kwargs n_goals:N`. `env_kwargs` go to gym.make; everything else to the HAC constructor.

AntMultiGoal-v0:
  n_timesteps: !!float 2e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  n_levels: 2

AntFourRoomsMultiGoal-v0:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  n_levels: 2

PointMultiGoal-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  n_levels: 2
  learning_starts: 5000

PointFourRoomsMultiGoal-v0:
  n_timesteps: !!float 5e5
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  n_levels: 2
  learning_starts: 5000

Maze2DMultiGoal-v0:
  n_timesteps: !!float 5e5
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {m: 5, n_goals: 2}
  n_levels: 2
  learning_starts: 5000
  batch_size: 256

# Gymnasium-Robotics' mazes with n goals (the `robotics` extra; sb3_hrlmg.envs.robotics), 1 goal: the
# maze's own task. The settings of the robotics experiment (sb3_hrlmg/experiments/configs/robotics.yml):
# at most 0.1 updates per level per primitive step (short successful episodes would cost several times
# the steps otherwise), and on the ant training episodes that end on a fall and torques of half the
# motors' range (the Gymnasium ant falls over under random full-range torques: benchmarks/ant_falls.py).

sb3_hrlmg/PointMaze_UMaze-v3:
  n_timesteps: !!float 1e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1

sb3_hrlmg/PointMaze_Open-v3:
  n_timesteps: !!float 1e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1

sb3_hrlmg/PointMaze_Medium-v3:
  n_timesteps: !!float 1e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1

sb3_hrlmg/PointMaze_Large-v3:
  n_timesteps: !!float 1e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1

sb3_hrlmg/AntMaze_UMaze-v5:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1
  terminate_on_fall: true
  primitive_action_scale: 0.5

sb3_hrlmg/AntMaze_Open-v5:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1
  terminate_on_fall: true
  primitive_action_scale: 0.5

sb3_hrlmg/AntMaze_Medium-v5:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1
  terminate_on_fall: true
  primitive_action_scale: 0.5

sb3_hrlmg/AntMaze_Large-v5:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1
  terminate_on_fall: true
  primitive_action_scale: 0.5
