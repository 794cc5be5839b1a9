"""Physics of the self-propelled pitching wing: scaling laws, panel method, linear theory.

Pure numerics (numpy, scipy, numba); never imports gymnasium, torch or swimenv.
"""

# before any kernel is decorated: numba needs a writable cache folder (see numba_cache)
from solver import numba_cache as _numba_cache  # noqa: E402, F401
