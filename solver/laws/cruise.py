"""Self-propelled cruise predicted by the 3D scaling laws, and the least-power gait.

At cruise the cycle-mean thrust balances the body drag D = 1/2 rho Li S_p U^2. Dividing
by 1/2 rho S_p U^2 gives 2 St^2 C_T(k, A*, AR) = Li with St = k A*: the cruise reduced
frequency depends on (A*, AR, Li) only, so U = f c / k is proportional to f.

At a fixed speed U the drag is fixed, so the power P = D U / eta is least where the
propulsive efficiency eta = C_T / C_P is highest; eta at cruise is a function of A* alone
(for given AR and Li), and the frequency follows as f = k(A*) U / c. The least-power gait
is therefore a one-dimensional search over the amplitudes whose frequency lies inside the
frequency bounds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq, minimize_scalar

from solver import validate
from solver.laws.scaling import (
    NUMERICAL,
    ScalingCoefficients,
    added_mass_factor,
    gamma,
    get_coefficients,
    phi2,
    power_coefficient,
    thrust_coefficient,
    thrust_law,
)
from solver.nondim import body_drag, planform_area, power_scale

__all__ = [
    "Cruise",
    "Gait",
    "cruise",
    "cruise_reduced_frequency",
    "optimal_gait",
    "speed_range",
    "start_speed",
]

#: Search interval for the cruise reduced frequency. The paper's cruise values lie in
#: 0.27 <= k <= 1.35; the bracket is two decades wider on each side.
K_MIN, K_MAX = 1e-3, 1e3
_K_SCAN = np.geomspace(K_MIN, K_MAX, 601)


@dataclass(frozen=True)
class Cruise:
    """Cruise state predicted by the scaling laws for one (AR, A*, Li)."""

    aspect_ratio: float
    amplitude: float
    lighthill: float
    k: float
    St: float
    k_star: float
    gamma: float
    C_T: float
    C_P: float
    efficiency: float
    coefficients: str

    def speed(self, frequency: ArrayLike, chord: float = 0.1) -> np.ndarray | float:
        """Cruise speed U = f c / k [m/s] at pitching frequency ``frequency`` [Hz]."""
        return np.asarray(frequency, dtype=float) * chord / self.k

    def power(self, frequency: ArrayLike, chord: float = 0.1, density: float = 1000.0):
        """Cycle-mean power P = rho S_p f^2 A^2 U C_P [W] at cruise (S_p = AR c^2)."""
        f = np.asarray(frequency, dtype=float)
        s_p = planform_area(self.aspect_ratio, chord)
        return power_scale(density, s_p, f, self.amplitude * chord, self.speed(f, chord)) * self.C_P


@dataclass(frozen=True)
class Gait:
    """A pitching gait and its cruise performance per the scaling laws.

    ``active_bound`` names the constraint the optimum sits on: ``"amplitude_min"``,
    ``"amplitude_max"``, ``"frequency_min"``, ``"frequency_max"``, or ``None`` when the
    optimum is interior (efficiency has a local maximum in amplitude).
    """

    frequency: float
    amplitude: float
    speed: float
    power: float
    efficiency: float
    k: float
    St: float
    active_bound: str | None


def _validate(aspect_ratio: float, lighthill: float) -> None:
    # AR = inf is the 2D limit, so aspect_ratio is checked by hand (validate wants finite)
    if not (aspect_ratio > 0):
        raise ValueError(f"aspect_ratio must be positive, got {aspect_ratio!r}")
    validate.positive("lighthill", lighthill)


def _validate_amplitude(amplitude: np.ndarray) -> None:
    # theta0 = asin(A*/2) requires A* <= 2.
    if np.any(~((amplitude > 0) & (amplitude <= 2))):
        raise ValueError("amplitude A* must lie in (0, 2] (theta0 = asin(A*/2))")


def cruise_reduced_frequency(
    aspect_ratio: float,
    amplitude: ArrayLike,
    lighthill: float,
    coeffs: ScalingCoefficients | str = NUMERICAL,
) -> np.ndarray:
    """Cruise reduced frequency k solving 2 (k A*)^2 C_T(k, A*, AR) = Li, per amplitude.

    The root reached by a swimmer accelerating from rest (k = inf) is taken: the largest k
    at which the residual changes sign, bracketed on a log scan of [1e-3, 1e3] and refined
    with Brent's method. Raises ValueError when thrust never balances drag in the bracket.
    """
    _validate(aspect_ratio, lighthill)
    c = get_coefficients(coeffs)
    amps = np.atleast_1d(np.asarray(amplitude, dtype=float))
    _validate_amplitude(amps)
    am = float(added_mass_factor(aspect_ratio))
    circ = 1.0 if np.isinf(aspect_ratio) else (aspect_ratio + 1) / (aspect_ratio + 2)
    inv_am = 1.0 / am
    phi2_scan = phi2(_K_SCAN)

    def residual_scan(a: float) -> np.ndarray:
        c_t = thrust_law(phi2_scan, a, am, circ, inv_am, c.c1, c.c2, c.c3)
        return 2.0 * (_K_SCAN * a) ** 2 * c_t - lighthill

    out = np.empty_like(amps)
    for i, a in enumerate(amps.ravel()):
        res = residual_scan(a)
        # sign changes from - (below) to + (above), scanning down from k = K_MAX
        up = np.nonzero((res[:-1] < 0) & (res[1:] >= 0))[0]
        if res[-1] < 0 or up.size == 0:
            raise ValueError(
                f"no cruise for AR={aspect_ratio}, A*={a}, Li={lighthill} with "
                f"coefficients {c.name!r}: thrust never balances drag for k in "
                f"[{K_MIN}, {K_MAX}]"
            )
        j = up[-1]

        def residual(k: float, a: float = a) -> float:
            return float(2.0 * (k * a) ** 2 * thrust_coefficient(k, a, aspect_ratio, c) - lighthill)

        out.flat[i] = brentq(residual, _K_SCAN[j], _K_SCAN[j + 1], xtol=1e-14, rtol=1e-12)
    return out.reshape(np.shape(amplitude)) if np.ndim(amplitude) else out[0]


def cruise(
    aspect_ratio: float,
    amplitude: float,
    lighthill: float,
    coeffs: ScalingCoefficients | str = NUMERICAL,
) -> Cruise:
    """Cruise state (k, St, k*, gamma, C_T, C_P, efficiency) of a self-propelled swimmer.

    Solves the thrust-drag balance 2 St^2 C_T = Li of the scaling laws for a wing of aspect
    ratio ``aspect_ratio`` pitching with peak-to-peak amplitude ``amplitude`` (A*) against
    a body of Lighthill number ``lighthill``. Use :meth:`Cruise.speed` for U at a frequency.
    """
    c = get_coefficients(coeffs)
    k = float(cruise_reduced_frequency(aspect_ratio, float(amplitude), lighthill, c))
    St = k * amplitude
    c_t = float(thrust_coefficient(k, amplitude, aspect_ratio, c))
    c_p = float(power_coefficient(k, St, aspect_ratio, c))
    return Cruise(
        aspect_ratio=float(aspect_ratio),
        amplitude=float(amplitude),
        lighthill=float(lighthill),
        k=k,
        St=St,
        k_star=k / (1 + 4 * St * St),
        gamma=float(gamma(k, St, aspect_ratio)),
        C_T=c_t,
        C_P=c_p,
        efficiency=c_t / c_p,
        coefficients=c.name,
    )


#: Smallest Lighthill number used for a start speed: Li = 0 (no drag) has no cruise state,
#: so a drag-free BEM run starts at the cruise of a nearly drag-free body instead.
START_SPEED_MIN_LIGHTHILL = 1e-6


def start_speed(
    aspect_ratio: float,
    amplitude: float,
    lighthill: float,
    frequency: float,
    chord: float = 0.1,
    coeffs: ScalingCoefficients | str = NUMERICAL,
) -> float:
    """Scaling-law cruise speed U [m/s] for gait (f, A*): the start speed of a BEM run.

    Starting a self-propelled panel-method run at the law's cruise speed shortens its
    transient to cruise; ``lighthill`` is floored at :data:`START_SPEED_MIN_LIGHTHILL`.
    """
    c = cruise(aspect_ratio, amplitude, max(lighthill, START_SPEED_MIN_LIGHTHILL), coeffs)
    return float(c.speed(frequency, chord))


def _check_bounds(bounds) -> tuple[float, float, float, float]:
    try:
        f_pair, a_pair = bounds
    except (TypeError, ValueError) as exc:
        raise ValueError("bounds must be ((f_min, f_max), (A_min, A_max))") from exc
    f_lo, f_hi = validate.interval("frequency bounds (f_min, f_max)", f_pair, 0.0, np.inf)
    a_lo, a_hi = validate.interval("amplitude bounds (A_min, A_max)", a_pair, 0.0, 2.0)
    return f_lo, f_hi, a_lo, a_hi


def speed_range(
    aspect_ratio: float,
    lighthill: float,
    chord: float = 0.1,
    bounds=((0.5, 2.5), (0.2, 0.6)),
    coeffs: ScalingCoefficients | str = NUMERICAL,
    n: int = 129,
) -> tuple[float, float]:
    """Slowest and fastest cruise speeds [m/s] reachable with gaits inside ``bounds``.

    U = f c / k(A*) is largest at the top frequency and the amplitude of least cruise k,
    smallest at the bottom frequency and the amplitude of largest k (A* sampled on ``n``
    points).
    """
    f_lo, f_hi, a_lo, a_hi = _check_bounds(bounds)
    ks = cruise_reduced_frequency(aspect_ratio, np.linspace(a_lo, a_hi, n), lighthill, coeffs)
    return f_lo * chord / float(ks.max()), f_hi * chord / float(ks.min())


def optimal_gait(
    target_speed: float,
    aspect_ratio: float,
    lighthill: float,
    chord: float = 0.1,
    bounds=((0.5, 2.5), (0.2, 0.6)),
    coeffs: ScalingCoefficients | str = NUMERICAL,
    density: float = 1000.0,
    n: int = 129,
) -> Gait:
    """The gait inside ``bounds`` that cruises at ``target_speed`` with the least power.

    ``bounds = ((f_min, f_max), (A_min, A_max))`` in Hz and A*. Along the cruise family
    f(A*) = k(A*) U / c the efficiency eta(A*) is maximised over the amplitudes whose f is
    in bounds: a scan of ``n`` amplitudes, the ends of the feasible intervals solved where
    f meets a frequency bound, and interior maxima refined by bounded Brent search.
    Raises ValueError when no gait in the bounds cruises at the target.
    """
    validate.positive("target_speed", target_speed)
    f_lo, f_hi, a_lo, a_hi = _check_bounds(bounds)
    c = get_coefficients(coeffs)
    U = float(target_speed)

    def k_of(a: float) -> float:
        return float(cruise_reduced_frequency(aspect_ratio, a, lighthill, c))

    def eta_of(a: float) -> float:
        k = k_of(a)
        return float(
            thrust_coefficient(k, a, aspect_ratio, c) / power_coefficient(k, k * a, aspect_ratio, c)
        )

    amps = np.linspace(a_lo, a_hi, n) if a_hi > a_lo else np.array([a_lo])
    ks = cruise_reduced_frequency(aspect_ratio, amps, lighthill, c)
    freqs = ks * U / chord
    feasible = (freqs >= f_lo) & (freqs <= f_hi)

    candidates: list[tuple[float, str | None]] = []
    for i, a in enumerate(amps):
        if feasible[i] and i in (0, amps.size - 1):
            candidates.append((a, "amplitude_min" if i == 0 else "amplitude_max"))
    # where the frequency leaves the bounds between two scan points, solve f(A*) = bound
    for i in range(amps.size - 1):
        for f_bound, label in ((f_lo, "frequency_min"), (f_hi, "frequency_max")):
            g0, g1 = freqs[i] - f_bound, freqs[i + 1] - f_bound
            if g0 * g1 < 0:
                root = brentq(lambda a, fb=f_bound: k_of(a) * U / chord - fb, amps[i], amps[i + 1])
                candidates.append((root, label))
    if not candidates and not feasible.any():
        lo, hi = speed_range(aspect_ratio, lighthill, chord, bounds, c)
        raise ValueError(
            f"target_speed {U:.4g} m/s cannot be held at cruise inside bounds {bounds}: "
            f"reachable cruise speeds are {lo:.4g} to {hi:.4g} m/s"
        )
    # interior maxima of efficiency on the scan, refined
    etas = np.array(
        [
            float(
                thrust_coefficient(k, a, aspect_ratio, c)
                / power_coefficient(k, k * a, aspect_ratio, c)
            )
            for k, a in zip(ks, amps, strict=True)
        ]
    )
    for i in range(1, amps.size - 1):
        if feasible[i] and etas[i] >= etas[i - 1] and etas[i] >= etas[i + 1]:
            res = minimize_scalar(
                lambda a: -eta_of(a),
                bounds=(amps[i - 1], amps[i + 1]),
                method="bounded",
                options={"xatol": 1e-10},
            )
            a_opt = float(res.x)
            if f_lo <= k_of(a_opt) * U / chord <= f_hi:
                candidates.append((a_opt, None))

    best_a, best_bound = max(candidates, key=lambda cand: eta_of(cand[0]))
    k = k_of(best_a)
    St = k * best_a
    eta = eta_of(best_a)
    drag_power = body_drag(density, lighthill, planform_area(aspect_ratio, chord), U) * U
    return Gait(
        # the root solve can land a few ulps outside a frequency bound: clip onto it
        frequency=min(max(k * U / chord, f_lo), f_hi),
        amplitude=float(best_a),
        speed=U,
        power=drag_power / eta,
        efficiency=eta,
        k=k,
        St=St,
        active_bound=best_bound,
    )
