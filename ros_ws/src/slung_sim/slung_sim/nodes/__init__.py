"""ROS 2 nodes: thin wrappers that convert messages to arrays, hold parameters and wire topics."""
