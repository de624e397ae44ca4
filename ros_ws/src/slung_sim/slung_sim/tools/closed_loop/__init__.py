"""``slung-closed-loop``, the main job: ``run`` (the command line and the graph), ``case``
(the parameter file its nodes read), ``speed`` (the tunnel speed stepped live), ``watch``
(its graph's statuses) and ``summary`` (the report, its lines and its plot)."""
