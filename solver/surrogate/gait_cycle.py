"""The surrogate's cycle for every gait family (compiled), beside the sinusoid's own.

* ``sine``: :func:`solver.surrogate.model.one_cycle_packed`, untouched (bit for bit).
* ``shaped``, ``fourier``: the same error-controlled integrator over the period 1/f with
  the stroke's generalised laws (:mod:`solver.laws.gait_laws`: the circulatory term summed
  over harmonic groups, the other terms scaled by the stroke's rate descriptors).
* ``intermittent``: the burst, one sinusoid at f_b = f / duty over duty / f, integrated
  like any sine cycle with the burst's constants; then the coast at theta = 0, where
  M dU/dt = -D(U) = -(1/2) rho Li S_p U^2 is solved exactly, U(t) = U_b / (1 + U_b t / L)
  with L = 2 M / (rho Li S_p): no thrust, no power, and the drag's impulse M (U_b - U_end).
  The cycle's means weight the burst by the duty and the coast by the rest; its speed
  trace at the cycle's n_sub + 1 nodes is the burst's (linear between the burst's own
  nodes) then the exact coast.

The family travels as :func:`solver.laws.gait_laws.family_pack`'s vector; a gait's shape as
two floats (s0, s1) (unused ones 0).

The wake memory (``dynamics="wake_lag"``, :mod:`solver.surrogate.wake_memory`) is fitted on
switches between sinusoids and is refused with another family. In steady burst-and-coast
the burst meets the wake the last burst left, carried 1/k chords downstream by the coast:
that interaction is inside the settled cycle means the burst's law reproduces. What the
memory would add is the first cycles of a burst after a change of gait. Measured on the
BEM's fixed-speed runs from a fresh wake (rl, the fit samples): the first intermittent
cycle's thrust is 0.82-1.20 times the settled one (median 1.02) and its power 0.65 times
(median; a fresh start's added-mass transient), the second cycle 0.80-1.08 in thrust and
0.80-1.11 in power (medians 1.00): one cycle of memory, which this surrogate leaves out.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

import solver.laws.gait_laws
import solver.laws.scaling
import solver.nondim
import solver.surrogate.integrator
import solver.surrogate.model
from solver.cycle_result import CycleBatch
from solver.gait import Gait, get_family
from solver.laws.gait_laws import (
    burst_constants,
    check_shape,
    family_pack,
    folded_135,
    folded_constants,
    harmonics_of,
    stroke_constants,
)
from solver.numba_cache import depend_on
from solver.surrogate.integrator import _LI, _M, _RHO, _SP, net_force_call, power_call
from solver.surrogate.model import (
    _PK_C,
    _PK_N,
    _PK_P,
    _PK_W,
    FAIL_NONFINITE,
    FAIL_REVERSED,
    PACKED_SIZE,
    PARALLEL_MIN_BATCH,
    SurrogateModel,
    _count_nonfinite,
    _fail,
    integrate_cycle,
    one_cycle_packed,
)

__all__ = ["fixed_speed_means", "one_cycle_gait", "run_gait_cycles", "shape_array"]

_SINE, _SHAPED, _FOURIER, _INTERMITTENT = 0, 1, 2, 3


@nb.njit(cache=True)
def _coast(i, d, f, n_sub, pt, out, trace):
    """Turn row ``i``'s burst (one sine cycle at f/d, already in ``out``/``trace``) into the
    burst-and-coast cycle of period 1/f: means, extremes and trace of the whole cycle."""
    m, rho, li, s_p = pt[_M], pt[_RHO], pt[_LI], pt[_SP]
    period = 1.0 / f
    t_b = d * period  # burst duration
    t_c = period - t_b  # coast duration
    u_b = out[i, 0]
    big_l = 2.0 * m / (rho * li * s_p)  # the coast's length scale L [m]
    u_end = u_b / (1.0 + u_b * t_c / big_l)
    # exact coast integrals: int U dt = L ln(1 + U_b t_c / L); int D dt = M (U_b - U_end)
    int_u = big_l * math.log1p(u_b * t_c / big_l)
    int_d = m * (u_b - u_end)
    # the burst's means are over t_b: the cycle's are duty-weighted, the coast added
    out[i, 1] = d * out[i, 1] + int_u * f
    out[i, 4] = d * out[i, 4]
    out[i, 5] = d * out[i, 5] + int_d * f
    out[i, 6] = d * out[i, 6]
    out[i, 2] = min(out[i, 2], u_end)  # the coast only slows down
    out[i, 0] = u_end
    # trace: cycle node j at t_j = j / (n_sub f); burst nodes at l d / (n_sub f). Ascending
    # j reads burst nodes >= j only (t_j / t_b-spacing = j / d >= j): in place is safe.
    for j in range(n_sub + 1):
        t = j * period / n_sub
        if t <= t_b:
            s = j / d
            lo = min(int(s), n_sub - 1)
            w = s - lo
            trace[i, j] = trace[i, lo] * (1.0 - w) + trace[i, lo + 1] * w
        else:
            tc = t - t_b
            trace[i, j] = u_b / (1.0 + u_b * tc / big_l)


@nb.njit(cache=True)
def one_cycle_gait(i, u0, f, a, s0, s1, model, tabs, pack, out, trace):
    """Row ``i`` of ``out`` and ``trace``: one cycle of period 1/f of the family ``pack``
    at amplitude A* ``a`` and shape (s0, s1) from speed ``u0`` (model and tabs as
    :meth:`SurrogateModel.packed`). The sine family is :func:`one_cycle_packed` itself."""
    code = int(pack[0])
    if code == _SINE:
        one_cycle_packed(i, u0, f, a, model, tabs, out, trace)
        return
    if not (np.isfinite(u0) and np.isfinite(f) and np.isfinite(a)):
        _fail(i, FAIL_NONFINITE, out, trace)
        return
    if u0 < 0.0:
        _fail(i, FAIL_REVERSED, out, trace)
        return
    n_sub = int(model[_PK_N])
    p = model[_PK_P:_PK_C]
    c = model[_PK_C:PACKED_SIZE]
    pt = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8])
    psi, gtab, w_max = tabs[0], tabs[1], model[_PK_W]
    if code == _INTERMITTENT:
        if s0 >= 1.0:  # duty 1: the sinusoid itself
            one_cycle_packed(i, u0, f, a, model, tabs, out, trace)
            return
        ct = burst_constants(pack, c, a, s0)
        integrate_cycle(i, u0, f / s0, a, n_sub, pt, ct, psi, gtab, w_max, out, trace)
        if np.isfinite(out[i, 0]):
            _coast(i, s0, f, n_sub, pt, out, trace)
        return
    # the stroke's constants once per cycle; its right-hand side reads the harmonics
    # 1, 3, 5 with one index of the pack's harmonic table (psi is its column 0)
    gt = stroke_constants(pack, c, a, s0, s1)
    harm = harmonics_of(pack)
    if code == _FOURIER:  # no harmonics beyond the fifth
        g5 = folded_135(gt)
        integrate_cycle(i, u0, f, a, n_sub, pt, g5, harm, gtab, w_max, out, trace)
    else:
        g7 = folded_constants(gt)
        integrate_cycle(i, u0, f, a, n_sub, pt, g7, harm, gtab, w_max, out, trace)


@nb.njit(cache=True)
def _gait_serial(u0, f, a, shape, model, tabs, pack, out, trace):
    for i in range(u0.size):
        one_cycle_gait(i, u0[i], f[i], a[i], shape[i, 0], shape[i, 1], model, tabs, pack, out,
                       trace)  # fmt: skip
    return _count_nonfinite(out)


@nb.njit(cache=True, parallel=True)
def _gait_parallel(u0, f, a, shape, model, tabs, pack, out, trace):
    for i in nb.prange(u0.size):
        one_cycle_gait(np.int64(i), u0[i], f[i], a[i], shape[i, 0], shape[i, 1], model, tabs,
                       pack, out, trace)  # fmt: skip
    return _count_nonfinite(out)


def shape_array(family: str, shape) -> np.ndarray:
    """Shape parameters (n, 2) float64 (unused columns 0) inside the family's box;
    ValueError naming the box otherwise."""
    fam = get_family(family)
    arr = check_shape(fam, shape)
    out = np.zeros((arr.shape[0], 2))
    out[:, : arr.shape[1]] = arr
    return out


def run_gait_cycles(
    model: SurrogateModel,
    family: str,
    speed: np.ndarray,
    frequency: np.ndarray,
    amplitude: np.ndarray,
    shape: np.ndarray,
    batch: CycleBatch | None = None,
    pack: np.ndarray | None = None,
) -> tuple[CycleBatch, int]:
    """One cycle of each swimmer at gaits of ``family``: (batch, number not finite).

    ``shape`` is (n, n_shape) (validated against the family's box); ``pack`` defaults to
    the family with the shipped corrections (:func:`solver.laws.gait_laws.family_pack`)."""
    u0 = np.ascontiguousarray(speed, dtype=np.float64).reshape(-1)
    f = np.ascontiguousarray(frequency, dtype=np.float64).reshape(-1)
    a = np.ascontiguousarray(amplitude, dtype=np.float64).reshape(-1)
    sh = shape_array(family, shape)
    if not (u0.size == f.size == a.size == sh.shape[0]):
        raise ValueError("speed, frequency, amplitude and shape must have one row per swimmer")
    pack = family_pack(family) if pack is None else pack
    if batch is None:
        batch = CycleBatch.empty(u0.size, model.n_sub + 1)
    mp, tabs = model.packed()
    kernel = _gait_parallel if u0.size >= PARALLEL_MIN_BATCH else _gait_serial
    bad = kernel(u0, f, a, sh, mp, tabs, pack, batch.values, batch.speed_trace)
    return batch, int(bad)


def fixed_speed_means(
    model: SurrogateModel, gait: Gait, speed: float, pack: np.ndarray | None = None
) -> tuple[float, float]:
    """Cycle-mean thrust [N] and power [W] of ``gait`` held at ``speed`` [m/s] (the laws
    without the dynamics: what the BEM's fixed-velocity mode measures). The intermittent
    family's are the burst's means times the duty (the coast has neither)."""
    fam = get_family(gait.family)
    mp, tabs = model.packed()
    p = tuple(float(v) for v in mp[_PK_P:_PK_C])
    c = mp[_PK_C:PACKED_SIZE]
    psi, gtab, w_max = tabs[0], tabs[1], float(mp[_PK_W])
    f, a = gait.frequency, gait.amplitude
    if fam.name == "sine" or (fam.name == "intermittent" and gait.shape[0] >= 1.0):
        ct, scale = tuple(float(v) for v in c), 1.0
    else:
        pack = family_pack(fam) if pack is None else pack
        sh = shape_array(fam.name, [gait.shape])[0]
        if fam.name == "intermittent":
            ct, scale, f = burst_constants(pack, c, a, sh[0]), sh[0], f / sh[0]
        else:  # as the cycle kernel reads it: folded, with the harmonic table
            gt = stroke_constants(pack, c, a, sh[0], sh[1])
            ct = folded_135(gt) if fam.name == "fourier" else folded_constants(gt)
            psi, scale = np.ascontiguousarray(harmonics_of(pack)), 1.0
    thrust, _ = net_force_call(float(speed), f, a, p, ct, psi, w_max)
    power = power_call(float(speed), f, a, p, ct, gtab)
    return scale * thrust, scale * power


# the kernels inline the laws and the integrator: recompile them when those files change
depend_on(
    globals(),
    solver.surrogate.model,
    solver.surrogate.integrator,
    solver.laws.scaling,
    solver.laws.gait_laws,
    solver.nondim,
)
