"""Right-hand side and error-controlled steps of the surrogate's ODE M dU/dt = T(U) - D(U).

The cycle kernel of ``solver.surrogate.model`` advances U with two one-step methods, both with an
error estimate, and picks between them by stiffness (h |dF/dU| / M, F = T - D):

* Dormand-Prince 5(4) (explicit, FSAL, local extrapolation): the common, non-stiff case.
  Its stages give the cycle integrals of U, T and D at fifth order for free (the RK
  weights applied to the augmented system dS/dt = g(U)). Power, which the dynamics do
  not need, costs evaluations of its own: on a step where U changes little it is Simpson
  with Shampine's fourth-order midpoint (2 evaluations); where U moves fast (a start from
  rest) it is the RK weights on the stages with its own error estimate (5 evaluations).
* TR-BDF2 (L-stable, stiffly accurate ESDIRK, second order, Hosea-Shampine embedded third
  order estimate filtered by (1 - d h J)^-1): light swimmers (small m*), whose relaxation
  time M / |dF/dU| is a small fraction of a step. Each implicit stage is a scalar Newton
  solve with a finite-difference Jacobian.

The thrust and power laws are written in x = U/(f c) = 1/k, finite at U = 0; the phi2 and
gamma tables are linear interpolants (4097 nodes, error < 1e-6 of the exact laws).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np
from numba import types
from numba.extending import overload

import solver.laws.scaling
import solver.nondim
from solver.laws.scaling import power_law_x_nb, thrust_law_nb
from solver.nondim import body_drag_nb, thrust_scale_nb
from solver.numba_cache import depend_on

__all__ = [
    "N_FOLDED_135",
    "N_FOLDED_COEFFS",
    "N_GAIT_COEFFS",
    "dp5_power",
    "dp5_step",
    "net_force",
    "net_force_call",
    "power",
    "power_call",
    "trbdf2_step",
]

#: Largest x = 1/k tabulated (k >= 1e-3, three decades below the paper's cruise range);
#: faster swimming is clamped there, where the thrust law is already strongly negative.
#: (The kernels read it as a compile-time constant: numba freezes module globals.)
X_MAX = 1000.0
#: Above this q = 2 AR / sqrt(x^2 + 4 A*^2) the elliptic factor gamma is 1 to double
#: precision (gamma - 1 ~ ln(q)/q^2), and q/(1+q) would round to 1.
Q_GAMMA_ONE = 1e12
#: Fast-math for the kernels: off. Plain IEEE arithmetic was measured as fast as
#: fastmath=True here (0.84 vs 1.07 us per swimmer-cycle), and without reassociation a
#: cycle gives the same bits whichever kernel inlines it (serial, threaded, the env's
#: fused step; tests/test_env_api.py checks that).
FASTMATH = False
#: numba's "numpy" error model: a float division by zero gives inf/NaN (which the step
#: logic rejects) instead of a checked raise; the checks cost 20 % of a cycle.
ERROR_MODEL = "numpy"

# indices into the packed parameter vector handed to the kernels
_RHO, _SP, _C, _LI, _M, _AM, _CIRC, _INVAM, _AR = range(9)


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _interp(table, w, w_max):
    # a product by the loop-invariant (n - 1)/w_max, which the compiler hoists: a division
    # less on the stages' critical path
    s = w * ((table.size - 1) / w_max)
    i = int(s)
    if i >= table.size - 1:
        return table[table.size - 1]
    t = s - i
    return table[i] * (1.0 - t) + table[i + 1] * t


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _x_of(u, f, chord):
    x = u * (1.0 / (f * chord))  # the reciprocal is loop-invariant (hoisted), see _interp
    if x < 0.0:
        x = 0.0
    if x > X_MAX:
        x = X_MAX
    return x


#: Length of the gait-coefficient tuple a non-sinusoidal stroke passes as ``c`` (the
#: sinusoid passes the six law constants c1..c6): slots ``G_*``.
N_GAIT_COEFFS = 12
# slots of that tuple: the thrust law's constant and form-drag constants, the power law's
# three, the weights of the circulatory term at the cycle's harmonic groups (group 0 is
# the fundamental) and the reciprocal harmonic numbers 1/m of groups 1..3
G_K1, G_K3, G_K4, G_K5, G_K6, G_W0, G_W1, G_W2, G_W3, G_X1, G_X2, G_X3 = range(N_GAIT_COEFFS)
#: Length of the folded tuple of a stroke whose groups 1 and 2 are the harmonics 3 and 5
#: (``solver.laws.gait_laws.folded_constants``): the same K slots, then the weights W0..W3
#: and 1/m of group 3; ``psi`` is then the harmonic table (phi2 at k, 3 k, 5 k interleaved,
#: :func:`solver.laws.gait_laws.harmonic_table`), read with one index for the three.
N_FOLDED_COEFFS = 10
F_W0, F_W1, F_W2, F_W3, F_X3 = range(5, N_FOLDED_COEFFS)
#: The folded tuple of a stroke of the harmonics 1, 3, 5 only (the Fourier family): the
#: K slots and W0..W2 (two lengths rather than a branch on W3: see ``_thrust_terms``).
N_FOLDED_135 = 8
#: Nodes of the harmonic table: the psi table's 4097 (``solver.surrogate.model``) refined
#: 8 times (phi2 at 3 k and 5 k varies at 3 and 5 times larger x, where w = x/(1+x) is
#: coarser; refined, its error is below that of psi read at x/3, x/5); a compile-time
#: constant, so that its reads need no division.
HARMONIC_NODES = 8 * 4096 + 1


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _harmonics_x(table, x, w0, w1, w2, w_max):
    """w0 phi2(1/x) + w1 phi2(3/x) + w2 phi2(5/x) from the interleaved harmonic table
    (columns psi_n(w) = phi2(n/x) / (1 + x^2), w = x / (1 + x)): one index and one blend
    for the three (the weights are fixed for a cycle, so they fold into the nodes)."""
    n = HARMONIC_NODES
    s = (x / (1.0 + x)) * ((n - 1) / w_max)
    i = int(s)
    if i >= n - 1:
        j = 3 * (n - 1)
        return (w0 * table[j] + w1 * table[j + 1] + w2 * table[j + 2]) * (1.0 + x * x)
    t = s - i
    j = 3 * i
    lo = w0 * table[j] + w1 * table[j + 1] + w2 * table[j + 2]
    hi = w0 * table[j + 3] + w1 * table[j + 4] + w2 * table[j + 5]
    return (lo * (1.0 - t) + hi * t) * (1.0 + x * x)


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _phi2_x_col0(table, x, w_max):
    """phi2(1/x) from column 0 of the interleaved harmonic table (psi itself)."""
    n = HARMONIC_NODES
    s = (x / (1.0 + x)) * ((n - 1) / w_max)
    i = int(s)
    if i >= n - 1:
        return table[3 * (n - 1)] * (1.0 + x * x)
    t = s - i
    return (table[3 * i] * (1.0 - t) + table[3 * i + 3] * t) * (1.0 + x * x)


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _phi2_x(psi, x, w_max):
    """phi2(1/x) from the table psi(w) = phi2(1/x) / (1 + x^2), w = x / (1 + x)."""
    return _interp(psi, x / (1.0 + x), w_max) * (1.0 + x * x)


def _sine_constants(c: types.Type) -> bool:
    """Whether the numba type ``c`` holds the sinusoid's six constants (an array, or a
    tuple of six) rather than a gait's ``N_GAIT_COEFFS`` tuple."""
    return isinstance(c, types.Array) or len(c) == 6


