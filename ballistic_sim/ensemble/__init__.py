"""Ensembles of eruptions: seeds per run, a mergeable hazard accumulator, a Dask runner and sweeps.

``seeds`` (one root seed -> one seed per run index), ``hazard`` (integer counts per grid cell and
distance bin; merging is exact and order-free), ``runner`` (Dask: an embedded LocalCluster or an
existing scheduler), ``sweep`` (one parameter varied, the paper's Figs 5-9), ``cli`` (the
``ensemble`` and ``sweep`` subcommands, registered by ``ballistic_sim.cli``).
"""
