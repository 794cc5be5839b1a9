"""Cycle-mean thrust and power of every gait family: the scaling laws generalised per stroke.

The 3D laws (:mod:`solver.laws.scaling`) hold for theta0 sin(2 pi f t). For a stroke of
the same (f, A*) but another shape w(phase) (unit peak, :mod:`solver.gait`), each term
of the laws is carried over by the physics it stands for, as a ratio to the sinusoid's:

* added mass, c1 (thrust) and c4 (power): the mean of -theta theta'' = <theta'^2>, so
  R = <w'^2> / <(2 pi cos)^2> = sum_n n^2 |a_n|^2 over the harmonics a_n of w;
* circulation, c2 phi2*: Theodorsen's term per harmonic (linear theory adds harmonics
  without cross terms in the mean), sum_n n^2 |a_n|^2 phi2(n k) (AR+1)/(AR+2); the
  harmonics are kept in four groups (the fundamental, n = 2-3, 4-5, n >= 6, each at its
  weighted mean n), which for the Fourier family are its harmonics 1, 3, 5 exactly;
* the trailing-edge form drag, c3 phi3*: velocity squared times excursion,
  R3 = <w'^2 |w|> over the sinusoid's;
* the large-amplitude power terms from the stroke's own velocities: the separating shear
  layer c5 phi5* (velocity cubed, R5 = <|w'|^3>) and vortex proximity c6 phi6* (fourth
  power, R6 = <w'^4>), each over the sinusoid's.

What this theory does not fix is identified from BEM runs (``swimenv fit-gait``): one
factor eps_i per term and family scales the term's departure from the sinusoid,
c_i [R_i + eps_i (R_i - 1)] (for phi2*: c2 [(1 + eps2) sum_j W_j phi2(m_j k) - eps2 phi2(k)]),
so every stroke at its sine shape is the law of today whatever eps (S = 0, b3 = b5 = 0).

The intermittent family is a burst and a coast: within its cycle 1/f the wing pitches one
sinusoid at f_b = f / duty, then coasts at theta = 0 with no thrust, only drag. The burst
is the sinusoid's law at f_b with its constants scaled by 1 + eps_i (1/duty - 1) (a burst
starts into the wake the last burst left and that the coast let drift away: the BEM gives
eps); the coast is M dU/dt = -D(U), solved exactly. At duty 1 it is the sinusoid.

Shipped (``solver/data/gait_coefficients.json``): the shaped family's factors fitted to the
rl preset; the Fourier and intermittent families keep the theory (factors 0), since rl
does not resolve them in time (``training.study.fit_gait.FIT_ON_RL``). On time-resolved
BEM runs the theory alone gives the strokes' ratios to the sinusoid to within 1-5 % in
power and 0-19 % in thrust (coarse mesh, 64 steps a cycle, AR 2, k 1/3), and within
-12..+16 % of the paper level on the cases of ``benchmarks/results/gait_rl_paper.json``.

The per-stroke descriptors are tabulated over each family's shape box (linear in S, the
duty; bilinear in b3, b5, with the sine shape on a node) so that the compiled kernels get
them in a few operations per cycle; :func:`gait_constants` evaluates those same tables.
"""

from __future__ import annotations

import json
from functools import cache, lru_cache
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from solver.gait import Gait, GaitFamily, get_family
from solver.laws.coefficients import DATA_DIR, ScalingCoefficients, get_coefficients
from solver.laws.gait_harmonics import HARMONICS, harmonic_table, harmonic_table_error
from solver.surrogate.integrator import (
    F_W3,
    F_X3,
    G_K1,
    G_K3,
    G_K4,
    G_K5,
    G_K6,
    G_W0,
    G_X1,
    N_FOLDED_135,
    N_FOLDED_COEFFS,
    N_GAIT_COEFFS,
)

