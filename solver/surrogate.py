"""Cycle-averaged swimming dynamics on the 3D scaling laws (the fast physics backend).

The swimmer of mass M = m* rho S_p c obeys M dU/dt = T(U) - D(U), with the cycle-mean
thrust of the scaling laws T = rho S_p f^2 A^2 C_T(k = f c / U, A*, AR) and the body drag
D = 1/2 rho Li S_p U^2. Thrust is *cycle-averaged*: the within-cycle oscillation of the
real force at 2 f is not modelled, so U(t) is the running mean speed. Its steady state is
exactly the scaling-law cruise (2 St^2 C_T = Li).

Everything is written in terms of x = U / (f c) = 1/k (chords travelled per cycle), in
which thrust and power stay finite at U = 0. The Theodorsen term phi2 and the elliptic
factor gamma are tabulated once from scipy.special (``solver.scaling``) on bounded
variables and interpolated linearly in the compiled kernels: 4097 nodes keep the
interpolation error below 1e-6 of the exact laws (tests/test_surrogate.py).
"""

from __future__ import annotations

from functools import lru_cache

import numba as nb
import numpy as np

import solver.nondim
import solver.scaling
from solver import validate
from solver.cycle_result import CYCLE_FIELDS, CycleBatch
from solver.nondim import body_drag, body_drag_nb, mass_from_ratio, planform_area, thrust_scale_nb
from solver.numba_cache import depend_on
from solver.scaling import (
    NUMERICAL,
    ScalingCoefficients,
    _gamma_of_q,
    get_coefficients,
    phi2,
    power_law_x_nb,
    thrust_law_nb,
)

__all__ = [
    "CYCLE_FIELDS",
    "PACKED_SIZE",
    "CycleBatch",
    "SurrogateModel",
    "one_cycle",
    "one_cycle_packed",
]

#: Nodes of the interpolation tables (see module docstring for the accuracy it buys).
TABLE_SIZE = 4097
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

# indices into the packed parameter vector handed to the kernels
_RHO, _SP, _C, _LI, _M, _AM, _CIRC, _INVAM, _AR = range(9)


@lru_cache(maxsize=1)
def _tables() -> tuple[np.ndarray, np.ndarray, float]:
    """psi(w) = phi2(1/x)/(1+x^2) on w = x/(1+x), and gamma*min(q,1) on w = q/(1+q)."""
    w_max = X_MAX / (1.0 + X_MAX)
    w = np.linspace(0.0, w_max, TABLE_SIZE)
    x = w / (1.0 - w)
    with np.errstate(divide="ignore"):
        k = np.where(x > 0, 1.0 / np.where(x > 0, x, 1.0), np.inf)
    psi = phi2(k) / (1.0 + x * x)
    wq = np.linspace(0.0, 1.0, TABLE_SIZE)
    with np.errstate(divide="ignore"):
        q = np.where(wq < 1, wq / np.where(wq < 1, 1.0 - wq, 1.0), np.inf)
    gt = np.where(q == 0, 1.0, _gamma_of_q(np.where(q == 0, 1.0, q)) * np.minimum(q, 1.0))
    gt[-1] = 1.0  # E(1) = 1 at q = inf
    return psi, gt, w_max


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _interp(table, w, w_max):
    s = w / w_max * (table.size - 1)
    i = int(s)
    if i >= table.size - 1:
        return table[table.size - 1]
    t = s - i
    return table[i] * (1.0 - t) + table[i + 1] * t


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _x_of(u, f, chord):
    x = u / (f * chord)
    if x < 0.0:
        x = 0.0
    if x > X_MAX:
        x = X_MAX
    return x


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _net_force(u, f, a, p, c, psi, w_max):
    """Thrust and drag [N] at speed u for gait (f, A*)."""
    x = _x_of(u, f, p[_C])
    phi = _interp(psi, x / (1.0 + x), w_max) * (1.0 + x * x)
    scale = thrust_scale_nb(p[_RHO], p[_SP], f, a * p[_C])
    thrust = scale * thrust_law_nb(phi, a, p[_AM], p[_CIRC], p[_INVAM], c[0], c[1], c[2])
    drag = body_drag_nb(p[_RHO], p[_LI], p[_SP], u)
    return thrust, drag


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _power(u, f, a, p, c, gtab):
    """Cycle-mean power [W] at speed u for gait (f, A*) (finite at u = 0)."""
    x = _x_of(u, f, p[_C])
    q = 2.0 * p[_AR] / np.sqrt(x * x + 4.0 * a * a)
    if q > Q_GAMMA_ONE:
        g = 1.0
    else:
        g = _interp(gtab, q / (1.0 + q), 1.0) / min(q, 1.0)
    x_cp = power_law_x_nb(x, a, g, p[_AM], p[_CIRC], c[3], c[4], c[5])
    return p[_RHO] * p[_SP] * (f * p[_C]) ** 3 * a * a * x_cp


