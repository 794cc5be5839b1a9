"""The 3D scaling laws and what stands on them, no time stepping.

``scaling`` (the laws C_T, C_P, Theodorsen, gamma, and their numba twins),
``coefficients`` (the published and fitted coefficient sets, stored as JSON),
``theory`` (Garrick's linear theory) and ``cruise`` (the cruise gait and speed the laws
predict). The public face of the laws is :mod:`solver.laws.scaling`."""
