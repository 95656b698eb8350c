"""Scale-out on Ray (docs/cluster.md): one training run whose agents (the simulators, paper Fig. 2) are Ray
actors on a cluster's nodes while the predictors, trainers and the network stay in the driver, and sweeps
of independent runs across the cluster.

Only ``--ray`` imports this package (and Ray); without it nothing here is loaded.
"""
