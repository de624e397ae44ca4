"""The pendulum: the load's geometry and equation of motion, its stepper and integration.

load (box, inertia, equation of motion), stepper (the fixed-step base), forcing (the
yaw stand-ins), integrate (PendulumStepper, simulate, resolve_forcing). Imports only
the walls and presets below it.
"""
