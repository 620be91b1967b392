# Beyond the paper: Gymnasium-Robotics' mazes with 1 and 2 goals (sb3_hrlmg.envs.robotics; needs the
# `robotics` extra). 1 goal is the maze's own task (start and goal in distinct cells, radius 0.45, its
# step limit: PointMaze_Medium 600, AntMaze_UMaze 700 steps per goal), so those rows compare with
# published single-goal results directly.
#
# HRL-MG and HAC with their generic defaults (the point-maze HAC groups ran before HAC's defaults became the
# published code's on 24 December 2026 and give the earlier ones explicitly; the AntMaze HAC groups, not yet
# run, take today's) (sb3_hrlmg/defaults.py: 40 updates of batch 1,024 per level
# after every episode, H = ceil(sqrt(steps per goal)): 25 on PointMaze_Medium, 27 on AntMaze_UMaze), plus:
# * at most 0.1 updates per level per primitive step (max_updates_per_step), the maze's rule: once the
#   policy succeeds, episodes are short and 40 updates per episode would cost several times the steps;
# * on the ant, training episodes end on a fall (terminate_on_fall, the four-rooms rule of the package's
#   own ant) and the bottom level's torques span half the motors' range (primitive_action_scale 0.5):
#   under uniformly random torques the Gymnasium ant (gear 150) falls over in 98% of 500-step episodes
#   (median step 102), 20% at half the range, 0% at 0.3; the package's HAC ant (gear 16) in none
#   (`python benchmarks/ant_falls.py`, benchmarks/results/ant_falls.json). Random torques are what the
#   levels act with before they learn, and in 30% of their steps after.
#   Test episodes act with the deterministic torques at 0.6 of that (deterministic_action_scale, the
#   four-rooms default; a test-time setting, training is unchanged): on the batch-17 checkpoint of a first
#   HRL-MG 1-goal run without it, test falls 0.60 -> 0.00 at the same success (0.10; 20 episodes,
#   `python -m sb3_hrlmg.diagnose falls proxy --env sb3_hrlmg/AntMaze_UMaze-v5 --n-goals 1 --action-scale
#   1.0 0.6`, results/reproduce/robotics/antmaze_test_torques.json).
# * the ant cells collect in one actor process while this one trains (n_actors 1, the asynchronous mode of
#   sb3_hrlmg.hierarchy.asynchronous: the same updates per step, each episode collected with the weights of
#   every phase but the previous one's; the AntMaze cell of commit 1c437e7 ran before that bound, with
#   weights up to 2 phases old), so a 3M-step cell takes both cores for about an hour instead of one core
#   for about 2.5 h.
# Stock SB3: SAC + HER with SB3's SAC defaults and the package's update schedule, 40 updates after every
# episode (make_sac_her), the same steps and test protocol.
# A cell of the hierarchies ends once 5 test batches in a row reach 0.95 (converged_success); the
# baselines go to their budget.
description: >-
  Gymnasium-Robotics mazes with n goals: HRL-MG, HAC and SAC + HER on sb3_hrlmg/PointMaze_Medium-v3
  (1M steps) and sb3_hrlmg/AntMaze_UMaze-v5 (3M steps) with 1 and 2 goals, 2 seeds; batches of 100
  training episodes, 20 deterministic test episodes after each.
defaults:
  seeds: [0, 1]
  protocol: {batch_episodes: 100, test_episodes: 20, max_batches: 100000}
