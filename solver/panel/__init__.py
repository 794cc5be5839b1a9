"""The unsteady 3D panel method, one module per thing it computes.

``geometry`` (NACA 00xx wing meshes), ``kinematics`` (pitch schedules), ``kernels``
(source/doublet panel influence and Biot-Savart), ``wake`` (shed lattice, roll-up,
lumping), ``io`` (VTK output), and the solver itself. The public face is :mod:`solver.bem`.
"""
