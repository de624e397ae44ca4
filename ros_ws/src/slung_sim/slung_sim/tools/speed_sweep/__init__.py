"""``slung-speed-sweep``: ``cli`` (the divergence speed predicted from runs below it) and
``graph`` (``--graph``: each speed's run through the ROS graph)."""
