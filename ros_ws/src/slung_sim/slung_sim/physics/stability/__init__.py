"""Stability: equilibria, modes and onsets, their nonlinear check, and sweeps.

modes (equilibria, complex-step Jacobians, divergence and flutter onsets), check
(nonlinear runs along a mode), sweeps (stability and time-domain sweeps, serial or on
dask.distributed).
"""
