"""Wake memory for the cycle-averaged surrogate: the thrust and power transient after a gait change.

The scaling laws are quasi-steady: a cycle's thrust and power depend on that cycle's gait
and speed only. The BEM remembers: its wake was shed by the previous gaits, and after a
switch its loads overshoot and relax over one to three cycles (``training/study/fit_wake.py``
measures it: fixed-velocity BEM runs at the RL preset through a designed sequence of gait
switches). Two effects carry the memory:

* **the wake** still has the circulation of the gait that shed it. Let V = f A*c be the
  gait's velocity scale (trailing-edge excursion times frequency) and w the wake's memory
  of it; w relaxes toward V by exp(-beta / k) per cycle (the wake travels 1/k = U/(f c)
  chords per cycle, so memory fades with the distance it has been carried). The wing sees
  x = 1 - w / V of its own circulation missing from the wake (x = 1 for a fresh wake, 0 at
  steady state), which raises the loads as the quasi-steady Theodorsen-like deficit
  shrinks: a quadratic in x, the expansion of the loads in the wake-induced velocity;
* **the added-mass impulse**: the pitch rate jumps at the cycle boundary (theta = 0,
  theta' = 2 pi f theta0 changes with the gait), and the fluid's added-mass momentum jumps
  with it. The work of that impulse scales as f I theta'_new (theta'_new - theta'_old),
  i.e. xi = 1 - V_prev / V: one cycle only (absent at a fresh start, where the BEM's first
  step has no previous potential to difference).

The pitch rate also jumps with the frequency alone (xi_f = 1 - f_prev / f), whose impulse
the BEM weighs differently from an amplitude change of the same V (measured: a step up in
A* costs about three times the power of a step up in f at equal xi), so the impulse is a
quadratic in (xi, xi_f). Per cycle, with S_p the planform area and rho the density, x_T
and x_P the wake deficits of two memories (decay rates beta_t and beta_p: the fit finds the
thrust's memory shorter than the power's)::

    dT = rho S_p V^2 (a1 x_T + a2 x_T^2 + (a3 x_T + a4 x_T^2) / k)
    dP = rho S_p V^2 f c (b1 xi + b2 xi^2 + b3 xi_f + b4 xi xi_f + (b5 x_P + b6 x_P^2) / k)
    w_j <- V + (w_j - V) exp(-beta_j / k),  V_prev <- V,  f_prev <- f

The thrust excess acts as a constant force over the cycle; the surrogate applies its
momentum dT / f in two halves, at the start and at the end of the cycle, which gives the
cycle-mean and the end speed of a constant extra force to first order (drag feedback on
the increment neglected). With every coefficient zero the kernel reproduces the
quasi-steady cycle bit for bit (tests/test_wake_memory.py).

The coefficients are identified per aspect ratio by ``swimenv fit-wake`` and shipped in
``solver/data/wake_memory.json``; :func:`load_wake_memory` interpolates them linearly in
log(AR) between the shipped aspect ratios and refuses any AR outside them, and refuses
coefficients that create energy on the env's gait box (:func:`energy_violations`: a cycle
may hand back the added-mass and wake energy stored before it, no more; the BEM itself
returns energy on a slow cycle after a fast one, so negative power there is physical). A
cycle whose memory impulses push the speed below zero fails like a reversal.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

import solver.surrogate.integrator
import solver.surrogate.model
from solver.cycle_result import CycleBatch
from solver.laws.coefficients import DATA_DIR
from solver.laws.cruise import start_speed
from solver.numba_cache import depend_on
from solver.surrogate.integrator import _C, _M, _RHO, _SP
from solver.surrogate.model import _PK_C, _PK_P, FAIL_REVERSED, PARALLEL_MIN_BATCH, one_cycle_packed

__all__ = [
    "ADDED_INERTIA",
    "DATA_FILE",
    "MEMORY_FIELDS",
    "WAKE_STATE",
    "WakeMemory",
    "energy_violations",
    "fresh_wake",
    "load_wake_memory",
    "one_cycle_memory",
    "regressors",
    "released_energy",
    "run_cycles_memory_into",
]

#: The shipped identification (``swimenv fit-wake --save``).
DATA_FILE = DATA_DIR / "wake_memory.json"
#: Coefficients of the model, in the order of the packed vector the kernels take.
MEMORY_FIELDS = (
    "beta_t", "a1", "a2", "a3", "a4", "beta_p", "b1", "b2", "b3", "b4", "b5", "b6",
)  # fmt: skip
#: Columns of the per-swimmer wake state: the two memories w_T, w_P [m/s], V_prev [m/s]
#: and f_prev [Hz] (both < 0: a fresh wake, no previous gait).
WAKE_STATE = ("wake_thrust", "wake_power", "previous_velocity", "previous_frequency")
#: Largest |coefficient| accepted from a file: the identified ones are O(1) (a corrupt
#: file, not a model, beyond this).
COEFF_MAX = 1e3
# packed layout offsets
_BT, _A1, _A2, _A3, _A4, _BP, _B1, _B2, _B3, _B4, _B5, _B6 = range(12)


@dataclass(frozen=True)
class WakeMemory:
    """The wake-memory coefficients of one aspect ratio (see module docstring).

    ``beta_t``, ``beta_p`` >= 0 are the decay rates of the thrust's and the power's wake
    memory per chord of wake travel; a1..a4 the thrust and b1..b6 the power coefficients;
    ``source`` says where they come from.
    """

    aspect_ratio: float
    beta_t: float
    a1: float
    a2: float
    a3: float
    a4: float
    beta_p: float
    b1: float
    b2: float
    b3: float
    b4: float
    b5: float
    b6: float
    source: str = ""

    def __post_init__(self) -> None:
        for key in ("aspect_ratio", *MEMORY_FIELDS):
            value = getattr(self, key)
            number = isinstance(value, int | float) and not isinstance(value, bool)
            if not (number and math.isfinite(value)):
                raise ValueError(f"wake memory {key} must be a finite number, got {value!r}")
            if abs(value) > COEFF_MAX:
                raise ValueError(f"wake memory {key} = {value!r} exceeds |{COEFF_MAX:g}|")
        if self.beta_t < 0 or self.beta_p < 0 or self.aspect_ratio <= 0:
            raise ValueError("wake memory needs beta_t, beta_p >= 0 and aspect_ratio > 0")

    @classmethod
    def zero(cls, aspect_ratio: float) -> WakeMemory:
        """No memory at all: the wake-lag kernel then equals the quasi-steady one."""
        return cls(float(aspect_ratio), *([0.0] * len(MEMORY_FIELDS)), source="zero")

    def as_array(self) -> np.ndarray:
        """The coefficients as the kernels take them (``MEMORY_FIELDS`` order)."""
        return np.array([float(getattr(self, k)) for k in MEMORY_FIELDS])


#: Added-mass moment of inertia of a thin plate pitching about its leading edge, per
#: rho c^4 s (strip theory, pi rho b^4 (1/8 + a^2) per span with b = c/2, a = -1): the
#: fluid's kinetic energy 1/2 I theta'^2 at a cycle boundary is what a gait switch can
#: hand back to the wing; a finite wing carries less, so this is an upper bound.
ADDED_INERTIA = 9.0 * math.pi / 128.0
#: Gait grid of :func:`energy_violations` (every switch between two of its gaits): the
#: env's default gait box, where ``swimenv fit-wake`` identifies the memory (beyond it
#: the memory is an extrapolation).
ENERGY_FREQUENCIES = (0.5, 1.0, 1.5, 2.0, 2.5)
ENERGY_AMPLITUDES = (0.2, 0.3, 0.4, 0.5, 0.6)
#: Slack of the energy check, as a fraction of the cycle's |P| + |T U|: the cycle means
#: (mean T times mean U) are not the mean of their product.
ENERGY_SLACK = 0.02


def released_energy(chord: float, span: float, density: float, f_prev, a_prev, f, a):
    """Added-mass kinetic energy [J] a switch from gait (f_prev, A*_prev) to (f, A*) releases
    at the cycle boundary (theta = 0, rate 2 pi f asin(A*/2)), zero or positive."""
    inertia = ADDED_INERTIA * density * chord**4 * span
    rate = lambda f_, a_: 2.0 * np.pi * f_ * np.arcsin(np.asarray(a_) / 2.0)  # noqa: E731
    return np.maximum(0.5 * inertia * (rate(f_prev, a_prev) ** 2 - rate(f, a) ** 2), 0.0)


def energy_violations(
    memory: WakeMemory, lighthill: float = 0.1, mass_ratio: float = 1.0, chord: float = 0.1
) -> list[str]:
    """The gait switches at which ``memory`` creates energy: every switch between two gaits
    of the grid (``ENERGY_FREQUENCIES`` x ``ENERGY_AMPLITUDES``), a fresh wake's first cycle
    at the law's cruise speed of the first gait and then the second gait, both with memory.

    A cycle may hand back at most the energy E stored in the fluid before it: the added-mass
    energy the switch released (:func:`released_energy`) plus the previous cycle's wake
    energy (its lost work (P - T U) / f). So its mean power P >= -f E (the panel method
    itself returns energy there: power below zero on the slow cycle of a fast/slow
    alternation), and its useful work is no more than what went in, T U <= P + f E
    (efficiency <= 1 from a fresh wake). Each violation is described by its gaits, P,
    T U and f E; empty when the memory is physical on the grid.
    """
    model = solver.surrogate.model.SurrogateModel(memory.aspect_ratio, lighthill, mass_ratio, chord)
    gaits = [(f, a) for f in ENERGY_FREQUENCIES for a in ENERGY_AMPLITUDES]
    first = np.array([g for g in gaits for _ in gaits])
    second = np.array([g for _ in gaits for g in gaits])
    n = first.shape[0]
    cruise = [start_speed(memory.aspect_ratio, a, lighthill, f, chord) for f, a in gaits]
    u = np.repeat(cruise, len(gaits))  # the first gait's cruise, per switch
    packed, tabs = model.packed()
    mem, wake = memory.as_array(), fresh_wake(n)
    batch = CycleBatch.empty(n, model.n_sub + 1)
    out = []
    span = memory.aspect_ratio * chord
    prev, wake_energy = (np.full(n, -1.0), np.full(n, -1.0)), np.zeros(n)
    for (f, a), u0 in ((first.T, u), (second.T, None)):
        u0 = batch.values[:, 0].copy() if u0 is None else u0
        # the serial kernel: the env compiles it anyway (the parallel one is a long compile)
        _memory_serial(u0, f.copy(), a.copy(), packed, tabs, mem, wake, batch.values,
                       batch.speed_trace)  # fmt: skip
        v = batch.values
        e = np.where(prev[0] > 0, released_energy(chord, span, model.density, *prev, f, a), 0.0)
        p, tu = v[:, 6], v[:, 4] * v[:, 1]
        fe = f * (e + wake_energy)
        slack = ENERGY_SLACK * (np.abs(p) + np.abs(tu))
        bad = np.isfinite(v).all(axis=1) & ((p < -fe - slack) | (tu > p + fe + slack))
        for j in np.nonzero(bad)[0][:3]:
            gait = f"f {f[j]:g} Hz, A* {a[j]:g}"
            after = "" if prev[0][j] < 0 else f" after f {prev[0][j]:g} Hz, A* {prev[1][j]:g}"
            out.append(f"{gait}{after}: P {p[j]:.4g} W, T U {tu[j]:.4g} W, f E {fe[j]:.4g} W")
        prev, wake_energy = (f, a), np.maximum(p - tu, 0.0) / f  # left in the wake [J]
    return out


def fresh_wake(n: int) -> np.ndarray:
    """The wake state of ``n`` swimmers just reset: no wake (w = 0), no previous gait."""
    state = np.zeros((n, len(WAKE_STATE)))
    state[:, 2:] = -1.0
    return state


def load_wake_memory(aspect_ratio: float, path: str | Path | None = None) -> WakeMemory:
    """The coefficients at ``aspect_ratio``, interpolated in log(AR) between the ARs of the
    identification file (default the shipped ``DATA_FILE``).

    ValueError (naming the fix) if the file is missing or the AR lies outside its range:
    the memory was identified only where the BEM was run.
    """
    path = Path(path) if path is not None else DATA_FILE
    fix = "regenerate it with `swimenv fit-wake --aspect-ratio ... --save " + str(path) + "`"
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"wake-memory data {path} not found: {fix}") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"wake-memory data {path} unreadable ({exc}): {fix}") from None
    table = _table(data, path)
    ars = np.array(sorted(table))
    ar = float(aspect_ratio)
    if not (math.isfinite(ar) and ars[0] * (1 - 1e-9) <= ar <= ars[-1] * (1 + 1e-9)):
        raise ValueError(
            f"wake-memory data missing for AR = {aspect_ratio!r}: {path} covers AR "
            f"{ars[0]:g}-{ars[-1]:g}; use dynamics='quasi_steady' there, or {fix} including it"
        )
    j = int(np.clip(np.searchsorted(ars, ar), 1, len(ars) - 1)) if len(ars) > 1 else 0
    lo, hi = ars[max(j - 1, 0)], ars[j]
    t = 0.0 if hi == lo else (math.log(ar) - math.log(lo)) / (math.log(hi) - math.log(lo))
    t = min(max(t, 0.0), 1.0)
    values = {k: (1 - t) * table[lo][k] + t * table[hi][k] for k in MEMORY_FIELDS}
    source = f"{path.name}: {data.get('source', '')} (AR {lo:g}-{hi:g}, log-AR interpolation)"
    memory = WakeMemory(ar, **values, source=source)
    bad = _energy_violations_cached(ar, tuple(memory.as_array()))
    if bad:
        raise ValueError(
            f"wake-memory data {path} at AR {ar:g} creates energy at {len(bad)} gait switches "
            f"(a cycle hands back more than the added-mass and wake energy before it), e.g. "
            f"{bad[0]}: {fix}"
        )
    return memory


@functools.lru_cache(maxsize=64)
def _energy_violations_cached(aspect_ratio: float, coefficients: tuple) -> tuple[str, ...]:
    memory = WakeMemory(aspect_ratio, *coefficients)
    return tuple(energy_violations(memory))


def _table(data: Any, path: Path) -> dict[float, dict[str, float]]:
    blocks = data.get("aspect_ratios") if isinstance(data, dict) else None
    if not isinstance(blocks, dict) or not blocks:
        raise ValueError(f"wake-memory data {path} has no 'aspect_ratios' table")
    table, keys = {}, {}
    for key, block in blocks.items():
        try:
            memory = WakeMemory(float(key), **{k: block[k] for k in MEMORY_FIELDS})
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"wake-memory data {path}, AR {key}: {exc}") from None
        if memory.aspect_ratio in table:
            raise ValueError(
                f"wake-memory data {path}: AR keys {keys[memory.aspect_ratio]!r} and {key!r} "
                "name the same aspect ratio; keep one block per AR"
            )
        table[memory.aspect_ratio] = {k: getattr(memory, k) for k in MEMORY_FIELDS}
        keys[memory.aspect_ratio] = key
    return table


def regressors(
    frequency: np.ndarray,
    amplitude: np.ndarray,
    speed: np.ndarray,
    chord: float,
    beta: float,
) -> dict[str, np.ndarray]:
    """The model's variables for every cycle of one run from a fresh wake (numpy twin of
    the kernel's recursion, for the identification): x (the wake deficit of a memory of
    decay rate ``beta``), xi, xi_f, 1/k, V and the wake w, from arrays of the cycles'
    gait (f [Hz], A*) and mean speed U [m/s]."""
    f = np.asarray(frequency, dtype=float)
    v = f * np.asarray(amplitude, dtype=float) * chord
    inv_k = np.asarray(speed, dtype=float) / (f * chord)
    x, xi, xi_f, wake = (np.empty_like(v) for _ in range(4))
    w, v_prev, f_prev = 0.0, -1.0, -1.0
    for n in range(v.size):
        wake[n] = w
        x[n] = 1.0 - w / v[n]
        xi[n] = 0.0 if v_prev < 0 else 1.0 - v_prev / v[n]
        xi_f[n] = 0.0 if f_prev < 0 else 1.0 - f_prev / f[n]
        w = v[n] + (w - v[n]) * math.exp(-beta * inv_k[n])
        v_prev, f_prev = v[n], f[n]
    return {"x": x, "xi": xi, "xi_f": xi_f, "inv_k": inv_k, "velocity": v, "wake": wake}


@nb.njit(cache=True, inline="always")
def _excess(f, a, p, mem, wake_row, inv_k):
    """(dT [N], dP [W]) of a cycle at gait (f, A*) with wake state ``wake_row``."""
    v = f * a * p[_C]
    x_t = 1.0 - wake_row[0] / v
    x_p = 1.0 - wake_row[1] / v
    v_prev, f_prev = wake_row[2], wake_row[3]
    xi = 0.0 if v_prev < 0.0 else 1.0 - v_prev / v
    xi_f = 0.0 if f_prev < 0.0 else 1.0 - f_prev / f
    scale = p[_RHO] * p[_SP] * v * v
    d_t = scale * (
        mem[_A1] * x_t + mem[_A2] * x_t * x_t + (mem[_A3] * x_t + mem[_A4] * x_t * x_t) * inv_k
    )
    impulse = mem[_B1] * xi + mem[_B2] * xi * xi + mem[_B3] * xi_f + mem[_B4] * xi * xi_f
    d_p = scale * f * p[_C] * (impulse + (mem[_B5] * x_p + mem[_B6] * x_p * x_p) * inv_k)
    return d_t, d_p


@nb.njit(cache=True, inline="always")
def one_cycle_memory(i, u0, f, a, model, tabs, mem, wake, out, trace):
    """:func:`solver.surrogate.model.one_cycle_packed` plus the wake memory of swimmer ``i``.

    ``mem`` is :meth:`WakeMemory.as_array`, ``wake`` the (n, 4) state (``WAKE_STATE``),
    advanced in place when the cycle succeeds. The thrust excess enters as two half
    impulses (start and end of the cycle); thrust and power means get the excesses.
    """
    p = model[_PK_P:_PK_C]  # the physical parameters of the packed model
    inv_k0 = u0 / (f * p[_C]) if f > 0.0 else 0.0
    d_t, d_p = _excess(f, a, p, mem, wake[i], inv_k0)
    kick = d_t / (f * p[_M])  # the cycle's momentum excess, as a speed [m/s]
    u_start = u0 + 0.5 * kick
    if u_start < 0.0 and u0 >= 0.0:
        for j in range(out.shape[1]):
            out[i, j] = np.nan
        for j in range(trace.shape[1]):
            trace[i, j] = np.nan
        trace[i, 0] = FAIL_REVERSED
        return
    one_cycle_packed(i, u_start, f, a, model, tabs, out, trace)
    if not np.isfinite(out[i, 0]):
        return
    half = 0.5 * kick
    out[i, 0] += half
    out[i, 2] += min(half, -half)
    out[i, 3] += max(half, -half)
    out[i, 4] += d_t
    out[i, 6] += d_p
    n = trace.shape[1] - 1
    for j in range(n + 1):
        trace[i, j] += kick * (j / n - 0.5)
    if out[i, 0] < 0.0 or out[i, 2] < 0.0:
        # the impulses pushed the speed below zero inside the cycle (a light swimmer
        # after a large gait switch): the same failure as a reversal in the integrator
        for j in range(out.shape[1]):
            out[i, j] = np.nan
        for j in range(trace.shape[1]):
            trace[i, j] = np.nan
        trace[i, 0] = FAIL_REVERSED
        return
    v = f * a * p[_C]
    inv_k = out[i, 1] / (f * p[_C])
    wake[i, 0] = v + (wake[i, 0] - v) * np.exp(-mem[_BT] * inv_k)
    wake[i, 1] = v + (wake[i, 1] - v) * np.exp(-mem[_BP] * inv_k)
    wake[i, 2] = v
    wake[i, 3] = f


@nb.njit(cache=True)
def _memory_serial(u0, f, a, model, tabs, mem, wake, out, trace):
    bad = 0
    for i in range(u0.size):
        one_cycle_memory(i, u0[i], f[i], a[i], model, tabs, mem, wake, out, trace)
        bad += 0 if np.isfinite(out[i, 0]) else 1
    return bad


@nb.njit(cache=True, parallel=True)
def _memory_parallel(u0, f, a, model, tabs, mem, wake, out, trace):
    for i in nb.prange(u0.size):
        one_cycle_memory(i, u0[i], f[i], a[i], model, tabs, mem, wake, out, trace)
    bad = 0
    for i in range(u0.size):
        bad += 0 if np.isfinite(out[i, 0]) else 1
    return bad


def run_cycles_memory_into(
    model: np.ndarray,
    tabs: np.ndarray,
    mem: np.ndarray,
    wake: np.ndarray,
    u0: np.ndarray,
    f: np.ndarray,
    a: np.ndarray,
    batch: CycleBatch,
) -> int:
    """One cycle of every swimmer with wake memory (``model``, ``tabs``:
    :meth:`solver.surrogate.model.SurrogateModel.packed`); returns the number that failed."""
    kernel = _memory_parallel if u0.size >= PARALLEL_MIN_BATCH else _memory_serial
    return kernel(u0, f, a, model, tabs, mem, wake, batch.values, batch.speed_trace)


# the kernels inline the surrogate's cycle: recompile them when it changes
depend_on(globals(), solver.surrogate.model, solver.surrogate.integrator)
