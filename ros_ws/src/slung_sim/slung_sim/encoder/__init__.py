"""Pure logic of the gimbal encoder as an angle source. No rclpy.

- ``lines``: one device line (``<time_us>,<counts>`` or a regular expression with named
  groups) to a raw sample, or the reason it is not one.
- ``geometry``: counts to angle (counts per revolution, sign, zero offset, counter wrap).
- ``timebase``: device time to host (ROS) time, a drift-aware lower-envelope fit.
- ``differentiator``: local-polynomial (Savitzky-Golay) rates with a stated delay.
- ``stream``: the whole chain with input validation and counters (the node's core).
- ``csv_log``: encoder logs (time and angle, or time and counts) read and written.
- ``serial_reader``: lines from a serial port on a thread, reconnecting (pyserial).
- ``emulator``: the lines a device would send for a known motion (tests, demos).

The node (``slung_sim.nodes.encoder_node``) and ``slung-compare`` call these; the
derivations and the stated delays are in docs/nodes.md.
"""