#: Largest h * |dF/dU| / M per RK4 step. RK4 is stable to 2.78 on the negative real
#: axis; 0.5 keeps the per-step relative error of a decaying mode near 3e-4.
STIFFNESS_LIMIT = 0.5
#: Cap on the RK4 sub-steps between two output nodes (a guard, never reached in range).
MAX_SPLIT = 4096
#: Finite-difference step of dF/dU for the stiffness estimate, in chords per cycle.
FD_STEP_CHORDS = 1e-4


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _rk4(u, h, f, a, p, c, psi, w_max):
    inv_m = 1.0 / p[_M]
    t1, d1 = _net_force(u, f, a, p, c, psi, w_max)
    k1 = t1 - d1
    t2, d2 = _net_force(u + 0.5 * h * inv_m * k1, f, a, p, c, psi, w_max)
    k2 = t2 - d2
    t3, d3 = _net_force(u + 0.5 * h * inv_m * k2, f, a, p, c, psi, w_max)
    k3 = t3 - d3
    t4, d4 = _net_force(u + h * inv_m * k3, f, a, p, c, psi, w_max)
    k4 = t4 - d4
    return u + h * inv_m * (k1 + 2.0 * k2 + 2.0 * k3 + k4) / 6.0


@nb.njit(cache=True, fastmath=FASTMATH)
def one_cycle(
    i: int,
    u0: float,
    f: float,
    a: float,
    n_sub: int,
    p: np.ndarray,
    c: np.ndarray,
    psi: np.ndarray,
    gtab: np.ndarray,
    w_max: float,
    out: np.ndarray,
    trace: np.ndarray,
) -> None:
    """Row ``i`` of ``out`` (CYCLE_FIELDS) and ``trace``: one period at gait (f, A*) from u0.

    RK4 over one period; Simpson means of U, T, D, P over the n_sub + 1 nodes. ``p``,
    ``c``, ``psi``, ``gtab``, ``w_max`` are :meth:`SurrogateModel.kernel_args`. Between
    nodes the step is split so that h |dF/dU| / M <= STIFFNESS_LIMIT: a light
    swimmer (small m*) at high speed and low frequency relaxes within a fraction of a cycle.
    """
    h = 1.0 / (f * n_sub)
    inv_m = 1.0 / p[_M]
    du = FD_STEP_CHORDS * f * p[_C]
    u = u0
    s_u = s_t = s_d = s_p = 0.0
    u_min = u_max = u0
    for j in range(n_sub + 1):
        thrust, drag = _net_force(u, f, a, p, c, psi, w_max)
        power = _power(u, f, a, p, c, gtab)
        wgt = 1.0 if (j == 0 or j == n_sub) else (4.0 if j % 2 == 1 else 2.0)
        s_u += wgt * u
        s_t += wgt * thrust
        s_d += wgt * drag
        s_p += wgt * power
        trace[i, j] = u
        u_min = min(u_min, u)
        u_max = max(u_max, u)
        if j == n_sub:
            break
        t_b, d_b = _net_force(u + du, f, a, p, c, psi, w_max)
        stiffness = abs((t_b - d_b) - (thrust - drag)) / du * inv_m * h
        m = 1
        if stiffness > STIFFNESS_LIMIT:
            m = min(int(stiffness / STIFFNESS_LIMIT) + 1, MAX_SPLIT)
        for _ in range(m):
            u = _rk4(u, h / m, f, a, p, c, psi, w_max)
    norm = 1.0 / (3.0 * n_sub)
    out[i, 0] = u
    out[i, 1] = s_u * norm
    out[i, 2] = u_min
    out[i, 3] = u_max
    out[i, 4] = s_t * norm
    out[i, 5] = s_d * norm
    out[i, 6] = s_p * norm


#: Layout of the vector of :meth:`SurrogateModel.packed`: w_max, n_sub, p (9), c1..c6.
_PK_W, _PK_N, _PK_P, _PK_C = 0, 1, 2, 11
PACKED_SIZE = _PK_C + 6


@nb.njit(cache=True, inline="always")
def one_cycle_packed(
    i: int,
    u0: float,
    f: float,
    a: float,
    model: np.ndarray,
    tabs: np.ndarray,
    out: np.ndarray,
    trace: np.ndarray,
) -> None:
    """:func:`one_cycle` with the model as :meth:`SurrogateModel.packed` gives it."""
    n_sub = int(model[_PK_N])
    p = model[_PK_P:_PK_C]
    c = model[_PK_C:PACKED_SIZE]
    one_cycle(i, u0, f, a, n_sub, p, c, tabs[0], tabs[1], model[_PK_W], out, trace)


@nb.njit(cache=True)
def _count_nonfinite(out):
    bad = 0
    for i in range(out.shape[0]):
        for j in range(out.shape[1]):
            if not np.isfinite(out[i, j]):
                bad += 1
                break
    return bad


@nb.njit(cache=True)
def _cycles_serial(u0, f, a, n_sub, p, c, psi, gtab, w_max, out, trace):
    for i in range(u0.size):
        one_cycle(i, u0[i], f[i], a[i], n_sub, p, c, psi, gtab, w_max, out, trace)
    return _count_nonfinite(out)


