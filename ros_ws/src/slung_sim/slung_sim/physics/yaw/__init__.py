"""Yaw as a degree of freedom: the coupled roll-yaw model, its parameters, its stepper.

dynamics (YawConfig, CoupledModel, simulate_coupled), parameters (the flat ROS
parameters), stepper (the nodes' coupled stepper), airload_map (measured C_Y, C_N, C_D).
"""
