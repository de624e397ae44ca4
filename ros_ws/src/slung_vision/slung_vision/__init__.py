"""slung-load tunnel lab vision: swing angles from recorded tunnel video.

``tracking``, ``video``, ``render`` and ``drag`` are pure numpy/OpenCV code and never
import rclpy; ``nodes`` holds the ROS 2 wrapper and ``tools`` the offline tools.
"""
