"""The ROS plumbing both packages share: one home, used by every node and CLI.

- ``qos``: the QoS profiles and topic names, chosen once, with the measured reasons;
- ``parameters``: parameter declaration with unit, range and ``read_only``, validation
  with a reason on rejection, and the refusal of any name or type a node cannot take;
- ``ros_arguments``: the ``-p`` and ``--params-file`` values of a command line, read as
  rcl reads them (no rclpy);
- ``conversions``: messages to and from the pure types;
- ``runner``: a node's ``main``: spin, stop on signals between callbacks, tear down;
- ``cli``: the one runner of the offline tools (one error line, exit status 2; no rclpy);
- ``processes``: the executable lookup of ``ros2 run``, the one process stop, and a
  child that dies with its parent (no rclpy);
- ``domains``: a private ROS_DOMAIN_ID leased from one pool of lock files (no rclpy);
- ``launch``: every node's console script, signals handled before the node's module is
  imported (no rclpy).

The pure packages (``physics``, ``monitor``, ``bag``, the vision package's tracking)
never import from here; the offline tools import only ``cli`` and ``processes``, which
import no rclpy.
The ROS-free parameter-file reader stays in ``slung_sim.parameter_files``.
"""
