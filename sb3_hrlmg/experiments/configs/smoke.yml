# A tiny grid for the tests and for checking an installation: two cells of a few seconds each.
description: >-
  Smoke test: HRL-MG on PointMultiGoal-v0 with 30-step episodes, one seed, two groups (learned and
  nearest-first selector); 2 batches of 2 training episodes, 2 test episodes each.
defaults:
  algo: hrlmg
  env: PointMultiGoal-v0
  env_kwargs: {n_goals: 2, max_episode_steps: 30}
  hyperparams: {learning_starts: 0, gradient_steps: 1, batch_size: 32, buffer_size: 10000}
  seeds: [0]
  protocol: {batch_episodes: 2, test_episodes: 2, max_batches: 2}
groups:
  point_n2:
    label: HRL-MG
    paper: {text: "(not in the paper)"}
  point_n2_nearest:
    label: HRL-MG, nearest selector
    hyperparams: {selector: nearest}
