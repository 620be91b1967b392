# Issue 35's screen: three actuator levels on the perfect maze (Maze2DMultiGoal-v0's default layout),
# against two levels (fig4.yml's hrlmg_m5 / hrlmg_m10 settings, trained here at the same code) at the same
# budgets and protocol. The first cells of this grid and all of fig4's ran before the updates of episodes
# that end together were shared out (CHANGELOG, Fixed: max_updates_per_step); they are at commit 9182990.
#
# Why: at m = 10 the shortest two-goal tour is 192 steps, about 9 subgoal hops of the 2-level horizon
# H = 22, and the 2-level bottom level calls only a third of the cells within H reachable (the results
# page, "The perfect maze"). A middle level splits the upper level's hop into hops the bottom level can
# learn: with the default horizon rule (sb3_hrlmg.hierarchy.settings: the smallest H with H ** levels at
# least the per-goal step limit) H = 7 at m = 5 and 8 at m = 10, so one upper subgoal spans up to H ** 2
# = 49 / 64 primitive steps. Every other setting is the maze's 2-level default (sb3_hrlmg/defaults.py);
# each level's updates are capped at 0.1 per primitive step as in fig4 (3 levels: up to 0.3 per step).
description: >-
  Three actuator levels on the perfect maze: HRL-MG with actuator_levels 3 on Maze2DMultiGoal-v0 with 2
  goals at m = 5 and 10, fig4's budgets (500,000 steps per 49 free cells) and protocol, beside 2-level
  cells of fig4's settings.
defaults:
  env: Maze2DMultiGoal-v0
  seeds: [0, 1, 2, 3]
  protocol: {batch_episodes: 100, test_episodes: 20, max_batches: 100000}
groups:
  hrlmg_3levels_m5:
    algo: hrlmg
    label: HRL-MG, 3 actuator levels
    env_kwargs: {m: 5, n_goals: 2}
    n_envs: 8
    hyperparams: {actuator_levels: 3, max_updates_per_step: 0.1}
    protocol: {max_steps: 2030612, converged_success: 0.95}
    paper: {success_rate: 1.0, text: "100%"}
  hrlmg_3levels_m10:
    algo: hrlmg
    label: HRL-MG, 3 actuator levels
    env_kwargs: {m: 10, n_goals: 2}
    n_envs: 8
    hyperparams: {actuator_levels: 3, max_updates_per_step: 0.1}
    protocol: {max_steps: 4581632, converged_success: 0.95}
    paper: {success_rate: 0.9, text: "about 90%"}
  hrlmg_2levels_m5:
    algo: hrlmg
    label: HRL-MG, 2 actuator levels (fig4's cell)
    env_kwargs: {m: 5, n_goals: 2}
    n_envs: 8
    hyperparams: {max_updates_per_step: 0.1}
    protocol: {max_steps: 2030612, converged_success: 0.95}
    paper: {success_rate: 1.0, text: "100%"}
  hrlmg_2levels_m10:
    algo: hrlmg
    label: HRL-MG, 2 actuator levels (fig4's cell)
    env_kwargs: {m: 10, n_goals: 2}
    n_envs: 8
    hyperparams: {max_updates_per_step: 0.1}
    protocol: {max_steps: 4581632, converged_success: 0.95}
    paper: {success_rate: 0.9, text: "about 90%"}
  # the next lever of the 3-level m = 10 cells (0.35 +- 0.05 at fig4's budget, still rising over its last
  # quarter): twice the budget, the issue's "second row at the budget they need"
  hrlmg_3levels_m10_2x:
    algo: hrlmg
    label: HRL-MG, 3 actuator levels, twice fig4's budget
    env_kwargs: {m: 10, n_goals: 2}
    n_envs: 8
    hyperparams: {actuator_levels: 3, max_updates_per_step: 0.1}
    protocol: {max_steps: 9163264, converged_success: 0.95}
    paper: {success_rate: 0.9, text: "about 90%"}
  # a cheaper lever than twice the steps: the 1x cells trained 0.042 updates per level per primitive
  # step (HAC's 40 per episode of up to about 1,000 steps, under the 0.1 cap), and twice the budget
  # doubled both steps and updates; this doubles only the updates (80 per episode, still under the cap)
  hrlmg_3levels_m10_g80:
    algo: hrlmg
    label: HRL-MG, 3 actuator levels, 80 updates per episode
    env_kwargs: {m: 10, n_goals: 2}
    n_envs: 8
    hyperparams: {actuator_levels: 3, max_updates_per_step: 0.1, gradient_steps: 80}
    protocol: {max_steps: 4581632, converged_success: 0.95}
    paper: {success_rate: 0.9, text: "about 90%"}
  # the asynchronous mode on the maze (one actor process collecting while this process trains, each episode
  # collected with the weights of every phase but the previous one's): the maze learner's speed lever,
  # checked against the 2-level m = 5 curve of the same settings (hrlmg_2levels_m5)
  hrlmg_2levels_m5_async:
    algo: hrlmg
    label: HRL-MG, 2 actuator levels, one actor
    env_kwargs: {m: 5, n_goals: 2}
    n_envs: 8
    hyperparams: {max_updates_per_step: 0.1, n_actors: 1}
    protocol: {max_steps: 2030612, converged_success: 0.95}
    paper: {success_rate: 1.0, text: "100%"}
