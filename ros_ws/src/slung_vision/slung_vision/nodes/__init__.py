"""ROS 2 nodes of slung_vision."""
