"""The unsteady 3D panel method, one module per thing it computes.

``geometry`` (NACA 00xx wing meshes), ``quads`` (panel normal, area, centroid),
``kinematics`` (pitch schedules, BDF2 time derivative), ``kernels`` (source/doublet
influence and potentials), ``velocity`` (panel and vortex-segment velocities), ``wake``
(shed lattice, roll-up, lumping), ``body`` (factored body system, Kutta operator, Woodbury),
``steady`` (steady wing), ``numerics`` (the ``Numerics`` dataclass), ``state`` (the public
``SwimmerState`` view), ``stepper`` (``Swimmer``: one time step), ``cycles`` (run_cycle,
run_to_cruise, cycle statistics) and ``io`` (VTK output as a step callback). The public
face is :mod:`solver.bem`.
"""
