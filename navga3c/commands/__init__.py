"""The ``navga3c`` command line, one module per area; :mod:`navga3c.cli` puts them together.

- :mod:`~navga3c.commands.training`: ``train``, ``eval``;
- :mod:`~navga3c.commands.experiment`: ``experiment table1 | reward-check | generalization | fig4``, ``plot``;
- :mod:`~navga3c.commands.bench`: ``bench env | train | ray | ros``;
- :mod:`~navga3c.commands.maps`: ``maps generate``, ``show``;
- :mod:`~navga3c.commands.ros`: ``ros-sim``, ``ros-drive`` (ROS is imported only when one runs).

Commands sit above every layer (``train --ray`` reaches the cluster, ``eval --video`` the pictures), so
they live here rather than in the packages they call; each imports what it needs when it runs, so that
``navga3c --help`` stays quick and needs neither PyTorch, ROS nor Ray.
"""
