"""The simulator's loop, apart from ROS: run states, the held force, loop health.

Pure (no rclpy): ``health`` says whether a real-time loop kept its rate and answered
the state the load is in (force age, tick rate, overruns), ``latency`` corrects a held
force for the state it was computed from and measures what a fixed latency does to a
run offline, ``ticker`` is the thread that ticks the real-time loop. The simulator
node (``slung_sim.nodes.simulator_node``) and its loops (``slung_sim.nodes.
simulator_loops``) call these; the benchmarks and tests do too.
"""
