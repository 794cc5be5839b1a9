"""The surrogate: cycle-averaged swimming on the scaling laws.

``model`` (``SurrogateModel``: one cycle at a time, batched, compiled), ``integrator`` (the
error-controlled ODE steps it runs) and ``wake_memory`` (the BEM-fitted memory of the
previous cycles). Import from the modules themselves: the package imports nothing, so a
module's numba cache dependencies (module objects) resolve while it loads."""
