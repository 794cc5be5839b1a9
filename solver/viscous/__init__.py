"""The wing's integral boundary layer: the march (``boundary_layer``, scipy reference, and
``boundary_layer_nb``, its numba twin with ``pchip_nb``) and its closures (``transition``:
e^N envelope, ``lag_entrainment``: Green's turbulent closure). Imports nothing from panel/."""
