"""Modal identification and margin trends: from runs below a divergence speed to where it is.

:mod:`identify` estimates each mode's frequency and damping of one run (matrix pencil,
refined by nonlinear least squares, with confidence intervals); :mod:`trend` fits the
estimates against speed and extrapolates the speed where the stability margin vanishes;
:mod:`sweep` runs the model at a list of speeds; :mod:`recorded` reads recorded runs.
Pure: no rclpy. Method and derivations: docs/physics.md, "Predicting divergence".
"""
