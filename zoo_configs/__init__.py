"""The RL-Zoo configs of the package's algorithms, one ``<algo>.yml`` per algorithm.

This folder stays at the top of the repository (the design card's layout) and is installed as the
data subpackage ``sb3_hrlmg.zoo_configs`` (``package_dir`` in ``setup.cfg``), so that a model trained
from an installed wheel finds its config: see :func:`sb3_hrlmg.zoo.default_config`.
"""
