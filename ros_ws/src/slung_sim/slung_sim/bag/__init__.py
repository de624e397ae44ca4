"""Pure bag helpers on rosbags: the project typestore, writer, readers to numpy, recovery.

No rclpy.

- ``typestore``: ``project_typestore()``, ROS 2 Jazzy plus slung_interfaces.
- ``writer``: ``BagWriter`` (mcap/sqlite3, zstd, splitting, periodic flush).
- ``reader``: ``BagReader``, ``read_topic_arrays``, ``list_topics``.
- ``recover``: ``recover_bag`` (``slung-bag-recover``) after a killed recorder.
- ``playback``: the player's schedule (rate, window, loop, filter, remap).
- ``upgrade``: bags recorded with an older message definition, read and played as today's.
- ``compare``: ``compare_traces`` and ``trace_from_bag`` (``slung-compare``).
"""
