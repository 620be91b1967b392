# The paper's Fig. 5: success against training batches on the Ant reacher with 2 goals.
description: >-
  Fig. 5: HRL-MG, HAC and DDPG + HER on AntMultiGoal-v0 with 2 goals, 3 seeds each; 20 batches of 100
  training episodes (2,000 episodes at 1,000 steps), 50 deterministic test episodes after each batch.
  The algorithms' defaults for the environment (sb3_hrlmg.defaults: learning starts after 25k steps);
  DDPG + HER with the same 25k.
defaults:
  env: AntMultiGoal-v0
  env_kwargs: {n_goals: 2}
  seeds: [0, 1, 2]
  protocol: {batch_episodes: 100, test_episodes: 50, max_batches: 20}
groups:
  hrlmg:
    algo: hrlmg
    label: HRL-MG
    # the three runs of the Ant's final defaults were made with the learning-curve command before this
    # grid ran, then adopted (their settings checked against the cells'): each cell folder holds its run
    # and adopted_seed<seed>.json naming the source, so they are finished cells of this grid
    paper: {success_rate: 0.95, text: "> 80% by batch 10, about 95% by batch 20"}
  hrlmg_async:
    algo: hrlmg
    label: HRL-MG, asynchronous (1 actor, lag up to 2 phases)
    # beyond the paper: the same defaults, collected by one actor process while this one trains
    # (sb3_hrlmg.hierarchy.asynchronous); the same updates per step, weights at most 2 phases old.
    # Its seeds ran (a904223, 5455d00) when the lag bound was the queue's room, which is
    # today's max_actor_lag=2
    hyperparams: {n_actors: 1, max_actor_lag: 2}
    seeds: [0, 1]
    paper: {success_rate: 0.95, text: "> 80% by batch 10, about 95% by batch 20"}
  hrlmg_async_lag1:
    algo: hrlmg
    label: HRL-MG, asynchronous (1 actor, lag of 1 phase)
    # the default bound: an episode is collected with the weights of every phase but the
    # previous episode's (which the learner trains on while it is collected)
    hyperparams: {n_actors: 1, max_actor_lag: 1}
    seeds: [0, 1]
    paper: {success_rate: 0.95, text: "> 80% by batch 10, about 95% by batch 20"}
  hrlmg_3levels:
    algo: hrlmg
    label: HRL-MG, 3 actuator levels
    # beyond the paper: a middle goal level between the upper and the bottom one, H = 8 per level
    # (HAC's rule for 500 steps per goal), with every other setting the Ant's 2-level defaults
    hyperparams: {actuator_levels: 3}
    seeds: [0, 1]
    paper: {success_rate: 0.95, text: "> 80% by batch 10, about 95% by batch 20 (2 levels)"}
  hrlmg_3levels_h10:
    algo: hrlmg
    label: HRL-MG, 3 actuator levels, H = 10
    # beyond the paper: the lever the 3-level cell's diagnosis named (its bottom level learned H = 8
    # hops slowly); HAC's 3-level ant used H = 10
    hyperparams: {actuator_levels: 3, horizon: 10}
    seeds: [0, 1]
    paper: {success_rate: 0.95, text: "> 80% by batch 10, about 95% by batch 20 (2 levels)"}
  hrlmg_3levels_h10_async:
    algo: hrlmg
    label: HRL-MG, 3 actuator levels, H = 10, one actor
    # the 3-level H = 10 cell in the asynchronous mode (one actor, lag of one phase), whose 2-level
    # curve matched the synchronous one (hrlmg_async_lag1) at about half the wall-clock: a screen of
    # the first batches that a session can afford (--max-batches)
    hyperparams: {actuator_levels: 3, horizon: 10, n_actors: 1}
    seeds: [0, 1]
    paper: {success_rate: 0.95, text: "> 80% by batch 10, about 95% by batch 20 (2 levels)"}
  hrlmg_3levels_mh5_async:
    algo: hrlmg
    label: HRL-MG, 3 actuator levels, bottom H = 23, middle H = 5, one actor
    # the lever the H = 8 and H = 10 cells' diagnosis named (at batch 4 the H = 10 bottom level reached
    # 3% of subgoals 0.5-2 away within its 10 steps, and the cells stayed at 0 where 2 levels had
    # 0.38-0.78): the bottom level keeps the 2-level horizon (23), the middle level makes 5 hops of it
    hyperparams: {actuator_levels: 3, horizon: 23, middle_horizon: 5, n_actors: 1}
    seeds: [0, 1]
    paper: {success_rate: 0.95, text: "> 80% by batch 10, about 95% by batch 20 (2 levels)"}
  hac:
    algo: hac
    label: HAC
    # HAC's defaults: the published code's rules (docs/hac_audit.md; 1 goal at 1M steps, the hac_published
    # experiment), with its pre-training and memory per goal
    paper: {success_rate: 0.65, text: "60-70%, first successes in batch 4"}
  hac_package_defaults:
    algo: hac
    label: HAC, the package's earlier defaults
    # HAC's defaults before 24 December 2026 (target networks, every missed test penalised, 80% "future"
    # relabelling, 500k transitions per level, no top-level limit in training), given explicitly
    hyperparams: {tau: 0.05, subgoal_penalty_rule: missed, her_ratio: 0.8, goal_selection_strategy: future, penalty_replay_weight: 1.0, buffer_size: 500000, top_buffer_size: 500000, limit_top_level_in_training: false}
    paper: {success_rate: 0.65, text: "60-70%, first successes in batch 4"}
  ddpg_her:
    algo: ddpg_her
    label: DDPG + HER
    hyperparams: {learning_starts: 25000}
    paper: {success_rate: 0.0, text: "0%"}
