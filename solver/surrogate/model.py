"""Cycle-averaged swimming dynamics on the 3D scaling laws (the fast physics backend).

The swimmer of mass M = m* rho S_p c obeys M dU/dt = T(U) - D(U), with the cycle-mean
thrust of the scaling laws T = rho S_p f^2 A^2 C_T(k = f c / U, A*, AR) and the body drag
D = 1/2 rho Li S_p U^2. Thrust is *cycle-averaged*: the within-cycle oscillation of the
real force at 2 f is not modelled, so U(t) is the running mean speed. Its steady state is
exactly the scaling-law cruise (2 St^2 C_T = Li).

Everything is written in terms of x = U / (f c) = 1/k (chords travelled per cycle), in
which thrust and power stay finite at U = 0. The Theodorsen term phi2 and the elliptic
factor gamma are tabulated once from scipy.special (``solver.laws.scaling``) on bounded
variables and interpolated linearly in the compiled kernels: 4097 nodes keep the
interpolation error below 1e-6 of the exact laws (tests/test_surrogate.py).

The cycle is integrated with error control (``solver.surrogate.integrator``: Dormand-Prince 5(4),
TR-BDF2 where stiff); the exact dynamics keep U >= 0 whenever thrust at rest is positive
(phi2 is largest at k = infinity, so T(U) <= T(0)), and a cycle that would report U < 0
fails with a reason instead of returning an impossible speed.
"""

from __future__ import annotations

from functools import lru_cache

import numba as nb
import numpy as np

import solver.laws.scaling
import solver.nondim
import solver.surrogate.integrator
from solver import validate
from solver.compile_notice import install as install_compile_notice
from solver.cycle_result import CYCLE_FIELDS, CycleBatch
from solver.laws.scaling import NUMERICAL, ScalingCoefficients, _gamma_of_q, get_coefficients, phi2
from solver.nondim import body_drag, mass_from_ratio, planform_area
from solver.numba_cache import depend_on
from solver.surrogate.integrator import (
    _C,
    _M,
    ERROR_MODEL,
    FASTMATH,
    X_MAX,
    dp5_power,
    dp5_step,
    net_force,
    net_force_call,
    power,
    power_call,
    trbdf2_step,
)

__all__ = [
    "CYCLE_FIELDS",
    "FAILURE_REASONS",
    "FAIL_NONFINITE",
    "FAIL_REVERSED",
    "FAIL_STEPS",
    "PACKED_SIZE",
    "CycleBatch",
    "SurrogateModel",
    "one_cycle",
    "one_cycle_packed",
]

#: Nodes of the interpolation tables (see module docstring for the accuracy it buys).
TABLE_SIZE = 4097
# the force and power twins under their former private names (tests use them)
_net_force, _power = net_force, power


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


#: Relative error tolerance of a step (and, times f c, the absolute one in m/s): the
#: phi2/gamma tables already carry 1e-6 of the exact laws, so integrating tighter buys
#: nothing. (The old fixed RK4 at the env's n_sub = 4 was 4e-7 to 3e-5 off a fine
#: reference on the cycle means at m* = 1; with this tolerance the scheme is 2e-9 to 5e-8
#: off there, and within 2e-7 on stiff starts from rest, tests/test_surrogate_stiff.py.)
#: In the common case every step meets it at the node spacing: a cycle is then exactly
#: n_sub Dormand-Prince steps.
TOL = 1e-6
#: Step-size controller: safety factor and the bounds of the change per step.
SAFETY, FAC_MIN, FAC_MAX = 0.9, 0.2, 5.0
#: An accepted full node step with an error ratio below this keeps the node step (the
#: controller's factor SAFETY * ratio^(-1/(q+1)) is >= 1 there for both methods).
RATIO_KEEP = 0.5
#: A Dormand-Prince step whose speed changes by at most this fraction integrates power by
#: Simpson with the dense midpoint; a faster one on its stages, under error control.
P_SLOW = 0.05
#: Steps (accepted and rejected) allowed per cycle before it fails ("step-size underflow").
#: The stiff starts of the fuzz box take a few hundred.
MAX_STEPS = 20000
#: Smallest step, as a fraction of the period, before the cycle fails.
H_MIN = 1e-12
#: Stiffness switch on h |dF/dU| / M: Dormand-Prince is stable to about 3.3 on the
#: negative real axis; go implicit above STIFF_ON, back to explicit below STIFF_OFF.
STIFF_ON, STIFF_OFF = 3.0, 1.0
#: Finite-difference step of dF/dU (stiffness test, Newton), in chords per cycle.
FD_STEP_CHORDS = 1e-4
#: A step that ends within this fraction of a node interval short of the node is
#: stretched to the node (no sliver steps).
NODE_SLACK = 1e-3
#: Failure codes a failed cycle leaves in ``trace[i, 0]`` (its values are NaN).
FAIL_REVERSED, FAIL_STEPS, FAIL_NONFINITE = 1, 2, 3
#: Why a cycle failed, by failure code.
FAILURE_REASONS = {
    FAIL_REVERSED: "surrogate: speed reversed (U < 0): the net force (thrust law, or the "
    "wake memory's impulse after a gait change) drove the swimmer backward, where the "
    "scaling law is invalid (U <= 0)",
    FAIL_STEPS: "surrogate: step-size underflow: the integrator could not meet its "
    f"tolerance ({TOL:g}) within {MAX_STEPS} steps per cycle",
    FAIL_NONFINITE: "surrogate: non-finite speed, thrust or power in the integrator",
}


