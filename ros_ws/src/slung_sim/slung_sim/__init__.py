"""slung-load tunnel lab: physics, wall aerodynamics, divergence monitor, nodes and bags.

The sub-packages ``physics``, ``monitor`` and ``bag`` are pure numpy/scipy/rosbags code
and never import rclpy; ``nodes`` holds the thin ROS 2 wrappers around them and
``tools`` the offline command-line tools, which call the same functions.
"""
