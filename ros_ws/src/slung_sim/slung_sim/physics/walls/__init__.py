"""Wall models: how the tunnel's walls load the box.

models (``make_wall_model``, the WallModel base and its models), force_laws (their
arithmetic, shared with the compiled batch), potential_yaw (the yawed section's point
dipole and its images), section (the section's exact flow between the walls: boundary
integral and table), closed (the 3-D box between side walls, floor and ceiling), spatial
(the contract of a wall model for the load in three dimensions), base (the WallModel
contract, codes and geometry). Imports nothing else of physics but arrays.
"""