@nb.njit(cache=True, fastmath=FASTMATH, inline="always")
def _fail(i, code, out, trace):
    for j in range(out.shape[1]):
        out[i, j] = np.nan
    for j in range(trace.shape[1]):
        trace[i, j] = np.nan
    trace[i, 0] = code


@nb.njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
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

    Error-controlled steps (tolerance ``TOL``) no longer than a node interval (period /
    n_sub) and landing on every node: Dormand-Prince 5(4) while the dynamics are non-stiff,
    TR-BDF2 where h |dF/dU| / M exceeds ``STIFF_ON`` (a light swimmer, small m*). Cycle
    means of U, T, D and P are the steps' own quadratures (see ``solver.surrogate.integrator``).
    ``p``, ``c``, ``psi``, ``gtab``, ``w_max`` are :meth:`SurrogateModel.kernel_args`. A
    cycle that would report U < 0, a non-finite value, or that needs more than
    ``MAX_STEPS`` steps fails instead: its row is NaN and ``trace[i, 0]`` holds the
    ``FAIL_*`` code (see :data:`FAILURE_REASONS`).
    """
    if not (np.isfinite(u0) and np.isfinite(f) and np.isfinite(a)):
        _fail(i, FAIL_NONFINITE, out, trace)
        return
    if u0 < 0.0:
        _fail(i, FAIL_REVERSED, out, trace)
        return
    # the parameters as tuples: the step functions take them by value, without the
    # reference counting of an array argument on every call
    pt = (p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8])
    ct = (c[0], c[1], c[2], c[3], c[4], c[5])
    integrate_cycle(i, u0, f, a, n_sub, pt, ct, psi, gtab, w_max, out, trace)


@nb.njit(cache=True, fastmath=FASTMATH, error_model=ERROR_MODEL)
def integrate_cycle(i, u0, f, a, n_sub, pt, ct, psi, gtab, w_max, out, trace):
    """The body of :func:`one_cycle` from a finite u0 >= 0, with the model's parameters
    ``pt`` and law constants ``ct`` as tuples: c1..c6 for the sinusoid, or a gait's
    ``N_GAIT_COEFFS`` coefficients (``solver.laws.gait_laws``), compiled once for each."""
    period = 1.0 / f
    h_node = period / n_sub
    inv_m = 1.0 / pt[_M]
    u_ref = f * pt[_C]  # one chord per cycle
    tol_abs = TOL * u_ref
    du = FD_STEP_CHORDS * u_ref
    u = u0
    t_u, d_u = net_force_call(u, f, a, pt, ct, psi, w_max)
    k = (t_u - d_u) * inv_m
    p_u = power_call(u, f, a, pt, ct, gtab)
    s_u = s_t = s_d = s_p = 0.0
    u_min = u_max = u0
    trace[i, 0] = u0
    h = h_node
    stiff = False
    steps = 0
    code = 0
    for node in range(n_sub):
        t = 0.0
        while code == 0:
            rem = h_node - t
            last = h >= rem * (1.0 - NODE_SLACK)
            hs = rem if last else h
            steps += 1
            if steps > MAX_STEPS or hs < H_MIN * period:
                code = FAIL_STEPS
                break
            if stiff:
                tol_u = tol_abs + TOL * abs(u)
                res = trbdf2_step(
                    u, k, t_u, d_u, p_u, hs, du, tol_u, f, a, pt, ct, psi, w_max, gtab
                )
                u1, k1, t1, d1, p1, err, jac, i_u, i_t, i_d, i_p, ok = res
                u_mid = u1
                ratio = abs(err) / (tol_abs + TOL * max(abs(u), abs(u1))) if ok else np.inf
                exponent = 1.0 / 3.0
            else:
                res5 = dp5_step(u, k, t_u, d_u, hs, f, a, pt, ct, psi, w_max)
                u1, k1, t1, d1, err, u_mid, s_num, s_den, y3, y4, y5, y6, i_u, i_t, i_d = res5
                ratio = abs(err) / (tol_abs + TOL * max(abs(u), abs(u1)))
                if abs(u1 - u) <= P_SLOW * max(u, u1):
                    p_mid = power(u_mid, f, a, pt, ct, gtab)
                    p1 = power(u1, f, a, pt, ct, gtab)
                    i_p = hs / 6.0 * (p_u + 4.0 * p_mid + p1)
                else:  # U moves fast: power on the stages, under error control too
                    p1, i_p, err_p = dp5_power(p_u, y3, y4, y5, y6, u1, hs, f, a, pt, ct, gtab)
                    p_scale = TOL * hs * max(abs(p_u), abs(p1))
                    if p_scale > 0.0:  # (zero power: nothing to control)
                        ratio = max(ratio, abs(err_p) / p_scale)
                jac = -s_num / s_den if s_num * hs > STIFF_ON * s_den else 0.0
                exponent = 0.2
            if not np.isfinite(ratio) or not np.isfinite(u1):
                ratio = np.inf
            if ratio <= 1.0 and (u1 < 0.0 or u_mid < 0.0):
                # an accurate step below zero: real only if thrust at rest is <= 0
                t_0, _ = net_force_call(0.0, f, a, pt, ct, psi, w_max)
                if t_0 <= 0.0:
                    code = FAIL_REVERSED
                    break
                ratio = np.inf  # an undershoot of a speed that cannot reverse: shrink
            if ratio <= 1.0:
                s_u += i_u
                s_t += i_t
                s_d += i_d
                s_p += i_p
                u_min = min(u_min, u1, u_mid)
                u_max = max(u_max, u1, u_mid)
                u, k, t_u, d_u, p_u = u1, k1, t1, d1, p1
                if hs >= h_node * (1.0 - NODE_SLACK) and ratio <= RATIO_KEEP:
                    h = h_node  # the common case: no need for the power law below
                else:
                    fac = FAC_MAX if ratio == 0.0 else min(FAC_MAX, SAFETY * ratio**-exponent)
                    h = min(h_node, hs * max(fac, FAC_MIN))
                if stiff and abs(jac) * h < STIFF_OFF:
                    stiff = False
                elif not stiff and -jac * h > STIFF_ON:
                    stiff = True
                if last:
                    break
                t += hs
            else:
                fac = FAC_MIN if ratio == np.inf else SAFETY * ratio**-exponent
                h = hs * min(max(fac, FAC_MIN), 1.0)
                if not stiff:
                    t_b, d_b = net_force_call(u + du, f, a, pt, ct, psi, w_max)
                    if -((t_b - d_b) * inv_m - k) / du * hs > STIFF_ON:
                        stiff = True  # retry the same step implicitly
                        h = hs
        if code != 0:
            break
        trace[i, node + 1] = u
    if code == 0:
        for v in (s_u, s_t, s_d, s_p):
            if not np.isfinite(v):
                code = FAIL_NONFINITE
    if code != 0:
        _fail(i, code, out, trace)
        return
    out[i, 0] = u
    out[i, 1] = s_u * f
    out[i, 2] = u_min
    out[i, 3] = u_max
    out[i, 4] = s_t * f
    out[i, 5] = s_d * f
    out[i, 6] = s_p * f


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
        # as int64 (the threaded index is unsigned): the serial kernel's specialisation
        one_cycle(np.int64(i), u0[i], f[i], a[i], n_sub, p, c, psi, gtab, w_max, out, trace)
    return _count_nonfinite(out)


#: Batches at least this large use the multi-threaded kernel (thread start-up costs more
#: than it saves below it).
PARALLEL_MIN_BATCH = 256


class SurrogateModel:
    """Scaling-law swimmer dynamics for a fixed wing and body, batched over swimmers.

    Parameters are SI: ``chord`` c [m], ``density`` rho [kg/m^3]; ``aspect_ratio`` AR,
    ``lighthill`` Li and ``mass_ratio`` m* are the paper's groups. ``n_sub`` output nodes per
    cycle (even): the integrator's largest step is period / n_sub, and it takes exactly
    n_sub Dormand-Prince steps when each meets the tolerance ``TOL`` (the common case:
    at the paper's parameters the inertial time M/(dD/dU) = m* k/Li cycles is several
    cycles); shorter steps, TR-BDF2 where stiff, otherwise (tests/test_surrogate_stiff.py).
    A cycle's ``speed_trace`` holds U at the n_sub + 1 nodes; a failed cycle is NaN with
    its ``FAIL_*`` code in ``speed_trace[:, 0]`` (:data:`FAILURE_REASONS`).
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
depend_on(globals(), solver.surrogate.integrator, solver.laws.scaling, solver.nondim)
# their first use compiles them: say so while it lasts
install_compile_notice()