def _folded_length(c: types.Type) -> int:
    """``len(c)`` of a tuple type, 0 for an array."""
    return len(c) if isinstance(c, types.BaseTuple) else 0


def _thrust_terms(x, c, psi, w_max):  # pragma: no cover - compiled through the overload
    """(circulatory term, c1, c2, c3) of the thrust law at x = 1/k for constants ``c``."""
    raise NotImplementedError


# numba's "numpy" error model here too: with Python's, the divisions carry zero checks and
# raise paths that keep LLVM from inlining the folded strokes' terms into the step
# functions (as calls they cost ~25 % of a cycle); the arithmetic is the same (no
# division here can be by zero), so the sinusoid's bits are unchanged
@overload(_thrust_terms, jit_options={"fastmath": FASTMATH, "error_model": ERROR_MODEL})
def _thrust_terms_impl(x, c, psi, w_max):
    # chosen by the length of ``c`` when the kernel is typed: the sinusoid's six constants
    # (a tuple, or an array as callers from Python pass them) keep today's arithmetic bit
    # for bit; a gait's tuple sums Theodorsen's term over its harmonic groups,
    # phi2(m k) = psi(w(x/m)) (1 + (x/m)^2), the weights c2 W_j folded in
    if _sine_constants(c):

        def sine(x, c, psi, w_max):
            phi = _interp(psi, x / (1.0 + x), w_max) * (1.0 + x * x)
            return phi, c[0], c[1], c[2]

        return sine

    # the folded strokes: harmonics 1, 3, 5 in one read of the harmonic table (``psi``);
    # the shaped stroke's group n >= 6 from its column 0, which is psi itself; no branch
    # on W3 (one tuple length per case), so the whole term stays small enough to inline
    if _folded_length(c) == N_FOLDED_135:

        def folded_135(x, c, psi, w_max):
            return _harmonics_x(psi, x, c[F_W0], c[F_W1], c[F_W2], w_max), c[G_K1], 1.0, c[G_K3]

        return folded_135

    if _folded_length(c) == N_FOLDED_COEFFS:

        def folded(x, c, psi, w_max):
            return (
                _harmonics_x(psi, x, c[F_W0], c[F_W1], c[F_W2], w_max)
                + c[F_W3] * _phi2_x_col0(psi, x * c[F_X3], w_max),
                c[G_K1],
                1.0,
                c[G_K3],
            )

        return folded

    def gait(x, c, psi, w_max):
        # unrolled (a loop inlined into a threaded kernel trips numba's IR checks)
        # (a group without weight, e.g. the Fourier stroke's n >= 6, costs no lookup)
        phi = c[G_W0] * _phi2_x(psi, x, w_max)
        if c[G_W1] != 0.0:
            phi += c[G_W1] * _phi2_x(psi, x * c[G_X1], w_max)
        if c[G_W2] != 0.0:
            phi += c[G_W2] * _phi2_x(psi, x * c[G_X2], w_max)
        if c[G_W3] != 0.0:
            phi += c[G_W3] * _phi2_x(psi, x * c[G_X3], w_max)
        return phi, c[G_K1], 1.0, c[G_K3]

    return gait


