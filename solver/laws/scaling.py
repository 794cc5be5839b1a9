"""Three-dimensional scaling laws for the thrust and power of a pitching wing.

Ayancik, Zhong, Quinn, Brandes, Bart-Smith & Moored, "Scaling laws for the propulsive
performance of three-dimensional pitching propulsors" (J. Fluid Mech., 2019), extending the
2D laws of Moored & Quinn (AIAA J., 2019). With k = f c / U, St = f A / U, A* = A / c,
k* = k / (1 + 4 St^2) and the aspect ratio AR = s / c:

    C_T = T / (rho S_p f^2 A^2)     = C_T* AR / (AR + 1),  C_T* = c1 + c2 phi2* + c3 phi3*
    C_P = P / (rho S_p f^2 A^2 U)   = C_P* AR / (AR + 1),  C_P* = c4 + c5 phi5* + c6 phi6*

    phi2* = phi2 (AR + 1)/(AR + 2)                           circulatory (Theodorsen at pi k)
    phi3* = -A* (AR + 1)/AR                                  trailing-edge form drag
    phi5* = (St^2/k) gamma k*/(1 + gamma k*) (AR + 1)/(AR + 2)   separating shear layer
    phi6* = St^2 k* gamma (AR + 1)/(AR + 2)                  vortex proximity

The factor AR/(AR+1) is the added mass of a finite rectangular plate (Brennen 1982),
(AR+1)/(AR+2) is the lifting-line circulatory correction divided by it, and gamma is the
velocity induced at the mid-span trailing edge by a half-elliptic vortex ring relative to a
2D line vortex (paper, Appendix B). Sign convention: C_T* = c1 + c2 phi2* + c3 phi3* as
above (the paper prints ``c1 - c2 phi2* - c3 phi3*`` in one equation; with
phi3* = -A* (AR+1)/AR that is a sign slip).

Everything broadcasts over numpy arrays and accepts ``aspect_ratio=np.inf`` (2D limit).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numba import njit
from numpy.typing import ArrayLike
from scipy.special import ellipe, hankel2

from solver.laws.coefficients import (
    COEFF_MAX,
    DATA_DIR,
    EXPERIMENTAL,
    NUMERICAL,
    ScalingCoefficients,
    get_coefficients,
)

__all__ = [
    "COEFF_MAX",
    "CORRECTION_LEVELS",
    "DATA_DIR",
    "EXPERIMENTAL",
    "NUMERICAL",
    "CollapseReport",
    "ScalingCoefficients",
    "added_mass_factor",
    "fit_coefficients",
    "gamma",
    "get_coefficients",
    "phi2",
    "power_coefficient",
    "power_law_x",
    "power_law_x_nb",
    "scaling_terms",
    "theodorsen",
    "thrust_coefficient",
    "thrust_law",
    "thrust_law_nb",
]

#: Which 3D corrections the scaling terms include, in the order the paper adds them
#: (its section 4.2.3): the finite-span added mass only, plus the lifting-line circulatory
#: correction, plus the elliptic vortex-ring factor gamma ("full", the published laws).
CORRECTION_LEVELS = ("added_mass", "circulatory", "full")


# ------------------------------------------------------------------------------ functions
def theodorsen(kappa: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Real and imaginary parts (F, G) of Theodorsen's function C(kappa) = F + iG.

    C = H1(kappa) / (H1(kappa) + i H0(kappa)) with H_n the Hankel functions of the second
    kind (Theodorsen 1935). ``kappa`` is the reduced frequency on the half chord,
    omega b / U = pi k. C(0) = 1 and C(inf) = 1/2; G <= 0.
    """
    kappa = np.asarray(kappa, dtype=float)
    if np.any(np.isnan(kappa)) or np.any(kappa < 0):
        raise ValueError("theodorsen: kappa must be >= 0 and not NaN")
    safe = np.where((kappa > 0) & np.isfinite(kappa), kappa, 1.0)
    h1 = hankel2(1, safe)
    h0 = hankel2(0, safe)
    c = h1 / (h1 + 1j * h0)
    F = np.where(kappa == 0, 1.0, np.where(np.isinf(kappa), 0.5, c.real))
    G = np.where((kappa == 0) | np.isinf(kappa), 0.0, c.imag)
    return F, G


