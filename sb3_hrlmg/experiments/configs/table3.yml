# The paper's Table 3: HRL-MG with more goals, on the Ant reacher and the Ant four rooms.
#
# Every group is trained from scratch in the paper's protocol (20 batches of 100 training episodes);
# 20 deterministic test episodes per batch (50 at 10 goals would cost half the training's steps again).
# The `_nearest` / `_listed` groups replace the learned selector by a fixed rule (what the learned
# selector adds when the order matters); the `_from_n2` groups start from the actuator of the same
# seed's 2-goal model (actuator transfer, beyond the paper), with a fresh selector, for 5 batches (a
# quarter of the from-scratch protocol; 5 batches of the 10-goal reacher or the 8-goal four rooms fit one
# session of the 2-core machine, 10 did not, and a stopped cell's checkpoint is not always kept between
# sessions); the `_as_built` groups
# test such a model without training it (protocol max_batches 0), under a fixed selector rule: what the
# 2-goal actuator brings to more goals by itself, at the cost of the test episodes only. The `_swap_`
# groups test a finished transfer cell's model (its actuator trained on the larger goal count) with its
# learned selector replaced by a fixed rule, untrained (max_batches 0): the same actuator under either
# selector, so the difference is the learned selector's alone. The `_learned_as_built` groups test the
# same finished model with its learned selector kept (transfer_selector), untrained: with the same seed
# they meet the same test episodes as the `_swap_` rows (the test environment is seeded with
# 10,000 + seed), so learned against rule is compared episode by episode.
# Seeds 1 and 2: ant_reacher_n2's cells are the runs of the Ant's final defaults (50 test episodes per
# batch), made outside the runner and adopted, with their final models for transfer.
# Four rooms: seeds 0 and 1. ant_fourrooms_n2's cells are the runs of today's four-rooms defaults (falls
# as failures in training, test torques 0.6, 50 test episodes per batch), adopted the same way, with
# their final models for transfer. An adopted cell's folder holds the run and adopted_seed<seed>.json
# naming its source (the runner checked the run's settings against the cell's before it copied it).
# Paper numbers: the text of the paper's section 5.4, which is all the paper gives of Table 3 in
# words (checked against the paper): reacher with 2, 5 and 10 goals all above 80%; four rooms around
# 60%, and 37% for its most goals (the text says 10 there, the table's setting is 8). The cells'
# per-goal-count values are not in the text, so each cell carries the bound or the level it states.
description: >-
  Table 3: HRL-MG on AntMultiGoal-v0 with 2, 5 and 10 goals and AntFourRoomsMultiGoal-v0 with 2, 5 and
  8 goals, 2 seeds each, 20 batches of 100 training episodes; heuristic-selector rows (nearest, listed)
  for 5 and 10 goals; actuator-transfer rows (5 batches) for 5 goals and more.
defaults:
  algo: hrlmg
  seeds: [1, 2]
  protocol: {batch_episodes: 100, test_episodes: 20, max_batches: 20}
