"""Pure physics of the slung load: pendulum, wall aerodynamics, forcing, integration, analysis, presets.

Nothing here imports rclpy.
"""
