# RL-Zoo-style hyperparameters of HRL-MG, one entry per environment id.
# Goal spaces, goal tests and subgoal bounds are read from the environment, never set here.
# `env_kwargs` are passed to gym.make; everything else to the HRLMG constructor.
# The horizon defaults to ceil(sqrt(step limit per goal)): 23 (Ant reacher), 27 (Ant four rooms),
# 15 (Point), 18 (Point four rooms), 15 (Maze, m = 5).

AntMultiGoal-v0:
  n_timesteps: !!float 2e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  learning_starts: 25000
  deterministic_action_scale: 0.8
  redraw_without_progress: true
  batch_size: 1024
  gradient_steps: 80
  buffer_size: 1000000

AntFourRoomsMultiGoal-v0:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  learning_starts: 40000
  deterministic_action_scale: 0.6
  redraw_without_progress: true
  terminate_on_fall: true
  batch_size: 1024
  gradient_steps: 80
  buffer_size: 1000000

PointMultiGoal-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  learning_starts: 5000

PointFourRoomsMultiGoal-v0:
  n_timesteps: !!float 5e5
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 2}
  learning_starts: 5000

# The upper level picks subgoals among the free cells the bottom level can reach (discrete_subgoals
# and reachable_subgoals, the defaults on the maze); with these defaults and batch 1024 the README's
# m = 5 runs first reached 90% after 1.8-1.9M steps.
Maze2DMultiGoal-v0:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {m: 5, n_goals: 2}
  # 8 mazes stepped together, and the maze's own updates (sb3_hrlmg.defaults): the results page,
  # ablations M3 and M4
  n_envs: 8
  learning_starts: 5000
  batch_size: 256
  gradient_steps: 40
  max_updates_per_step: 0.1

# Gymnasium-Robotics' mazes with n goals (the `robotics` extra; sb3_hrlmg.envs.robotics), 1 goal: the
# maze's own task. The settings of the robotics experiment (sb3_hrlmg/experiments/configs/robotics.yml):
# at most 0.1 updates per level per primitive step (short successful episodes would cost several times
# the steps otherwise), and on the ant training episodes that end on a fall, torques of half the motors'
# range (the Gymnasium ant falls over under random full-range torques: benchmarks/ant_falls.py) and
# deterministic torques at 0.6 of that. The same values are HRLMG's defaults for these ids
# (sb3_hrlmg.defaults).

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
  deterministic_action_scale: 0.6

sb3_hrlmg/AntMaze_Open-v5:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1
  terminate_on_fall: true
  primitive_action_scale: 0.5
  deterministic_action_scale: 0.6

sb3_hrlmg/AntMaze_Medium-v5:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1
  terminate_on_fall: true
  primitive_action_scale: 0.5
  deterministic_action_scale: 0.6

sb3_hrlmg/AntMaze_Large-v5:
  n_timesteps: !!float 3e6
  policy: MultiInputPolicy
  monitor_kwargs: "dict(info_keywords=('is_success',))"
  env_kwargs: {n_goals: 1}
  max_updates_per_step: 0.1
  terminate_on_fall: true
  primitive_action_scale: 0.5
  deterministic_action_scale: 0.6
