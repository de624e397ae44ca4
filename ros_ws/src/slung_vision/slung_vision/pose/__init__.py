"""The load's pose (swing, pitch, yaw) from video.

- :mod:`.kinematics`: the angles' convention, the box's rotation and centre from them
  and back;
- :mod:`.layout`: the markers on the box (ids, sizes, faces), from a YAML file.
"""
