"""``slung-stability``: ``cli`` (the command line, roll-yaw modes) and ``pitch`` (the
roll-pitch-yaw modes of ``--pitch free``)."""
