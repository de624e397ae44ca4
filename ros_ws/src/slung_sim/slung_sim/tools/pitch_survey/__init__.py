"""``slung-pitch-survey``: ``survey`` (one roll-pitch-yaw run per tunnel speed, reduced to
what the paper describes) and ``cli`` (the command line, its table and plot)."""
