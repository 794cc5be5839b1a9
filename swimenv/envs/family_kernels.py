"""The env's fused step for the non-sinusoidal gait families (compiled, numba).

The sine family's kernels (:mod:`swimenv.envs.kernels`) stay as they are; these run the
same action -> gait -> cycle -> observation, reward and info step for a family whose
action has 2 + n_shape components: the shape's actions map onto the family's action box
(carried in the packed family, :func:`solver.laws.gait_laws.family_pack`), the cycle is
:func:`solver.surrogate.gait_cycle.one_cycle_gait`, and the observation's columns after
the common ones get the clipped shape actions. Same arguments as the sine kernels
(:func:`swimenv.envs.kernels.fused_kernel`).
"""

from __future__ import annotations

import numba as nb
import numpy as np

import solver.laws.gait_laws
import solver.laws.scaling
import solver.nondim
import solver.surrogate.gait_cycle
import solver.surrogate.integrator
import solver.surrogate.model
import swimenv.envs.kernels
from solver.laws.gait_laws import H_ACTION
from solver.numba_cache import depend_on
from solver.surrogate.gait_cycle import one_cycle_gait
from swimenv.envs.kernels import (
    N_OBS,
    N_TASK_PARAMS,
    _finish_row,
    _finish_rows,
    _finite_actions,
    _gait,
)

__all__ = ["family_parallel", "family_serial"]

#: Where the shape's action box starts in a packed gait family.
_PACK_ACTION = H_ACTION


@nb.njit(cache=True, inline="always")
def _family_gaits(actions, kp, pack, n):
    """(n, 4 + 2 + 2): clipped actions g0, g1, the gait f, A*, the shape (s0, s1) and the
    clipped shape actions of every row of a family of action width ``pack[1]``."""
    width = int(pack[1])
    gaits = np.zeros((n, 8))
    for i in range(n):
        g0, g1, f, a = _gait(kp, actions[width * i], actions[width * i + 1])
        gaits[i, 0], gaits[i, 1], gaits[i, 2], gaits[i, 3] = g0, g1, f, a
        for j in range(width - 2):
            g = min(max(actions[width * i + 2 + j], -1.0), 1.0)
            lo, hi = pack[_PACK_ACTION + 2 * j], pack[_PACK_ACTION + 2 * j + 1]
            gaits[i, 4 + j] = lo + 0.5 * (g + 1.0) * (hi - lo)
            gaits[i, 6 + j] = g
    return gaits


@nb.njit(cache=True, inline="always")
def _shape_obs(gaits, pack, obs):
    """The observation's shape columns (after the N_OBS common ones), if it has them."""
    width = int(pack[1])
    if obs.shape[1] >= N_OBS + width - 2:
        for i in range(obs.shape[0]):
            for j in range(width - 2):
                obs[i, N_OBS + j] = gaits[i, 6 + j]


@nb.njit(cache=True)
def family_serial(  # noqa: D103 - the contract of swimenv.envs.kernels.fused_kernel
    actions, speed, target, kp, ttab, tabs, mem, wake, pack, values, trace, obs, info
):
    if not _finite_actions(actions):
        return -1
    n = speed.size
    gaits = _family_gaits(actions, kp, pack, n)
    model = kp[N_TASK_PARAMS:]
    for i in range(n):
        one_cycle_gait(i, speed[i], gaits[i, 2], gaits[i, 3], gaits[i, 4], gaits[i, 5], model,
                       tabs, pack, values, trace)  # fmt: skip
    bad = _finish_rows(speed, target, kp, ttab, gaits, values, obs, info)
    _shape_obs(gaits, pack, obs)
    return bad


@nb.njit(cache=True, parallel=True)
def family_parallel(  # noqa: D103 - the contract of swimenv.envs.kernels.fused_kernel
    actions, speed, target, kp, ttab, tabs, mem, wake, pack, values, trace, obs, info
):
    if not _finite_actions(actions):
        return -1
    n = speed.size
    gaits = _family_gaits(actions, kp, pack, n)
    model = kp[N_TASK_PARAMS:]
    for i in nb.prange(n):
        # the gait read in place (no row view, whose reference count costs in the threaded
        # loop), as the sine kernel does
        one_cycle_gait(np.int64(i), speed[i], gaits[i, 2], gaits[i, 3], gaits[i, 4],
                       gaits[i, 5], model, tabs, pack, values, trace)  # fmt: skip
    # the outputs inlined, not _finish_rows, as in the sine kernel (faster threaded; the
    # same code and bits)
    bad = 0
    for i in range(n):
        bad += _finish_row(i, speed, target, kp, ttab, gaits, values, obs, info)
    _shape_obs(gaits, pack, obs)
    return bad


# the kernels inline the surrogate, the gait laws and the env's rows: recompile on their change
depend_on(
    globals(),
    swimenv.envs.kernels,
    solver.surrogate.gait_cycle,
    solver.surrogate.model,
    solver.surrogate.integrator,
    solver.laws.gait_laws,
    solver.laws.scaling,
    solver.nondim,
)
