"""The experiment runner behind ``python -m sb3_hrlmg.reproduce`` and ``python -m sb3_hrlmg.learning_curve``.

* :mod:`~sb3_hrlmg.experiments.spec`: the shared types (grid YAML -> groups and cells, the batch
  protocol's settings, a cell's result); it imports none of the modules below;
* :mod:`~sb3_hrlmg.experiments.protocol`: one cell's batches (train, evaluate, record a curve row);
* :mod:`~sb3_hrlmg.experiments.checkpoints`: a cell's checkpoint folder, final model and finished test;
* :mod:`~sb3_hrlmg.experiments.adoption`: taking a finished run made outside the runner as a cell;
* :mod:`~sb3_hrlmg.experiments.backends`: running the cells (Ray, a process pool, inline);
* :mod:`~sb3_hrlmg.experiments.tables`: the experiment's table and curves figure;
* :mod:`~sb3_hrlmg.experiments.estimate`: the ``--dry-run`` cost estimate, from ``speeds.yml``.

Package data: ``configs/<name>.yml`` (the paper's grids and a smoke grid) and ``speeds.yml`` (the
measured training speeds of the estimates).
"""