def _power_constants(c):  # pragma: no cover - compiled through the overload
    """(c4, c5, c6) of the power law for constants ``c``."""
    raise NotImplementedError


@overload(_power_constants, jit_options={"fastmath": FASTMATH})
def _power_constants_impl(c):
    if _sine_constants(c):
        return lambda c: (c[3], c[4], c[5])
    return lambda c: (c[G_K4], c[G_K5], c[G_K6])


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def net_force(u, f, a, p, c, psi, w_max):
    """Thrust and drag [N] at speed u for gait (f, A*) (the thrust law is held at its
    U = 0 value below zero speed: the integrator never accepts U < 0)."""
    x = _x_of(u, f, p[_C])
    phi, c1, c2, c3 = _thrust_terms(x, c, psi, w_max)
    scale = thrust_scale_nb(p[_RHO], p[_SP], f, a * p[_C])
    thrust = scale * thrust_law_nb(phi, a, p[_AM], p[_CIRC], p[_INVAM], c1, c2, c3)
    drag = body_drag_nb(p[_RHO], p[_LI], p[_SP], u)
    return thrust, drag


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def power(u, f, a, p, c, gtab):
    """Cycle-mean power [W] at speed u for gait (f, A*) (finite at u = 0)."""
    x = _x_of(u, f, p[_C])
    q = 2.0 * p[_AR] / np.sqrt(x * x + 4.0 * a * a)
    if q > Q_GAMMA_ONE:
        g = 1.0
    else:
        g = _interp(gtab, q / (1.0 + q), 1.0) / min(q, 1.0)
    c4, c5, c6 = _power_constants(c)
    x_cp = power_law_x_nb(x, a, g, p[_AM], p[_CIRC], c4, c5, c6)
    return p[_RHO] * p[_SP] * (f * p[_C]) ** 3 * a * a * x_cp


# Compile time: numba's inline="always" copies a function's IR into every call site, and the
# copies cost front-end time (type inference, lowering) that grows with their number; a
# plain call compiles the function once but keeps its call and reference-counting overhead
# (numba does not inline across compiled functions). So the laws are inlined only where a
# common cycle evaluates them (the Dormand-Prince stages, Simpson's power, the TR-BDF2
# step of a stiff swimmer) and called elsewhere; the step functions are calls, one
# compiled copy each. The arithmetic is the same either way (no fast-math): same bits.


@nb.njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def net_force_call(u, f, a, p, c, psi, w_max):
    """:func:`net_force` as a compiled call (for the rare paths of a cycle)."""
    return net_force(u, f, a, p, c, psi, w_max)


@nb.njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def power_call(u, f, a, p, c, gtab):
    """:func:`power` as a compiled call (for the rare paths of a cycle)."""
    return power(u, f, a, p, c, gtab)


