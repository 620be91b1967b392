"""The experiments of ``python -m sb3_hrlmg.reproduce``, one ``<name>.yml`` grid per experiment.

Shipped as package data (``setup.cfg``'s ``package_data``), read by :func:`sb3_hrlmg.reproduce.load_experiment`.
The layout of a file is documented in :mod:`sb3_hrlmg.reproduce`.
"""
