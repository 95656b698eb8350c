"""Evaluation: trained networks and scripted baselines driving episodes, measured as the paper reports them
(reward and distance per episode, collisions) and by the navigation metrics of :mod:`navga3c.envs.metrics`.

- :mod:`~navga3c.evaluation.policies`: what chooses a fleet's actions (a network, a scripted baseline);
- :mod:`~navga3c.evaluation.episodes`: the episode loop over fleets of any backend and the maps it drives;
- :mod:`~navga3c.evaluation.trajectories`: every pose of every episode, as CSV;
- :mod:`~navga3c.evaluation.pictures`: the paper's Fig. 4 as one picture per step, and videos of them;
- :mod:`~navga3c.evaluation.evaluate`: ``navga3c eval``'s entry points, :func:`evaluate` and :func:`evaluate_baseline`.
"""