# Dormand-Prince 5(4) tableau (Dormand & Prince 1980; Hairer, Norsett & Wanner, Table 5.2)
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0
_A64, _A65 = 49.0 / 176.0, -5103.0 / 18656.0
_B1, _B3, _B4 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0
_B5, _B6 = -2187.0 / 6784.0, 11.0 / 84.0
# b - b_hat (fifth minus fourth order weights)
_E1, _E3, _E4 = 71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0
_E5, _E6, _E7 = -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0
# Shampine's (1986) dense output at the step's midpoint (fourth order): u + h/2 sum m_i k_i
_M1, _M3 = 6025192743.0 / 30085553152.0, 51252292925.0 / 65400821598.0
_M4, _M5 = -2691868925.0 / 45128329728.0, 187940372067.0 / 1594534317056.0
_M6, _M7 = -1776094331.0 / 19743644256.0, 11237099.0 / 235043384.0


@nb.njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def dp5_step(u, k1, t1, d1, h, f, a, p, c, psi, w_max):
    """One Dormand-Prince 5(4) step of dU/dt = (T - D)/M from u (k1 = dU/dt there, t1, d1
    thrust and drag there).

    Returns (u1, k7, t7, d7, err, u_mid, stiff_num, stiff_den, y3, y4, y5, y6, int_u,
    int_t, int_d): the fifth-order end speed with dU/dt, thrust and drag there (the next
    step's first stage), the local error estimate [m/s], the fourth-order midpoint speed,
    the stiffness estimate |dk/du| ~ stiff_num / stiff_den = |k7 - k6| / |u1 - y6|
    [1/s], the stage speeds that carry weight (for :func:`dp5_power`), and the step's
    integrals of U, T and D (the RK weights on the augmented system dS/dt = g(U): fifth
    order).
    """
    inv_m = 1.0 / p[_M]
    t2, d2 = net_force(u + h * _A21 * k1, f, a, p, c, psi, w_max)
    k2 = (t2 - d2) * inv_m
    y3 = u + h * (_A31 * k1 + _A32 * k2)
    t3, d3 = net_force(y3, f, a, p, c, psi, w_max)
    k3 = (t3 - d3) * inv_m
    y4 = u + h * (_A41 * k1 + _A42 * k2 + _A43 * k3)
    t4, d4 = net_force(y4, f, a, p, c, psi, w_max)
    k4 = (t4 - d4) * inv_m
    y5 = u + h * (_A51 * k1 + _A52 * k2 + _A53 * k3 + _A54 * k4)
    t5, d5 = net_force(y5, f, a, p, c, psi, w_max)
    k5 = (t5 - d5) * inv_m
    y6 = u + h * (_A61 * k1 + _A62 * k2 + _A63 * k3 + _A64 * k4 + _A65 * k5)
    t6, d6 = net_force(y6, f, a, p, c, psi, w_max)
    k6 = (t6 - d6) * inv_m
    u1 = u + h * (_B1 * k1 + _B3 * k3 + _B4 * k4 + _B5 * k5 + _B6 * k6)
    t7, d7 = net_force(u1, f, a, p, c, psi, w_max)
    k7 = (t7 - d7) * inv_m
    err = h * (_E1 * k1 + _E3 * k3 + _E4 * k4 + _E5 * k5 + _E6 * k6 + _E7 * k7)
    u_mid = u + 0.5 * h * (_M1 * k1 + _M3 * k3 + _M4 * k4 + _M5 * k5 + _M6 * k6 + _M7 * k7)
    int_u = h * (_B1 * u + _B3 * y3 + _B4 * y4 + _B5 * y5 + _B6 * y6)
    int_t = h * (_B1 * t1 + _B3 * t3 + _B4 * t4 + _B5 * t5 + _B6 * t6)
    int_d = h * (_B1 * d1 + _B3 * d3 + _B4 * d4 + _B5 * d5 + _B6 * d6)
    stiff_num, stiff_den = abs(k7 - k6), abs(u1 - y6)
    return u1, k7, t7, d7, err, u_mid, stiff_num, stiff_den, y3, y4, y5, y6, int_u, int_t, int_d


@nb.njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def dp5_power(p1, y3, y4, y5, y6, u1, h, f, a, p, c, gtab):
    """Power on a Dormand-Prince step, fifth order: (P at u1, integral of P [J], its
    embedded error estimate [J]) from the stage speeds of :func:`dp5_step` (p1 = P at
    the step's start)."""
    p3 = power_call(y3, f, a, p, c, gtab)
    p4 = power_call(y4, f, a, p, c, gtab)
    p5 = power_call(y5, f, a, p, c, gtab)
    p6 = power_call(y6, f, a, p, c, gtab)
    p7 = power_call(u1, f, a, p, c, gtab)
    int_p = h * (_B1 * p1 + _B3 * p3 + _B4 * p4 + _B5 * p5 + _B6 * p6)
    err_p = h * (_E1 * p1 + _E3 * p3 + _E4 * p4 + _E5 * p5 + _E6 * p6 + _E7 * p7)
    return p7, int_p, err_p