def phi2(k: ArrayLike) -> np.ndarray:
    """Circulatory thrust term of the 2D law, phi2(k), Theodorsen evaluated at kappa = pi k.

    phi2 = -[3F/2 + F/kappa^2 - G/(2 kappa) - (F^2 + G^2)(1/kappa^2 + 9/4)]; it tends to
    -3/16 as k -> infinity (F -> 1/2, G -> 0). ``k`` must be positive (inf allowed).
    """
    k = np.asarray(k, dtype=float)
    if np.any(~(k > 0)):
        raise ValueError("phi2: reduced frequency k must be positive")
    kappa = np.pi * k
    F, G = theodorsen(kappa)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = np.where(np.isinf(kappa), 0.0, 1.0 / kappa)
    return -(1.5 * F + F * inv**2 - 0.5 * G * inv - (F * F + G * G) * (inv**2 + 2.25))


def _ratio(aspect_ratio: np.ndarray, a: float, b: float) -> np.ndarray:
    """(AR + a)/(AR + b), equal to 1 in the 2D limit AR = inf."""
    with np.errstate(invalid="ignore"):
        r = (aspect_ratio + a) / (aspect_ratio + b)
    return np.where(np.isinf(aspect_ratio), 1.0, r)


def _check_ar(aspect_ratio: ArrayLike) -> np.ndarray:
    ar = np.asarray(aspect_ratio, dtype=float)
    if np.any(~(ar > 0)):
        raise ValueError("aspect_ratio must be positive (np.inf for the 2D limit)")
    return ar


def added_mass_factor(aspect_ratio: ArrayLike) -> np.ndarray:
    """AR/(AR+1): added mass of a finite rectangular plate relative to its 2D strip value."""
    return _ratio(_check_ar(aspect_ratio), 0.0, 1.0)


def gamma(k: ArrayLike, St: ArrayLike, aspect_ratio: ArrayLike) -> np.ndarray:
    """Elliptic vortex-ring factor gamma = (1/2)[E(m2) + E(m1)/(AR sqrt(4 k k*))].

    With q = AR sqrt(4 k k*) the semi-span over the ring's semi-minor axis, the moduli are
    m1^2 = 1 - q^2 and m2^2 = 1 - 1/q^2; scipy's ``ellipe`` takes the parameter m^2. One
    parameter is negative, and by the imaginary-modulus transformation
    E(1 - q^2) / q = E(1 - 1/q^2), so the paper's two terms are equal: the function
    evaluates the one whose parameter lies in [0, 1). gamma >= 1, -> 1 as AR -> infinity.
    """
    k = np.asarray(k, dtype=float)
    St = np.asarray(St, dtype=float)
    ar = _check_ar(aspect_ratio)
    if np.any(~(k > 0)) or np.any(~(St >= 0)):
        raise ValueError("gamma: k must be positive and St non-negative")
    k_star = k / (1.0 + 4.0 * St * St)
    with np.errstate(invalid="ignore", over="ignore"):
        q = ar * np.sqrt(4.0 * k * k_star)
    return _gamma_of_q(q)


def _gamma_of_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    big = q >= 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        g_big = ellipe(np.where(big, 1.0 - 1.0 / np.where(big, q, 1.0) ** 2, 0.0))
        g_small = ellipe(np.where(big, 0.0, 1.0 - q * q)) / np.where(big, 1.0, q)
    return np.where(big, g_big, g_small)


def scaling_terms(
    k: ArrayLike, St: ArrayLike, aspect_ratio: ArrayLike, level: str = "full"
) -> dict[str, np.ndarray]:
    """The starred scaling terms phi2*, phi3*, phi5*, phi6* at (k, St, AR).

    ``level`` chooses which 3D corrections are applied (see :data:`CORRECTION_LEVELS`):
    ``"added_mass"`` divides the 2D terms by the added-mass factor only; ``"circulatory"``
    adds the lifting-line factor AR/(AR+2) on the circulatory terms; ``"full"`` also uses
    the elliptic factor gamma in phi5 and phi6 (the published laws). A* = St/k.
    """
    if level not in CORRECTION_LEVELS:
        raise ValueError(f"level must be one of {CORRECTION_LEVELS}, got {level!r}")
    k = np.asarray(k, dtype=float)
    St = np.asarray(St, dtype=float)
    ar = _check_ar(aspect_ratio)
    if np.any(~(k > 0)):
        raise ValueError("scaling_terms: reduced frequency k must be positive")
    amplitude = St / k
    k_star = k / (1.0 + 4.0 * St * St)
    g = gamma(k, St, ar) if level == "full" else np.ones_like(k * St * ar)
    inv_am = _ratio(ar, 1.0, 0.0)  # (AR+1)/AR: undoes the added-mass factor
    circ = _ratio(ar, 1.0, 2.0) if level != "added_mass" else inv_am
    return {
        "phi2": phi2(k) * circ,
        "phi3": -amplitude * inv_am,
        "phi5": (St * St / k) * (g * k_star / (1.0 + g * k_star)) * circ,
        "phi6": St * St * k_star * g * circ,
    }


