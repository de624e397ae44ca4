"""The live view's pure parts: message schemas from the installed packages, the topic
selection, and the Foxglove layout (the node is ``slung_sim.nodes.live_view_node``)."""