@nb.njit(cache=True, parallel=True)
def _cycles_parallel(u0, f, a, n_sub, p, c, psi, gtab, w_max, out, trace):
    for i in nb.prange(u0.size):
        one_cycle(i, u0[i], f[i], a[i], n_sub, p, c, psi, gtab, w_max, out, trace)
    return _count_nonfinite(out)


#: Batches at least this large use the multi-threaded kernel (thread start-up costs more
#: than it saves below it).
PARALLEL_MIN_BATCH = 256


class SurrogateModel:
    """Scaling-law swimmer dynamics for a fixed wing and body, batched over swimmers.

    Parameters are SI: ``chord`` c [m], ``density`` rho [kg/m^3]; ``aspect_ratio`` AR,
    ``lighthill`` Li and ``mass_ratio`` m* are the paper's groups. ``n_sub`` output nodes per
    cycle (even, for Simpson means; RK4 steps are split further where the dynamics are
    stiff). The inertial time scale M/(dD/dU) = k/Li cycles is several cycles at the
    paper's parameters, so the default 8 agrees with 64 to 1e-6 and the env's 4 to 1e-5
    (tests/test_surrogate.py). A cycle's ``speed_trace`` holds U at the n_sub + 1 nodes.
    """

    def __init__(
        self,
        aspect_ratio: float,
        lighthill: float,
        mass_ratio: float = 1.0,
        chord: float = 0.1,
        density: float = 1000.0,
        coeffs: ScalingCoefficients | str = NUMERICAL,
        n_sub: int = 8,
    ) -> None:
        self.aspect_ratio = validate.positive("aspect_ratio", aspect_ratio)
        self.lighthill = validate.positive("lighthill", lighthill)
        self.mass_ratio = validate.positive("mass_ratio", mass_ratio)
        self.chord = validate.positive("chord", chord)
        self.density = validate.positive("density", density)
        self.n_sub = validate.integer("n_sub", n_sub, lo=2)
        if self.n_sub % 2:
            raise ValueError(f"n_sub must be an even integer >= 2, got {n_sub!r}")
        self.coeffs = get_coefficients(coeffs)
        self.planform_area = planform_area(self.aspect_ratio, self.chord)  # S_p = AR c^2
        self.mass = mass_from_ratio(self.mass_ratio, self.density, self.planform_area, self.chord)
        ar = self.aspect_ratio
        self._p = np.array(
            [
                self.density,
                self.planform_area,
                self.chord,
                self.lighthill,
                self.mass,
                ar / (ar + 1.0),
                (ar + 1.0) / (ar + 2.0),
                (ar + 1.0) / ar,
                ar,
            ]
        )
        self._c = self.coeffs.as_array()
        psi, gtab, self._w_max = _tables()
        self._tabs = np.stack([psi, gtab])
        self._psi, self._gtab = self._tabs[0], self._tabs[1]
        self._packed = np.concatenate([[self._w_max, self.n_sub], self._p, self._c])

    def drag(self, speed: np.ndarray) -> np.ndarray:
        """Body drag D = 1/2 rho Li S_p U^2 [N]."""
        speed = np.asarray(speed, dtype=float)
        return body_drag(self.density, self.lighthill, self.planform_area, speed)

    def packed(self) -> tuple[np.ndarray, np.ndarray]:
        """(model, tabs): the model as :func:`one_cycle_packed` takes it, for callers that
        fuse a cycle into a bigger compiled step (the env's step kernel).

        ``model`` (PACKED_SIZE,) holds w_max, n_sub, the physical parameters (rho, S_p, c,
        Li, M, AR/(AR+1), (AR+1)/(AR+2), (AR+1)/AR, AR) and c1..c6; ``tabs`` (2, n) the
        phi2 and gamma tables. Both are the model's own arrays: do not write to them.
        """
        return self._packed, self._tabs

    def run_cycles(
        self, speed: np.ndarray, frequency: np.ndarray, amplitude: np.ndarray
    ) -> CycleBatch:
        """Integrate one pitching cycle from ``speed`` [m/s] at gaits (f [Hz], A*)."""
        u0 = np.ascontiguousarray(speed, dtype=np.float64).reshape(-1)
        f = np.ascontiguousarray(frequency, dtype=np.float64).reshape(-1)
        a = np.ascontiguousarray(amplitude, dtype=np.float64).reshape(-1)
        batch = CycleBatch.empty(u0.size, self.n_sub + 1)
        self.run_cycles_into(u0, f, a, batch)
        return batch

    def run_cycles_into(
        self, u0: np.ndarray, f: np.ndarray, a: np.ndarray, batch: CycleBatch
    ) -> int:
        """As :meth:`run_cycles` on contiguous float64 arrays, writing into ``batch``.

        Returns the number of swimmers whose results are not all finite (0 normally).
        """
        kernel = _cycles_parallel if u0.size >= PARALLEL_MIN_BATCH else _cycles_serial
        return kernel(
            u0,
            f,
            a,
            self.n_sub,
            self._p,
            self._c,
            self._psi,
            self._gtab,
            self._w_max,
            batch.values,
            batch.speed_trace,
        )


# the kernels above inline the law twins: recompile them when those files change
depend_on(globals(), solver.scaling, solver.nondim)
