"""A ``ros2`` command for pip-only machines (ROS 2 Jazzy from PyPI wheels, no ros2cli).

It provides the verbs the quarter-car SIL documents -- ``run``, ``param get|set|list|dump``,
``topic list|info|echo|hz|pub`` and ``node list`` -- with ros2cli's syntax and output shape.
"""
