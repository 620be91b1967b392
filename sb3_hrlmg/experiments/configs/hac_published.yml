# Issue 35, "HAC as published": HAC with one goal at 1M primitive steps, today's defaults against the closest
# faithful configuration of the published code (docs/hac_audit.md, the ranked differences 1, 2 and the
# pre-training length):
# * tau 1.0: the published code bootstraps from the current networks (no target networks); with tau 1.0
#   the target equals the online networks of the previous update.
# * subgoal_penalty_rule "exhausted": a tested subgoal is penalised only when the level below used all its
#   H actions and missed it (the published rule), not also when the end goal or the step limit ended the
#   attempt first.
# * learning_starts: the published "no updates in the first 25 (reacher) / 30 (four rooms) episodes",
#   12,500 / 21,000 primitive steps of one-goal episodes.
# * the "_replay" groups add HAC's replay mix and memory (the audit's items 11 and 27): every transition
#   with its own goal and two hindsight goals (the attempt's final achieved goal and one drawn from the whole
#   attempt: her_ratio 2/3, goal_selection_strategy "hac"), a penalty stored once (penalty_replay_weight
#   1/3), a top level that keeps about its last 500 episodes (12,500 / 15,000 transitions) and a bottom
#   level of 265k / 365k steps.
# * the "_full" groups add, to the "_replay" ones, the top level's H attempts in training (the audit's item 2):
#   a training episode ends once the top level has proposed H subgoals for its goal.
# Since 24 December 2026 HAC's defaults are the "_full" configuration (with the learning start and the memory per
# goal, sb3_hrlmg.defaults), so the defaults groups take the "_full" runs (adopt: their resolved settings are
# checked equal on every row); `--no-adopt` trains them instead.
# The critic stays bounded by target clipping (the published sigmoid saturated at Q = 0 on the point task,
# ablation C1 on the results page). Public anchors (hai-h-nguyen's PyTorch reproduction, 4 seeds, 2
# levels): about 0.9 on the reacher and 0.6 in four rooms at 1M steps.
description: >-
  HAC as published: HAC, 2 levels, 1 goal, 1M primitive steps on AntFourRoomsMultiGoal-v0 and
  AntMultiGoal-v0, the published code's rules added one group at a time (no target networks, the
  penalty rule and pre-training; the replay mix and memory; the top level's H in training = HAC's
  defaults); batches of 100 training episodes, 50 deterministic test episodes after each.
defaults:
  algo: hac
  env_kwargs: {n_goals: 1}
  seeds: [0, 1]
  protocol: {batch_episodes: 100, test_episodes: 50, max_batches: 100000, max_steps: 1000000}
groups:
  hac_fourrooms_n1:
    env: AntFourRoomsMultiGoal-v0
    label: HAC, its defaults (the "_full" runs)
    adopt: results/reproduce/hac_published/hac_fourrooms_n1_full_s{seed}
    paper: {success_rate: 0.6, text: "about 0.6 at 1M (public PyTorch reproduction)"}
  hac_fourrooms_n1_faithful:
    env: AntFourRoomsMultiGoal-v0
    label: HAC, faithful (tau 1, exhausted penalty, 30 pre-training episodes)
    hyperparams:
      tau: 1.0
      subgoal_penalty_rule: exhausted
      learning_starts: 21000
      her_ratio: 0.8
      goal_selection_strategy: future
      penalty_replay_weight: 1.0
      buffer_size: 500000
      top_buffer_size: 500000
      limit_top_level_in_training: false
    paper: {success_rate: 0.6, text: "about 0.6 at 1M (public PyTorch reproduction)"}
  hac_reacher_n1:
    env: AntMultiGoal-v0
    label: HAC, its defaults (the "_full" runs)
    adopt: results/reproduce/hac_published/hac_reacher_n1_full_s{seed}
    paper: {success_rate: 0.9, text: "about 0.9 at 1M (public PyTorch reproduction)"}
  hac_reacher_n1_faithful:
    env: AntMultiGoal-v0
    label: HAC, faithful (tau 1, exhausted penalty, 25 pre-training episodes)
    hyperparams:
      tau: 1.0
      subgoal_penalty_rule: exhausted
      learning_starts: 12500
      her_ratio: 0.8
      goal_selection_strategy: future
      penalty_replay_weight: 1.0
      buffer_size: 500000
      top_buffer_size: 500000
      limit_top_level_in_training: false
    paper: {success_rate: 0.9, text: "about 0.9 at 1M (public PyTorch reproduction)"}
  hac_fourrooms_n1_replay:
    env: AntFourRoomsMultiGoal-v0
    label: HAC, faithful with HAC's replay mix and memory
    hyperparams:
      tau: 1.0
      subgoal_penalty_rule: exhausted
      learning_starts: 21000
      her_ratio: 0.6667
      goal_selection_strategy: hac
      penalty_replay_weight: 0.3333
      buffer_size: 365000
      top_buffer_size: 15000
      limit_top_level_in_training: false
    paper: {success_rate: 0.6, text: "about 0.6 at 1M (public PyTorch reproduction)"}
  hac_reacher_n1_replay:
    env: AntMultiGoal-v0
    label: HAC, faithful with HAC's replay mix and memory
    hyperparams:
      tau: 1.0
      subgoal_penalty_rule: exhausted
      learning_starts: 12500
      her_ratio: 0.6667
      goal_selection_strategy: hac
      penalty_replay_weight: 0.3333
      buffer_size: 265000
      top_buffer_size: 12500
      limit_top_level_in_training: false
    paper: {success_rate: 0.9, text: "about 0.9 at 1M (public PyTorch reproduction)"}
  hac_fourrooms_n1_full:
    env: AntFourRoomsMultiGoal-v0
    label: HAC, faithful with HAC's replay mix, memory and the top level's H in training
    hyperparams:
      tau: 1.0
      subgoal_penalty_rule: exhausted
      learning_starts: 21000
      her_ratio: 0.6667
      goal_selection_strategy: hac
      penalty_replay_weight: 0.3333
      buffer_size: 365000
      top_buffer_size: 15000
      limit_top_level_in_training: true
    paper: {success_rate: 0.6, text: "about 0.6 at 1M (public PyTorch reproduction)"}
  hac_reacher_n1_full:
    env: AntMultiGoal-v0
    label: HAC, faithful with HAC's replay mix, memory and the top level's H in training
    hyperparams:
      tau: 1.0
      subgoal_penalty_rule: exhausted
      learning_starts: 12500
      her_ratio: 0.6667
      goal_selection_strategy: hac
      penalty_replay_weight: 0.3333
      buffer_size: 265000
      top_buffer_size: 12500
      limit_top_level_in_training: true
    paper: {success_rate: 0.9, text: "about 0.9 at 1M (public PyTorch reproduction)"}
