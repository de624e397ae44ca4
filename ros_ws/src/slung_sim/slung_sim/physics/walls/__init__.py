"""Wall models: how the tunnel's walls load the box.

models (``make_wall_model``, the WallModel base and its models), force_laws (their
arithmetic, shared with the compiled batch), potential_yaw (the yawed section's point
dipole and its images), section (the section's exact flow between the walls: boundary
integral and table). Imports nothing else of physics but arrays.
"""