# TR-BDF2 as an ESDIRK (Hosea & Shampine 1996): c = (0, 2d, 1), diagonal d = (2 - sqrt 2)/2,
# weights b = (w, w, d), w = sqrt(2)/4; embedded third order b_hat = ((1-w)/3, (3w+1)/3, d/3)
_TB_D = (2.0 - math.sqrt(2.0)) / 2.0
_TB_W = math.sqrt(2.0) / 4.0
_TB_E1 = (1.0 - 4.0 * _TB_W) / 3.0  # b_hat - b
_TB_E2 = 1.0 / 3.0
_TB_E3 = -2.0 * _TB_D / 3.0
#: Newton iterations allowed per implicit stage before the step is rejected.
NEWTON_MAX = 12
#: Newton stops when its update is below this fraction of the step's error tolerance.
NEWTON_FRACTION = 1e-3


@nb.njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def _stage(r, b, guess, du, tol, f, a, p, c, psi, w_max):
    """Solve y - b (T(y) - D(y))/M = r for y >= 0 by Newton with a forward-difference
    Jacobian (step ``du``). Returns (y, k, t, d, j, ok): the root, dU/dt, thrust and drag
    there, dk/dU [1/s] and whether it converged to ``NEWTON_FRACTION * tol``."""
    inv_m = 1.0 / p[_M]
    y = max(guess, 0.0)
    for _ in range(NEWTON_MAX):
        t, d = net_force(y, f, a, p, c, psi, w_max)
        k = (t - d) * inv_m
        tb, db = net_force(y + du, f, a, p, c, psi, w_max)
        j = ((tb - db) * inv_m - k) / du
        step = -(y - b * k - r) / (1.0 - b * j)
        y_new = y + step
        if y_new < 0.0:
            y_new = 0.5 * y  # stay in the law's domain; a true crossing shows in the step
        if not np.isfinite(y_new):
            return y, k, t, d, j, False
        if abs(y_new - y) <= NEWTON_FRACTION * tol:
            t, d = net_force(y_new, f, a, p, c, psi, w_max)
            return y_new, (t - d) * inv_m, t, d, j, True
        y = y_new
    return y, 0.0, 0.0, 0.0, 0.0, False


@nb.njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def trbdf2_step(u, k1, t1, d1, p1, h, du, tol, f, a, p, c, psi, w_max, gtab):
    """One TR-BDF2 step from u (k1 = dU/dt, t1, d1, p1 thrust, drag and power there).

    Returns (u1, k3, t3, d3, p3, err, j, int_u, int_t, int_d, int_p, ok): the end speed,
    its dU/dt, thrust, drag and power, the filtered error estimate [m/s], dk/dU at the
    end [1/s], the step's integrals of U, T, D and P (weights b, second order) and False
    if a Newton solve failed. ``du`` is the Jacobian's difference step, ``tol`` the
    step's error tolerance [m/s].
    """
    dh = _TB_D * h
    ug, kg, tg, dg, _, ok = _stage(u + dh * k1, dh, u, du, tol, f, a, p, c, psi, w_max)
    if not ok:
        return u, k1, t1, d1, p1, np.inf, 0.0, 0.0, 0.0, 0.0, 0.0, False
    r = u + h * _TB_W * (k1 + kg)
    u1, k3, t3, d3, j, ok = _stage(r, dh, ug, du, tol, f, a, p, c, psi, w_max)
    if not ok:
        return u, k1, t1, d1, p1, np.inf, 0.0, 0.0, 0.0, 0.0, 0.0, False
    raw = h * (_TB_E1 * k1 + _TB_E2 * kg + _TB_E3 * k3)
    filt = 1.0 - dh * j
    err = raw / filt if filt > 1.0 else raw  # the filter only damps (stiff, j < 0)
    pg = power(ug, f, a, p, c, gtab)
    p3 = power(u1, f, a, p, c, gtab)
    w, d = _TB_W, _TB_D
    int_u = h * (w * (u + ug) + d * u1)
    int_t = h * (w * (t1 + tg) + d * t3)
    int_d = h * (w * (d1 + dg) + d * d3)
    int_p = h * (w * (p1 + pg) + d * p3)
    return u1, k3, t3, d3, p3, err, j, int_u, int_t, int_d, int_p, True


# the kernels above inline the law twins: recompile them when those files change
depend_on(globals(), solver.laws.scaling, solver.nondim)
