# Rough training speeds of one cell, for the estimates of `python -m sb3_hrlmg.reproduce --dry-run`
# (read by sb3_hrlmg.experiments.estimate). ESTIMATES, in primitive steps per wall-clock second of one
# run, its test episodes included: `timesteps / wall_time_s` of the last curve row of finished runs,
# measured on the project's 2-core machine with the protocol's default test share, one run at a time.
# Two runs at once on 2 cores run each at about this speed; more runs than cores do not. Entries marked
# "guess" are scaled from a neighbour. A cell on n_envs environments (a DummyVecEnv) is taken to run at
# the same speed, counted over all of them: on the Ant, 2 and 4 environments ran at 0.97 and 0.92 times
# the speed of one.

# the estimate of an (algorithm, environment) pair the table does not list
default: 200.0

# algorithm -> environment id -> steps per second
steps_per_second:
  hrlmg:
    AntMultiGoal-v0: 420.0
    AntFourRoomsMultiGoal-v0: 310.0  # guess: HAC's four-rooms / reacher ratio
    PointMultiGoal-v0: 360.0
    PointFourRoomsMultiGoal-v0: 300.0  # guess
    # the finished Fig. 4 cells with m >= 5 (8 environments, beside another run) made 1,240 to 4,100
    # steps/s, median about 2,100; 1,700 is their lower half. m = 0 ran 850-1,500.
    Maze2DMultiGoal-v0: 1700.0
    # the robotics cells hrlmg_pointmaze_medium_n1/n2 (beside another run: 470-810, their lower half)
    sb3_hrlmg/PointMaze_Medium-v3: 550.0
    # the AntMaze 1-goal cells to their budgets, each beside another run (an entry for a frame_skip comes
    # before the id's own: more frames per action, fewer actions per second)
    sb3_hrlmg/AntMaze_UMaze-v5: 549.0  # hrlmg_antmaze_umaze_n1_s0, 5 frames
    "sb3_hrlmg/AntMaze_UMaze-v5[frame_skip=15]": 137.0  # the 15-frame cells: 137-160
    "sb3_hrlmg/AntMaze_UMaze-v5[frame_skip=30]": 89.0  # hrlmg_antmaze_umaze_n1_fs30_s0
  hac:
    # the robotics cells hac_pointmaze_medium_n1/n2, beside another run: 690-990
    sb3_hrlmg/PointMaze_Medium-v3: 690.0
    AntMultiGoal-v0: 250.0
    AntFourRoomsMultiGoal-v0: 186.0
    PointMultiGoal-v0: 570.0
    PointFourRoomsMultiGoal-v0: 480.0  # guess
    Maze2DMultiGoal-v0: 250.0  # guess
  ddpg_her:
    AntMultiGoal-v0: 220.0
    AntFourRoomsMultiGoal-v0: 200.0  # guess
    PointMultiGoal-v0: 78.0
    PointFourRoomsMultiGoal-v0: 78.0  # guess
  sac_her:
    # the stopped cell sac_her_pointmaze_medium_n1_s0: 99,617 steps in 665 s beside two runs
    sb3_hrlmg/PointMaze_Medium-v3: 150.0
    sb3_hrlmg/AntMaze_UMaze-v5: 180.0  # guess
    # sac_her_antmaze_umaze_n1_fs30_s0 to its budget, on one torch thread beside other runs
    "sb3_hrlmg/AntMaze_UMaze-v5[frame_skip=30]": 82.0
  qlearning:
    Maze2DMultiGoal-v0: 35000.0

# Whole-cell speed of the learners whose n_envs are agents side by side in numpy rather than
# environments (Q-learning's n_agents): a cell with at least `agents` agents is taken to run at
# `steps_per_second`; fewer agents keep the one-agent entry above (an estimate on the slow side).
# Q-learning with 1024 agents: the Fig. 4 room calibration's cells (empty room and obstacles 0.2,
# m = 5 to 15) made 130,000 to 232,000 steps/s, beside other jobs; 150,000 is their lower half.
agent_steps_per_second:
  qlearning:
    Maze2DMultiGoal-v0: {agents: 1024, steps_per_second: 150000.0}