def thrust_coefficient(
    k: ArrayLike,
    amplitude: ArrayLike,
    aspect_ratio: ArrayLike,
    coeffs: ScalingCoefficients | str = NUMERICAL,
) -> np.ndarray:
    """Mean thrust coefficient C_T = T/(rho S_p f^2 A^2) from the 3D scaling law.

    C_T = [c1 + c2 phi2* + c3 phi3*] AR/(AR+1) with A* = ``amplitude`` (peak-to-peak
    trailing-edge amplitude over chord). Broadcasts; ``aspect_ratio=np.inf`` is 2D.
    """
    c = get_coefficients(coeffs)
    k = np.asarray(k, dtype=float)
    amplitude = np.asarray(amplitude, dtype=float)
    ar = _check_ar(aspect_ratio)
    if np.any(~(amplitude > 0)):
        raise ValueError("thrust_coefficient: amplitude A* must be positive")
    circ = _ratio(ar, 1.0, 2.0)
    inv_am = _ratio(ar, 1.0, 0.0)
    return thrust_law(phi2(k), amplitude, _ratio(ar, 0.0, 1.0), circ, inv_am, c.c1, c.c2, c.c3)


def thrust_law(
    phi2_value: ArrayLike,
    amplitude: ArrayLike,
    am: ArrayLike,
    circ: ArrayLike,
    inv_am: ArrayLike,
    c1: float,
    c2: float,
    c3: float,
) -> np.ndarray | float:
    """The thrust law C_T = [c1 + c2 phi2* + c3 phi3*] AR/(AR+1) from its pieces.

    ``phi2_value`` is phi2(k), ``amplitude`` A*, ``am`` = AR/(AR+1), ``circ`` =
    (AR+1)/(AR+2) and ``inv_am`` = (AR+1)/AR, so phi2* = phi2 circ and phi3* = -A* inv_am.
    This is the one place the thrust law is written: :func:`thrust_coefficient`, the cruise
    solver and (through :func:`thrust_law_nb`, the same source compiled by numba) the
    surrogate's kernels evaluate it. Broadcasts over numpy arrays.
    """
    return (c1 + c2 * phi2_value * circ - c3 * amplitude * inv_am) * am


def power_law_x(
    x: ArrayLike,
    amplitude: ArrayLike,
    g: ArrayLike,
    am: ArrayLike,
    circ: ArrayLike,
    c4: float,
    c5: float,
    c6: float,
) -> np.ndarray | float:
    """x C_P = P / (rho S_p (f c)^3 A*^2), the power law in x = 1/k = U/(f c) (finite at U = 0).

    With St = A*/x and k* = x/r2, r2 = x^2 + 4 A*^2, the law C_P = [c4 + c5 phi5* +
    c6 phi6*] AR/(AR+1) times x is am [c4 x + circ A*^2 (c5 g k*/(1 + g k*) + c6 g/r2)],
    ``g`` = gamma, ``am`` = AR/(AR+1), ``circ`` = (AR+1)/(AR+2). The surrogate's kernels
    evaluate it through :func:`power_law_x_nb` (same source, compiled); it equals
    :func:`power_coefficient` times x (tests/test_scaling.py). Broadcasts over numpy arrays.
    """
    r2 = x * x + 4.0 * amplitude * amplitude
    gks = g * x / r2  # gamma k*
    return am * (c4 * x + circ * amplitude * amplitude * (c5 * gks / (1.0 + gks) + c6 * g / r2))


#: numba twins of the laws above for compiled kernels (same source, tested equal)
thrust_law_nb = njit(cache=True, inline="always")(thrust_law)
power_law_x_nb = njit(cache=True, inline="always")(power_law_x)


def power_coefficient(
    k: ArrayLike,
    St: ArrayLike,
    aspect_ratio: ArrayLike,
    coeffs: ScalingCoefficients | str = NUMERICAL,
) -> np.ndarray:
    """Mean power coefficient C_P = P/(rho S_p f^2 A^2 U) from the 3D scaling law.

    C_P = [c4 + c5 phi5* + c6 phi6*] AR/(AR+1). Broadcasts; ``aspect_ratio=np.inf`` is 2D.
    """
    c = get_coefficients(coeffs)
    terms = scaling_terms(k, St, aspect_ratio)
    c_p_star = c.c4 + c.c5 * terms["phi5"] + c.c6 * terms["phi6"]
    return c_p_star * _ratio(np.asarray(aspect_ratio, dtype=float), 0.0, 1.0)