groups:
  hrlmg_pointmaze_medium_n1:
    algo: hrlmg
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 1}
    hyperparams: {max_updates_per_step: 0.1}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  hrlmg_pointmaze_medium_n2:
    algo: hrlmg
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 2}
    hyperparams: {max_updates_per_step: 0.1}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  hrlmg_pointmaze_medium_n1_test50:
    algo: hrlmg
    label: HRL-MG, subgoal test rate 0.5
    # the first lever of the 1-goal cells' diagnosis (the upper level proposes positions inside walls, and
    # only tested proposals are penalised for it): half of the proposals tested instead of 30%
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 1}
    hyperparams: {max_updates_per_step: 0.1, subgoal_test_rate: 0.5}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the second lever (the next one the walls diagnosis named): every proposal moved to the nearest point of
  # the maze's free cells before the bottom level pursues it (free_space_subgoals), 1 and 2 goals
  hrlmg_pointmaze_medium_n1_free:
    algo: hrlmg
    label: HRL-MG, subgoals kept to free space
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 1}
    hyperparams: {max_updates_per_step: 0.1, free_space_subgoals: true}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  hrlmg_pointmaze_medium_n2_free:
    algo: hrlmg
    label: HRL-MG, subgoals kept to free space
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 2}
    hyperparams: {max_updates_per_step: 0.1, free_space_subgoals: true}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the third lever (the loops of the upper level, a policy still moving between test batches of 0.80-1.00):
  # more updates. The cap of 0.1 per step binds once episodes are short (a 150-step episode gets 15 of
  # its 40); here 80 per episode, at most 0.3 per step: 2-3 times the updates, 1 and 2 goals
  hrlmg_pointmaze_medium_n1_u3:
    algo: hrlmg
    label: HRL-MG, 80 updates per episode, at most 0.3 per step
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 1}
    hyperparams: {gradient_steps: 80, max_updates_per_step: 0.3}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  hrlmg_pointmaze_medium_n2_u3:
    algo: hrlmg
    label: HRL-MG, 80 updates per episode, at most 0.3 per step
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 2}
    hyperparams: {gradient_steps: 80, max_updates_per_step: 0.3}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the fourth lever: the actuator settings where HAC's published defaults differ from HRL-MG's (no target
  # networks, the penalty only once the level below used all its actions, no null-subgoal redraws, HAC's replay
  # mix), the settings of the ant maze's hrlmg_antmaze_umaze_n1_fs30_l2w01_hacact; 1 and 2 goals
  hrlmg_pointmaze_medium_n1_hacact:
    algo: hrlmg
    label: HRL-MG, HAC's actuator settings
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 1}
    hyperparams: &hac_actuator_on_hrlmg {max_updates_per_step: 0.1, tau: 1.0, subgoal_penalty_rule: exhausted, null_subgoal_redraws: 0, her_ratio: 0.6667, goal_selection_strategy: hac, penalty_replay_weight: 0.3333}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  hrlmg_pointmaze_medium_n2_hacact:
    algo: hrlmg
    label: HRL-MG, HAC's actuator settings
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 2}
    hyperparams: *hac_actuator_on_hrlmg
    protocol: {max_steps: 1000000, converged_success: 0.95}
  hac_pointmaze_medium_n1:
    algo: hac
    label: HAC, the package's earlier defaults
    # run before HAC's defaults became the published code's (24 December 2026): those defaults, given explicitly
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 1}
    hyperparams: &hac_earlier_defaults {max_updates_per_step: 0.1, tau: 0.05, subgoal_penalty_rule: missed, her_ratio: 0.8, goal_selection_strategy: future, penalty_replay_weight: 1.0, buffer_size: 500000, top_buffer_size: 500000, limit_top_level_in_training: false}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  hac_pointmaze_medium_n2:
    algo: hac
    label: HAC, the package's earlier defaults
    # run before HAC's defaults became the published code's (24 December 2026): those defaults, given explicitly
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 2}
    hyperparams: *hac_earlier_defaults
    protocol: {max_steps: 1000000, converged_success: 0.95}
  sac_her_pointmaze_medium_n1:
    algo: sac_her
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 1}
    protocol: {max_steps: 1000000}
  sac_her_pointmaze_medium_n2:
    algo: sac_her
    env: sb3_hrlmg/PointMaze_Medium-v3
    env_kwargs: {n_goals: 2}
    protocol: {max_steps: 1000000}
  hrlmg_antmaze_umaze_n1:
    algo: hrlmg
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1}
    hyperparams: {max_updates_per_step: 0.1, terminate_on_fall: true, primitive_action_scale: 0.5, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 3000000, converged_success: 0.95}
  # the first lever of the 1-goal cell's diagnosis (its bottom level reaches 12% of subgoals 0.5-2 away): a
  # bottom level with 50 actions per subgoal instead of 27. The Gymnasium ant acts every 0.05 s (5 frames
  # of 0.01 s), the package's HAC ant every 0.3 s, so H = 27 gives it 1.35 s per subgoal against the
  # reacher's 6.9 s (23 x 0.3); 50 gives 2.5 s. The top level has no limit of its own (the episode's).
  hrlmg_antmaze_umaze_n1_h50:
    algo: hrlmg
    label: HRL-MG, 50 actions per subgoal
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1}
    hyperparams: {max_updates_per_step: 0.1, terminate_on_fall: true, primitive_action_scale: 0.5, deterministic_action_scale: 0.6, n_actors: 1, horizon: 50}
    protocol: {max_steps: 3000000, converged_success: 0.95}
  # the second lever of that diagnosis: subgoals without the torso's speeds, (x, y, z) tested within
  # (0.45, 0.45, 0.2), so a subgoal counts as reached at any speed: the bottom level need not stop, or
  # run at a proposed speed, where it arrives; H as the baseline's
  hrlmg_antmaze_umaze_n1_nospeed:
    algo: hrlmg
    label: HRL-MG, subgoals without speeds
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, subgoal_speeds: false}
    hyperparams: {max_updates_per_step: 0.1, terminate_on_fall: true, primitive_action_scale: 0.5, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 3000000, converged_success: 0.95}
  # the third lever: the ant acting every 0.15 s (15 frames of 0.01 s, the maze ant's own frame_skip passed
  # through) instead of 0.05 s, nearer the package's HAC ant's 0.3 s, with the maze's 35 s per goal kept
  # (234 actions per goal, so H = 16 = 2.4 s per subgoal). The budget is the baseline's 3M maze steps of
  # 5 frames: 1M actions of 15. Held three times as long, uniformly random torques fall over in 90% of
  # 234-action episodes at half the range, 22% at 0.4, 6% at 0.3 (`python benchmarks/ant_falls.py --steps 234
  # --env-kwargs '{"frame_skip": 15, "max_steps_per_goal": 234}' --only-antmaze --scales 0.5 0.4 0.3`,
  # benchmarks/results/ant_falls_frame_skip15.json); the baseline's half range at 5 frames: 20% of 500-step
  # episodes (benchmarks/results/ant_falls.json), hence primitive_action_scale 0.4, the same falls under
  # exploration. The update cap per action is three times the baseline's (0.3), the same per simulated second.
  hrlmg_antmaze_umaze_n1_fs15:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s (1M actions = 3M maze steps)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234}
    hyperparams: {max_updates_per_step: 0.3, terminate_on_fall: true, primitive_action_scale: 0.4, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the 15-frame ant with the second lever: subgoals (x, y, z) without the torso's speeds, tested within
  # (0.45, 0.45, 0.2); of the 15-frame cell's final model's 25 failed episodes 16 ran out of time, and its
  # bottom level reaches 41% of subgoals 0.5-2 away: a subgoal reached at any speed is an easier task for it
  hrlmg_antmaze_umaze_n1_fs15_nospeed:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s, subgoals without speeds
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234, subgoal_speeds: false}
    hyperparams: {max_updates_per_step: 0.3, terminate_on_fall: true, primitive_action_scale: 0.4, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the next lever on the 15-frame ant (its bottom level reaches 24-41% of subgoals 0.5-2 away, 55% given 32
  # actions or more): the levels learn with TD3 (twin critics, delayed and smoothed targets) instead of DDPG
  hrlmg_antmaze_umaze_n1_fs15_td3:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s, levels learning with TD3
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234}
    hyperparams: {max_updates_per_step: 0.3, terminate_on_fall: true, primitive_action_scale: 0.4, deterministic_action_scale: 0.6, n_actors: 1, level_algorithm: td3}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the lever after TD3 (rejected, G5): wider networks for the levels than HAC's 3 x 64, the width SB3's
  # MuJoCo settings use; the bottom level of the 15-frame cells reaches 24-41% of subgoals 0.5-2 away
  hrlmg_antmaze_umaze_n1_fs15_wide:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s, levels of 2 x 256 units
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234}
    hyperparams: {max_updates_per_step: 0.3, terminate_on_fall: true, primitive_action_scale: 0.4, deterministic_action_scale: 0.6, n_actors: 1, net_arch: [256, 256]}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the lever after the widths: torques that rarely fell the ant. The package's HAC ant (gear 16, 0.3 s per
  # action) never falls under random torques, on which its bottom level learns (68% of subgoals 0.5-2 away);
  # the Gymnasium ant (gear 150) at 0.4 of its range falls in 22% of random 234-action episodes at 15
  # frames, at 0.3 in 6% (benchmarks/results/ant_falls_frame_skip15.json): 0.25 is still 2.3 times the
  # HAC ant's torque
  hrlmg_antmaze_umaze_n1_fs15_t25:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s, torques 0.25
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234}
    hyperparams: {max_updates_per_step: 0.3, terminate_on_fall: true, primitive_action_scale: 0.25, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the lever after the torques: more updates per action. The 15-frame cells made 0.24 per level and action
  # (23 per training episode of about 97 actions, HAC's 40 per episode cut by the cap of 0.3 per action);
  # the reacher makes 80 per episode. Here 80 per episode, at most 0.6 per action
  hrlmg_antmaze_umaze_n1_fs15_u80:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s, 80 updates per episode, at most 0.6 per action
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234}
    hyperparams: {gradient_steps: 80, max_updates_per_step: 0.6, terminate_on_fall: true, primitive_action_scale: 0.4, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the 15-frame lever carried to the package's HAC ant's 0.3 s per action: 30 frames, the maze's 35 s per
  # goal kept (117 actions, so H = 11 = 3.3 s per subgoal), torques 0.3: random ones fall the ant in 20% of
  # 117-action episodes (0.4: 50%, 0.25: 6%; `python benchmarks/ant_falls.py --steps 117 --env-kwargs
  # '{"frame_skip": 30, "max_steps_per_goal": 117}' --only-antmaze --scales 0.4 0.3 0.25`,
  # benchmarks/results/ant_falls_frame_skip30.json), as the 15-frame cells' 0.4 did (22%). The same updates
  # per simulated second (0.6 per action) and the same 3M maze steps (0.5M actions)
  hrlmg_antmaze_umaze_n1_fs30:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.3 s (0.5M actions = 3M maze steps)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 30, max_steps_per_goal: 117}
    hyperparams: {max_updates_per_step: 0.6, terminate_on_fall: true, primitive_action_scale: 0.3, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 500000, converged_success: 0.95}
  # the 30-frame settings with 2 goals (234 actions per episode), and the 15-frame screen that was on par at
  # 0.3M actions (action_l2 0.1) at 30 frames to its budget
  hrlmg_antmaze_umaze_n2_fs30:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.3 s (0.5M actions = 3M maze steps)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 2, frame_skip: 30, max_steps_per_goal: 117}
    hyperparams: {max_updates_per_step: 0.6, terminate_on_fall: true, primitive_action_scale: 0.3, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 500000, converged_success: 0.95}
  hrlmg_antmaze_umaze_n1_fs30_l2w01:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.3 s, the bottom level's actions penalised (action_l2 0.1)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 30, max_steps_per_goal: 117}
    hyperparams: {max_updates_per_step: 0.6, terminate_on_fall: true, primitive_action_scale: 0.3, deterministic_action_scale: 0.6, n_actors: 1, action_l2: 0.1}
    protocol: {max_steps: 500000, converged_success: 0.95}
  # the 1-goal cell's best screen (action_l2 0.1: last 20 batches 0.68 against 0.55 / 0.59 without) with 2 goals
  hrlmg_antmaze_umaze_n2_fs30_l2w01:
    algo: hrlmg
    label: HRL-MG, 2 goals, the ant acting every 0.3 s, the bottom level's actions penalised (action_l2 0.1)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 2, frame_skip: 30, max_steps_per_goal: 117}
    hyperparams: {max_updates_per_step: 0.6, terminate_on_fall: true, primitive_action_scale: 0.3, deterministic_action_scale: 0.6, n_actors: 1, action_l2: 0.1}
    protocol: {max_steps: 500000, converged_success: 0.95}
  # the lever of the subgoals' speed test on the kept 30-frame cell: speeds within 0.8 (HAC's four rooms)
  # instead of 0.5 (HAC's reacher), so a subgoal reached at about the proposed speed counts
  hrlmg_antmaze_umaze_n1_fs30_l2w01_v08:
    algo: hrlmg
    label: HRL-MG, 30 frames, action_l2 0.1, subgoal speeds tested within 0.8
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 30, max_steps_per_goal: 117, subgoal_speed_threshold: 0.8}
    hyperparams: {max_updates_per_step: 0.6, terminate_on_fall: true, primitive_action_scale: 0.3, deterministic_action_scale: 0.6, n_actors: 1, action_l2: 0.1}
    protocol: {max_steps: 500000, converged_success: 0.95}
  # the kept 30-frame cell with the actuator settings where HAC's defaults differ from HRL-MG's (HAC's 0.80 against
  # 0.60 on this ant with 1 goal, where the selector has no choice): no target networks, a subgoal penalised only
  # when the level below used all its actions, no null-subgoal redraws, HAC's replay mix (a transition with its own
  # goal and two hindsight goals, a penalty once). Ran at 042e5be: 0.55 +- 0.05 at the final batch (2 seeds), no gain
  hrlmg_antmaze_umaze_n1_fs30_l2w01_hacact:
    algo: hrlmg
    label: HRL-MG, 30 frames, action_l2 0.1, HAC's actuator settings
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 30, max_steps_per_goal: 117}
    hyperparams: {max_updates_per_step: 0.6, terminate_on_fall: true, primitive_action_scale: 0.3, deterministic_action_scale: 0.6, n_actors: 1, action_l2: 0.1, tau: 1.0, subgoal_penalty_rule: exhausted, null_subgoal_redraws: 0, her_ratio: 0.6667, goal_selection_strategy: hac, penalty_replay_weight: 0.3333}
    protocol: {max_steps: 500000, converged_success: 0.95}
  # HAC on the same 30-frame ant, with the HRL-MG cell's torques, fall handling and updates (no action penalty)
  hac_antmaze_umaze_n1_fs30:
    algo: hac
    label: HAC, the ant acting every 0.3 s (0.5M actions = 3M maze steps)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 30, max_steps_per_goal: 117}
    hyperparams: {max_updates_per_step: 0.6, terminate_on_fall: true, primitive_action_scale: 0.3, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 500000, converged_success: 0.95}
  # the lever of the final models' torques: deterministic actions at the trained torques fall the ant in 70% of
  # 50 test episodes (0.6 of them: 18%; reproduce/robotics/antmaze_fs15_final_model_falls_stronger.json), a
  # bang-bang actor. The bottom level's actor loss with the mean squared action, weight 1 (OpenAI's HER DDPG)
  hrlmg_antmaze_umaze_n1_fs15_l2:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s, the bottom level's actions penalised (action_l2 1)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234}
    hyperparams: {max_updates_per_step: 0.3, terminate_on_fall: true, primitive_action_scale: 0.4, deterministic_action_scale: 0.6, n_actors: 1, action_l2: 1.0}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the same with a tenth of the weight: at 1 the screen's ant neither fell nor walked (no falls, stalls 26%,
  # its bottom level 15% at 0.41M actions, reproduce/robotics/antmaze_fs15_l2_batch19_falls.json)
  hrlmg_antmaze_umaze_n1_fs15_l2w01:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s, the bottom level's actions penalised (action_l2 0.1)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234}
    hyperparams: {max_updates_per_step: 0.3, terminate_on_fall: true, primitive_action_scale: 0.4, deterministic_action_scale: 0.6, n_actors: 1, action_l2: 0.1}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  # the same with 2 goals (468 actions per episode) and stock SB3 on the same ant (SAC + HER, its own torques)
  hrlmg_antmaze_umaze_n2_fs15:
    algo: hrlmg
    label: HRL-MG, the ant acting every 0.15 s (1M actions = 3M maze steps)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 2, frame_skip: 15, max_steps_per_goal: 234}
    hyperparams: {max_updates_per_step: 0.3, terminate_on_fall: true, primitive_action_scale: 0.4, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 1000000, converged_success: 0.95}
  sac_her_antmaze_umaze_n1_fs15:
    algo: sac_her
    label: SAC + HER, the ant acting every 0.15 s (1M actions = 3M maze steps)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 15, max_steps_per_goal: 234}
    protocol: {max_steps: 1000000}
  # stock SB3 on the 30-frame ant of hrlmg_antmaze_umaze_n1_fs30: the same actions, budget and test protocol,
  # SAC's own torques and no fall handling (what an SB3 user runs)
  sac_her_antmaze_umaze_n1_fs30:
    algo: sac_her
    label: SAC + HER, the ant acting every 0.3 s (0.5M actions = 3M maze steps)
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1, frame_skip: 30, max_steps_per_goal: 117}
    protocol: {max_steps: 500000}
  hrlmg_antmaze_umaze_n2:
    algo: hrlmg
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 2}
    hyperparams: {max_updates_per_step: 0.1, terminate_on_fall: true, primitive_action_scale: 0.5, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 3000000, converged_success: 0.95}
  hac_antmaze_umaze_n1:
    algo: hac
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1}
    hyperparams: {max_updates_per_step: 0.1, terminate_on_fall: true, primitive_action_scale: 0.5, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 3000000, converged_success: 0.95}
  hac_antmaze_umaze_n2:
    algo: hac
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 2}
    hyperparams: {max_updates_per_step: 0.1, terminate_on_fall: true, primitive_action_scale: 0.5, deterministic_action_scale: 0.6, n_actors: 1}
    protocol: {max_steps: 3000000, converged_success: 0.95}
  sac_her_antmaze_umaze_n1:
    algo: sac_her
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 1}
    protocol: {max_steps: 3000000}
  sac_her_antmaze_umaze_n2:
    algo: sac_her
    env: sb3_hrlmg/AntMaze_UMaze-v5
    env_kwargs: {n_goals: 2}
    protocol: {max_steps: 3000000}