groups:
  ant_reacher_n2:
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 2}
    protocol: {test_episodes: 50}
    paper: {success_rate: 0.8, text: "> 80%"}
  ant_reacher_n5:
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    paper: {success_rate: 0.8, text: "> 80%"}
  ant_reacher_n10:
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    paper: {success_rate: 0.8, text: "> 80%"}
  ant_fourrooms_n2:
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 2}
    seeds: [0, 1]
    # the runs of today's four-rooms defaults (test torques 0.6); the earlier runs at 0.8 are in git history
    protocol: {test_episodes: 50}
    paper: {success_rate: 0.6, text: "about 60%"}
  ant_fourrooms_n5:
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 5}
    seeds: [0, 1]
    paper: {success_rate: 0.6, text: "about 60%"}
  ant_fourrooms_n8:
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 8}
    seeds: [0, 1]
    paper: {success_rate: 0.37, text: "37% (the hardest cell)"}
  ant_reacher_n5_nearest:
    label: HRL-MG, nearest selector
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    hyperparams: {selector: nearest}
  ant_reacher_n5_listed:
    label: HRL-MG, listed order
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    hyperparams: {selector: listed}
  ant_reacher_n10_nearest:
    label: HRL-MG, nearest selector
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    hyperparams: {selector: nearest}
  ant_reacher_n10_listed:
    label: HRL-MG, listed order
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    hyperparams: {selector: listed}
  ant_reacher_n5_from_n2:
    label: HRL-MG, actuator from 2 goals
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    actuator_from: ant_reacher_n2
    protocol: {max_batches: 5}
    paper: {success_rate: 0.8, text: "> 80% (from scratch)"}
  ant_reacher_n10_from_n2:
    label: HRL-MG, actuator from 2 goals
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    actuator_from: ant_reacher_n2
    protocol: {max_batches: 5}
    paper: {success_rate: 0.8, text: "> 80% (from scratch)"}
  ant_fourrooms_n5_from_n2:
    label: HRL-MG, actuator from 2 goals
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 5}
    seeds: [0, 1]
    actuator_from: ant_fourrooms_n2
    protocol: {max_batches: 5}
    paper: {success_rate: 0.6, text: "about 60% (from scratch)"}
  ant_fourrooms_n8_from_n2:
    label: HRL-MG, actuator from 2 goals
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 8}
    seeds: [0, 1]
    actuator_from: ant_fourrooms_n2
    protocol: {max_batches: 5}
    paper: {success_rate: 0.37, text: "37% (from scratch)"}
  ant_reacher_n5_from_n2_nearest_as_built:
    label: HRL-MG, actuator from 2 goals, nearest selector, not trained
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    hyperparams: {selector: nearest}
    actuator_from: ant_reacher_n2
    protocol: {max_batches: 0}
  ant_reacher_n5_from_n2_listed_as_built:
    label: HRL-MG, actuator from 2 goals, listed order, not trained
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    hyperparams: {selector: listed}
    actuator_from: ant_reacher_n2
    protocol: {max_batches: 0}
  ant_reacher_n10_from_n2_nearest_as_built:
    label: HRL-MG, actuator from 2 goals, nearest selector, not trained
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    hyperparams: {selector: nearest}
    actuator_from: ant_reacher_n2
    protocol: {max_batches: 0}
  ant_reacher_n10_from_n2_listed_as_built:
    label: HRL-MG, actuator from 2 goals, listed order, not trained
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    hyperparams: {selector: listed}
    actuator_from: ant_reacher_n2
    protocol: {max_batches: 0}
  ant_fourrooms_n5_from_n2_nearest_as_built:
    label: HRL-MG, actuator from 2 goals, nearest selector, not trained
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 5}
    seeds: [0, 1]
    hyperparams: {selector: nearest}
    actuator_from: ant_fourrooms_n2
    protocol: {max_batches: 0}
  ant_fourrooms_n8_from_n2_nearest_as_built:
    label: HRL-MG, actuator from 2 goals, nearest selector, not trained
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 8}
    seeds: [0, 1]
    hyperparams: {selector: nearest}
    actuator_from: ant_fourrooms_n2
    protocol: {max_batches: 0}
  ant_reacher_n5_from_n2_swap_nearest:
    label: HRL-MG, the 5-goal transfer cell's model, its learned selector swapped for the nearest-first rule, not trained
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    hyperparams: {selector: nearest}
    actuator_from: ant_reacher_n5_from_n2
    protocol: {max_batches: 0}
  ant_reacher_n5_from_n2_swap_listed:
    label: HRL-MG, the 5-goal transfer cell's model, its learned selector swapped for the listed order, not trained
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    hyperparams: {selector: listed}
    actuator_from: ant_reacher_n5_from_n2
    protocol: {max_batches: 0}
  ant_reacher_n10_from_n2_swap_nearest:
    label: HRL-MG, the 10-goal transfer cell's model, its learned selector swapped for the nearest-first rule, not trained
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    hyperparams: {selector: nearest}
    actuator_from: ant_reacher_n10_from_n2
    protocol: {max_batches: 0}
  ant_reacher_n10_from_n2_swap_listed:
    label: HRL-MG, the 10-goal transfer cell's model, its learned selector swapped for the listed order, not trained
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    hyperparams: {selector: listed}
    actuator_from: ant_reacher_n10_from_n2
    protocol: {max_batches: 0}
  ant_fourrooms_n5_from_n2_swap_nearest:
    label: HRL-MG, the 5-goal transfer cell's model, its learned selector swapped for the nearest-first rule, not trained
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 5}
    seeds: [0, 1]
    hyperparams: {selector: nearest}
    actuator_from: ant_fourrooms_n5_from_n2
    protocol: {max_batches: 0}
  ant_fourrooms_n8_from_n2_swap_nearest:
    label: HRL-MG, the 8-goal transfer cell's model, its learned selector swapped for the nearest-first rule, not trained
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 8}
    seeds: [0, 1]
    hyperparams: {selector: nearest}
    actuator_from: ant_fourrooms_n8_from_n2
    protocol: {max_batches: 0}
  ant_reacher_n5_from_n2_learned_as_built:
    label: HRL-MG, the 5-goal transfer cell's model with its learned selector, not trained (pairs with the swap rows)
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 5}
    hyperparams: {transfer_selector: true}
    actuator_from: ant_reacher_n5_from_n2
    protocol: {max_batches: 0}
  ant_reacher_n10_from_n2_learned_as_built:
    label: HRL-MG, the 10-goal transfer cell's model with its learned selector, not trained (pairs with the swap rows)
    env: AntMultiGoal-v0
    env_kwargs: {n_goals: 10}
    hyperparams: {transfer_selector: true}
    actuator_from: ant_reacher_n10_from_n2
    protocol: {max_batches: 0}
  ant_fourrooms_n5_from_n2_learned_as_built:
    label: HRL-MG, the 5-goal transfer cell's model with its learned selector, not trained (pairs with the swap rows)
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 5}
    seeds: [0, 1]
    hyperparams: {transfer_selector: true}
    actuator_from: ant_fourrooms_n5_from_n2
    protocol: {max_batches: 0}
  ant_fourrooms_n8_from_n2_learned_as_built:
    label: HRL-MG, the 8-goal transfer cell's model with its learned selector, not trained (pairs with the swap rows)
    env: AntFourRoomsMultiGoal-v0
    env_kwargs: {n_goals: 8}
    seeds: [0, 1]
    hyperparams: {transfer_selector: true}
    actuator_from: ant_fourrooms_n8_from_n2
    protocol: {max_batches: 0}