__all__ = [
    "CODES",
    "DESCRIPTORS",
    "EPS_NAMES",
    "N_EPS",
    "POWER_EPS",
    "THRUST_EPS",
    "GAIT_DATA",
    "N_GAIT_COEFFS",
    "descriptors",
    "family_pack",
    "folded_135",
    "folded_constants",
    "gait_constants",
    "HARMONICS",
    "harmonic_table",
    "harmonic_table_error",
    "harmonics_of",
    "load_corrections",
    "surrogate_families",
]

#: Family codes of the packed family vector (slot 0): the kernels branch on them.
CODES = {"sine": 0, "shaped": 1, "fourier": 2, "intermittent": 3}
#: Descriptor columns of a stroke: R, the four harmonic-group weights W0..W3 (sum R),
#: the reciprocal harmonic numbers 1/m of groups 1..3, R3, R5, R6.
DESCRIPTORS = ("R", "W0", "W1", "W2", "W3", "X1", "X2", "X3", "R3", "R5", "R6")
_D = {name: j for j, name in enumerate(DESCRIPTORS)}
#: Names of the fitted factors: eps_i and alpha_i scale law term i's departure from the
#: sinusoid by eps_i + alpha_i A* (i = 1..6: c1..c6); eps7 adds the shear-layer moment
#: R5 - 1 to the thrust's added-mass term, eps8 and eps9 add R5 - 1 and R6 - 1 to the
#: power's c4 term (strokes only: the burst has no such moments of its own).
EPS_NAMES = (
    *(f"eps{i}" for i in range(1, 7)),
    *(f"alpha{i}" for i in range(1, 7)),
    "eps7",
    "eps8",
    "eps9",
)
N_EPS = len(EPS_NAMES)
#: The factors of each law (indices into EPS_NAMES): thrust, power.
THRUST_EPS = (0, 1, 2, 6, 7, 8, 12)
POWER_EPS = (3, 4, 5, 9, 10, 11, 13, 14)
#: The shipped fit (``swimenv fit-gait`` writes it).
GAIT_DATA = DATA_DIR / "gait_coefficients.json"
#: Table nodes over each shape box: S in [0, 4]; b3, b5 in [-0.5, 0.5] (odd, so 0 is a
#: node); the duty needs none (the burst is the sinusoid's law).
TABLE_NODES = {"shaped": (161,), "fourier": (41, 41)}
#: Samples per cycle of the descriptor means: exact for the Fourier family's trigonometric
#: polynomials, spectrally accurate for the (analytic) shaped stroke.
SAMPLES = 4096
#: Harmonic groups (first and last n of each; the last group is open-ended).
GROUPS = ((1, 1), (2, 3), (4, 5), (6, SAMPLES // 2 - 1))
# header of the packed family vector: code, width, table grid sizes n0, n1 and boxes
# (lo0, hi0, lo1, hi1), eps1..6, then the action box of the shape (alo0, ahi0, alo1, ahi1)
_H_CODE, _H_WIDTH, _H_N0, _H_N1, _H_LO0, _H_HI0, _H_LO1, _H_HI1, _H_EPS = range(9)
H_ACTION = _H_EPS + 15
#: where the harmonic table (:func:`harmonic_table`) starts in the pack, and its size
H_HARM = H_ACTION + 4
HEADER = H_HARM + 2


def _means(w: np.ndarray, w1: np.ndarray) -> np.ndarray:
    """<w'^2>, <w'^2 |w|>, <|w'|^3>, <w'^4> of samples of a stroke and its phase rate."""
    r2 = w1 * w1
    return np.array([np.mean(r2), np.mean(r2 * np.abs(w)), np.mean(r2 * np.abs(w1)),
                     np.mean(r2 * r2)])  # fmt: skip


@lru_cache(maxsize=1)
def _sine_means() -> np.ndarray:
    """The sinusoid's :func:`_means` on the same samples: the ratios are then exactly 1 at
    every family's sine shape (|w| and |w'| have kinks, whose sampled means are only
    second-order accurate; the same samples cancel that error in the ratio)."""
    x = 2.0 * np.pi * np.arange(SAMPLES) / SAMPLES
    return _means(np.sin(x), 2.0 * np.pi * np.cos(x))


def surrogate_families() -> tuple[str, ...]:
    """The gait families the surrogate runs (all of :data:`solver.gait.FAMILIES`)."""
    return tuple(CODES)


def descriptors(gait: Gait) -> np.ndarray:
    """The stroke's descriptors (:data:`DESCRIPTORS`) from its waveform, sampled.

    The intermittent family's are those of its burst over the whole cycle (reported for
    reference: its law is the burst's sinusoid, not these)."""
    phase = np.arange(SAMPLES) / SAMPLES
    w, w1, _ = gait.waveform(phase)
    out = np.empty(len(DESCRIPTORS))
    out[_D["R"]], out[_D["R3"]], out[_D["R5"]], out[_D["R6"]] = _means(w, w1) / _sine_means()
    amp = np.abs(np.fft.rfft(w))[1 : SAMPLES // 2] * (2.0 / SAMPLES)
    n = np.arange(1, amp.size + 1)
    weight = (n * amp) ** 2
    for j, (lo, hi) in enumerate(GROUPS):
        sel = slice(lo - 1, hi)
        wj = float(np.sum(weight[sel]))
        out[_D["W0"] + j] = wj
        if j:
            m = float(np.sum(n[sel] * weight[sel]) / wj) if wj > 0 else 0.5 * (lo + hi)
            out[_D["X1"] + j - 1] = 1.0 / m
    return out


def _fourier_rows(b3: float, b5: np.ndarray) -> np.ndarray:
    """Descriptors of the Fourier strokes (b3, b5[i]), one row each, vectorised: the
    harmonics 1, 3, 5 in groups 0-2 in closed form, n^2 b_n^2 / peak^2; the peak is the
    largest sample (the quarter cycle is a node: exactly 1 for the sinusoid; elsewhere
    within ~1e-6 of the Newton-refined peak of :func:`solver.gait.fourier_peak`)."""
    x = 2.0 * np.pi * np.arange(SAMPLES) / SAMPLES
    b5 = np.asarray(b5, dtype=float)[:, None]
    w = np.sin(x) + b3 * np.sin(3 * x) + b5 * np.sin(5 * x)
    w1 = 2.0 * np.pi * (np.cos(x) + 3 * b3 * np.cos(3 * x) + 5 * b5 * np.cos(5 * x))
    peak = np.max(np.abs(w), axis=1, keepdims=True)
    w, w1 = w / peak, w1 / peak
    r2 = w1 * w1
    means = np.stack([np.mean(r2, axis=1), np.mean(r2 * np.abs(w), axis=1),
                      np.mean(r2 * np.abs(w1), axis=1), np.mean(r2 * r2, axis=1)])  # fmt: skip
    ratios = means / _sine_means()[:, None]
    out = np.zeros((b5.shape[0], len(DESCRIPTORS)))
    weights = np.column_stack([np.ones_like(b5[:, 0]), np.full_like(b5[:, 0], 9 * b3 * b3),
                               25 * b5[:, 0] ** 2]) / peak**2  # fmt: skip
    out[:, _D["W0"] : _D["W0"] + 3] = weights
    out[:, _D["R"]] = weights.sum(axis=1)  # = ratios[0] (Parseval), here exactly
    out[:, _D["X1"] : _D["X1"] + 3] = (1.0 / 3.0, 1.0 / 5.0, 1.0 / 7.0)
    out[:, _D["R3"]], out[:, _D["R5"]], out[:, _D["R6"]] = ratios[1], ratios[2], ratios[3]
    return out


@cache
def _table(family: str) -> np.ndarray:
    """Descriptors on the family's shape grid: (n0, n1, len(DESCRIPTORS))."""
    fam = get_family(family)
    if family == "shaped":
        (n0,) = TABLE_NODES[family]
        grid = np.linspace(*fam.shape[0].box, n0)
        rows = [descriptors(fam.gait(1.0, 0.5, float(s))) for s in grid]
        return np.array(rows)[:, None, :]
    if family == "fourier":
        n0, n1 = TABLE_NODES[family]
        g3 = np.linspace(*fam.shape[0].box, n0)
        g5 = np.linspace(*fam.shape[1].box, n1)
        return np.array([_fourier_rows(b3, g5) for b3 in g3])
    return np.zeros((0, 0, len(DESCRIPTORS)))


def _check_fold(family: str, table: np.ndarray) -> None:
    """The folded kernels read groups 1 and 2 as the harmonics 3 and 5: true of every odd
    stroke (no even harmonics); RuntimeError if a group with weight says otherwise."""
    for d, n in (("1", 3), ("2", 5)):
        w, x = table[..., _D["W" + d]], table[..., _D["X" + d]]
        off = (w > 1e-12 * table[..., _D["R"]]) & (np.abs(x * n - 1.0) > 1e-12)
        if np.any(off):
            raise RuntimeError(f"the {family} stroke's harmonic group {d} is not n = {n}")


def load_corrections(path: str | Path | None = None) -> dict[str, np.ndarray]:
    """The fitted factors eps1..eps6 of each family ({} entries: zeros, pure theory).

    ``path`` defaults to the shipped :data:`GAIT_DATA`; a missing default file means no
    fit yet (zeros). ValueError for a file whose factors are not six finite numbers."""
    p = GAIT_DATA if path is None else Path(path)
    if not p.exists():
        if path is not None:
            raise FileNotFoundError(f"gait corrections file not found: {p}")
        return {}
    data = json.loads(p.read_text())
    out = {}
    for family, entry in data.get("families", {}).items():
        get_family(family)
        eps = np.array([float(entry["eps"].get(name, 0.0)) for name in EPS_NAMES])
        if not np.all(np.isfinite(eps)) or np.any(np.abs(eps) > 1000):
            raise ValueError(f"gait corrections of {family!r} must be finite and |eps| <= 1000")
        out[family] = eps
    return out


def family_pack(
    family: str | GaitFamily, corrections: dict[str, np.ndarray] | None = None
) -> np.ndarray:
    """The family as the kernels take it: a float64 vector of a header (code, action width,
    table grid sizes and boxes, eps1..eps6, the shape's action box) and the flattened
    descriptor table.

    ``family`` may carry a narrower action box than the shipped family (an env's
    ``shape_range``); ValueError, naming the box, if it reaches outside the box the tables
    and the fit cover. ``corrections`` defaults to :func:`load_corrections`."""
    fam = get_family(family)
    base = get_family(fam.name)
    for p, q in zip(fam.shape, base.shape, strict=True):
        if not (q.box[0] <= p.box[0] <= p.box[1] <= q.box[1]):
            raise ValueError(
                f"the surrogate runs the {fam.name} gait's {p.name} in [{q.box[0]:g}, "
                f"{q.box[1]:g}] (the box its laws were fitted on), got the range {p.box}"
            )
    eps = (load_corrections() if corrections is None else corrections).get(fam.name)
    table = _table(fam.name)
    _check_fold(fam.name, table)
    harm = harmonic_table()
    head = np.zeros(HEADER)
    head[H_HARM], head[H_HARM + 1] = HEADER + table.size, harm.size
    head[_H_CODE], head[_H_WIDTH] = CODES[fam.name], fam.width
    head[_H_N0], head[_H_N1] = table.shape[0], table.shape[1]
    for j, (p, q) in enumerate(zip(fam.shape, base.shape, strict=True)):
        head[_H_LO0 + 2 * j], head[_H_HI0 + 2 * j] = q.box
        head[H_ACTION + 2 * j], head[H_ACTION + 2 * j + 1] = p.box
    head[_H_EPS:H_ACTION] = 0.0 if eps is None else eps
    return np.concatenate([head, table.reshape(-1), harm])


@nb.njit(cache=True, inline="always")
def harmonics_of(pack):
    """The harmonic table inside a packed family (a view)."""
    off = int(pack[H_HARM])
    return pack[off : off + int(pack[H_HARM + 1])]


@nb.njit(cache=True, inline="always")
def _node(v, lo, hi, n):
    """(cell index, weight of the next node) of v on n uniform nodes over [lo, hi]."""
    s = (v - lo) / (hi - lo) * (n - 1)
    j = int(s)
    if j >= n - 1:
        j = n - 2
    if j < 0:
        j = 0
    return j, s - j


@nb.njit(cache=True, inline="always")
def _cell(pack, s0, s1):
    """(j0, t0, j1, t1, n1): the table cell of shape (s0, s1) and the weights in it."""
    n0, n1 = int(pack[_H_N0]), int(pack[_H_N1])
    j0, t0 = _node(s0, pack[_H_LO0], pack[_H_HI0], n0)
    if n1 == 1:
        return j0, t0, 0, 0.0, n1
    j1, t1 = _node(s1, pack[_H_LO1], pack[_H_HI1], n1)
    return j0, t0, j1, t1, n1


@nb.njit(cache=True, inline="always")
def _col(pack, d, cell):
    """Descriptor column ``d`` interpolated in ``cell`` (bilinear; linear for one shape
    parameter, whose t1 is 0; a node is exact)."""
    j0, t0, j1, t1, n1 = cell
    nd = 11
    base = HEADER + d
    v00 = pack[base + (j0 * n1 + j1) * nd]
    if t0 == 0.0 and t1 == 0.0:
        return v00
    v10 = pack[base + ((j0 + 1) * n1 + j1) * nd]
    if t1 == 0.0:
        return v00 * (1.0 - t0) + v10 * t0
    v01 = pack[base + (j0 * n1 + j1 + 1) * nd]
    v11 = pack[base + ((j0 + 1) * n1 + j1 + 1) * nd]
    lo = v00 * (1.0 - t1) + v01 * t1
    hi = v10 * (1.0 - t1) + v11 * t1
    return lo * (1.0 - t0) + hi * t0


@nb.njit(cache=True)
def descriptor_row(pack, s0, s1):
    """The stroke's descriptors (:data:`DESCRIPTORS`) at shape (s0, s1), interpolated in
    the packed table (linear in s0 for one shape parameter, bilinear for two)."""
    cell = _cell(pack, s0, s1)
    out = np.empty(11)
    for d in range(11):
        out[d] = _col(pack, d, cell)
    return out


@nb.njit(cache=True, inline="always")
def _factors(pack, a):
    """eps_i + alpha_i A* of the six law terms (a tuple)."""
    e = pack[_H_EPS : _H_EPS + 15]
    return (
        e[0] + e[6] * a,
        e[1] + e[7] * a,
        e[2] + e[8] * a,
        e[3] + e[9] * a,
        e[4] + e[10] * a,
        e[5] + e[11] * a,
    )


@nb.njit(cache=True)
def stroke_constants(pack, c, a, s0, s1):
    """The gait-coefficient tuple (``N_GAIT_COEFFS``, slots ``G_*``) of a shaped or Fourier
    stroke of amplitude A* ``a`` at shape (s0, s1) for law constants ``c`` (c1..c6)."""
    # column by column, no array: this runs once per swimmer and cycle in the env's step
    cell = _cell(pack, s0, s1)
    e = pack[_H_EPS : _H_EPS + 15]
    f1, f2, f3, f4, f5, f6 = _factors(pack, a)
    r, r3, r5, r6 = (
        _col(pack, 0, cell),
        _col(pack, 8, cell),
        _col(pack, 9, cell),
        _col(pack, 10, cell),
    )
    k1 = c[0] * (r + f1 * (r - 1.0) + e[12] * (r5 - 1.0))
    k3 = c[2] * (r3 + f3 * (r3 - 1.0))
    k4 = c[3] * (r + f4 * (r - 1.0) + e[13] * (r5 - 1.0) + e[14] * (r6 - 1.0))
    k5 = c[4] * (r5 + f5 * (r5 - 1.0))
    k6 = c[5] * (r6 + f6 * (r6 - 1.0))
    scale = c[1] * (1.0 + f2)
    w0 = scale * _col(pack, 1, cell) - c[1] * f2
    return (
        k1,
        k3,
        k4,
        k5,
        k6,
        w0,
        scale * _col(pack, 2, cell),
        scale * _col(pack, 3, cell),
        scale * _col(pack, 4, cell),
        _col(pack, 5, cell),
        _col(pack, 6, cell),
        _col(pack, 7, cell),
    )


@nb.njit(cache=True, inline="always")
def folded_constants(gt):
    """A stroke's ``N_GAIT_COEFFS`` tuple as the ``N_FOLDED_COEFFS`` one the kernels read
    with the harmonic table: the K slots, W0..W3 and 1/m of group 3 (groups 1 and 2 are
    the harmonics 3 and 5: checked when the family is packed)."""
    return (gt[0], gt[1], gt[2], gt[3], gt[4], gt[5], gt[6], gt[7], gt[8], gt[G_X1 + 2])


@nb.njit(cache=True, inline="always")
def folded_135(gt):
    """:func:`folded_constants` of a stroke without harmonics beyond the fifth (the
    Fourier family's): the K slots and W0..W2 (``N_FOLDED_135``)."""
    return (gt[0], gt[1], gt[2], gt[3], gt[4], gt[5], gt[6], gt[7])


@nb.njit(cache=True)
def burst_constants(pack, c, a, duty):
    """The burst's law constants at amplitude A* ``a``: c_i (1 + (eps_i + alpha_i A*)
    (1/duty - 1))."""
    x = 1.0 / duty - 1.0
    f1, f2, f3, f4, f5, f6 = _factors(pack, a)
    return (
        c[0] * (1.0 + f1 * x),
        c[1] * (1.0 + f2 * x),
        c[2] * (1.0 + f3 * x),
        c[3] * (1.0 + f4 * x),
        c[4] * (1.0 + f5 * x),
        c[5] * (1.0 + f6 * x),
    )


def check_shape(family: GaitFamily, shape: Any) -> np.ndarray:
    """Shape parameters (n, n_shape) inside the family's action box, as float64; ValueError
    naming the box (the surrogate's tables and fit cover the box, not the wider limits)."""
    arr = np.asarray(shape, dtype=float)
    if not family.shape:  # (n, 0): only the number of rows counts
        return np.zeros((arr.shape[0] if arr.ndim else 1, 0))
    arr = arr.reshape(-1, len(family.shape))
    for j, p in enumerate(family.shape):
        col = arr[:, j]
        if not np.all(np.isfinite(col)) or np.any(col < p.box[0]) or np.any(col > p.box[1]):
            raise ValueError(
                f"the surrogate runs the {family.name} gait's {p.name} in "
                f"[{p.box[0]:g}, {p.box[1]:g}] (the action box it was fitted on), got "
                f"{col.tolist()}"
            )
    return arr


def gait_constants(
    gait: Gait,
    coeffs: ScalingCoefficients | str = "numerical",
    corrections: dict[str, np.ndarray] | None = None,
) -> tuple[float, ...]:
    """The constants the surrogate's kernel uses for ``gait``: c1..c6 for the sinusoid,
    the burst's scaled c1..c6 for the intermittent family, else the ``N_GAIT_COEFFS``
    tuple (slots ``G_*`` of :mod:`solver.surrogate.integrator`)."""
    fam = get_family(gait.family)
    c = get_coefficients(coeffs).as_array()
    if fam.name == "sine":
        return tuple(float(v) for v in c)
    shape = check_shape(fam, [gait.shape])[0]
    pack = family_pack(fam, corrections)
    if fam.name == "intermittent":
        return burst_constants(pack, c, gait.amplitude, shape[0])
    s1 = shape[1] if shape.size > 1 else 0.0
    return stroke_constants(pack, c, gait.amplitude, shape[0], s1)


# slot names for callers that read the tuple (kept here beside the physics they encode)
SLOTS = {"K1": G_K1, "K3": G_K3, "K4": G_K4, "K5": G_K5, "K6": G_K6, "W0": G_W0, "X1": G_X1}
assert N_GAIT_COEFFS == 12 and (N_FOLDED_COEFFS, N_FOLDED_135) == (10, 8)
assert (F_W3, F_X3) == (8, 9)