# --------------------------------------------------------------------------------- fitting
@dataclass(frozen=True)
class CollapseReport:
    """How well data collapse onto the scaling laws, in the dynamic-pressure form.

    Deviations are (measured - predicted) of C_T,dyn* = 2 St^2 C_T* (and of C_P,dyn*),
    divided by the largest |predicted| value of the set ("full scale", as the paper's
    +/-5 % band), plus the largest pointwise relative deviation; ``r2_*`` is the
    coefficient of determination of the linear fit in the starred (added-mass) form.
    """

    n: int
    level: str
    thrust_max_dev: float
    thrust_rms_dev: float
    power_max_dev: float
    power_rms_dev: float
    thrust_max_rel: float
    power_max_rel: float
    r2_thrust: float
    r2_power: float

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (JSON-serialisable)."""
        return asdict(self)


_RECORD_KEYS = ("k", "St", "aspect_ratio", "C_T", "C_P")


def _records_to_arrays(records: Any) -> dict[str, np.ndarray]:
    if isinstance(records, Mapping):
        cols = {key: np.asarray(records[key], dtype=float) for key in _RECORD_KEYS}
    else:
        rows = list(records)
        if not rows:
            raise ValueError("fit_coefficients: no records")
        cols = {key: np.array([float(r[key]) for r in rows]) for key in _RECORD_KEYS}
    n = cols["k"].size
    if n < 3:
        raise ValueError("fit_coefficients: need at least 3 records for 3 constants per law")
    for key, value in cols.items():
        if value.shape != (n,) or not np.all(np.isfinite(value)):
            raise ValueError(f"fit_coefficients: column {key!r} must be {n} finite values")
    return cols


def fit_coefficients(
    records: Iterable[Mapping[str, float]] | Mapping[str, ArrayLike],
    name: str = "fit",
    source: str = "",
    level: str = "full",
) -> tuple[ScalingCoefficients, CollapseReport]:
    """Least-squares fit of c1..c6 to simulated or measured mean thrust and power.

    ``records`` holds k, St, aspect_ratio, C_T and C_P (a sequence of mappings or a mapping
    of arrays). C_T* = C_T (AR+1)/AR is fitted linearly on (1, phi2*, phi3*) and C_P* on
    (1, phi5*, phi6*), the terms at the chosen correction ``level``; the report measures
    the collapse in the dynamic-pressure form.
    """
    cols = _records_to_arrays(records)
    k, St, ar = cols["k"], cols["St"], cols["aspect_ratio"]
    terms = scaling_terms(k, St, ar, level=level)
    inv_am = _ratio(ar, 1.0, 0.0)
    c_t_star = cols["C_T"] * inv_am
    c_p_star = cols["C_P"] * inv_am
    ones = np.ones_like(k)
    design_t = np.column_stack([ones, terms["phi2"], terms["phi3"]])
    design_p = np.column_stack([ones, terms["phi5"], terms["phi6"]])
    coef_t, *_ = np.linalg.lstsq(design_t, c_t_star, rcond=None)
    coef_p, *_ = np.linalg.lstsq(design_p, c_p_star, rcond=None)
    coeffs = ScalingCoefficients(*(float(v) for v in (*coef_t, *coef_p)), name=name, source=source)

    dyn = 2.0 * St * St
    report = CollapseReport(
        n=int(k.size),
        level=level,
        **_deviation("thrust", dyn * c_t_star, dyn * (design_t @ coef_t)),
        **_deviation("power", dyn * c_p_star, dyn * (design_p @ coef_p)),
        r2_thrust=_r2(c_t_star, design_t @ coef_t),
        r2_power=_r2(c_p_star, design_p @ coef_p),
    )
    return coeffs, report


def _deviation(label: str, measured: np.ndarray, predicted: np.ndarray) -> dict[str, float]:
    err = measured - predicted
    full_scale = float(np.max(np.abs(predicted)))
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = np.abs(err) / np.abs(predicted)
    return {
        f"{label}_max_dev": float(np.max(np.abs(err)) / full_scale),
        f"{label}_rms_dev": float(np.sqrt(np.mean(err * err)) / full_scale),
        f"{label}_max_rel": float(np.nanmax(rel)),
    }


def _r2(measured: np.ndarray, predicted: np.ndarray) -> float:
    ss_res = float(np.sum((measured - predicted) ** 2))
    ss_tot = float(np.sum((measured - measured.mean()) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")
