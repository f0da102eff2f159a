"""The solvers: how a trajectory of :mod:`gyrowave.physics.model` is integrated.

``fastmath`` (sin and cos in multiply-adds), ``expint`` (the fixed-step exponential
Runge-Kutta method), ``solve`` (one trajectory and its statistics, the status codes),
``batch`` (many trajectories, vmapped and compiled), ``resolution`` (the step policy: every
step limit, the automatic substeps and the step checks) and ``reference`` (the independent
SciPy solve). Importing the package loads none of them.
"""
