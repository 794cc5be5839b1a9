"""The gait as data: pitch waveform families, their parameter boxes and descriptors.

A gait is one pitching cycle of frequency f [Hz] and peak-to-peak trailing-edge amplitude
A* = A/c (peak pitch theta0 = asin(A*/2)), of a shape chosen by its family:

* ``sine``: theta0 sin(2 pi f t), the steady sinusoid (bit for bit the panel method's
  :class:`solver.panel.kinematics.SinusoidalPitch`).
* ``shaped``: theta0 tanh(S sin(2 pi f t)) / tanh(S), the one-parameter family of Van Buren,
  Floryan, Quinn and Smits (2017) from the sinusoid (S -> 0, included: S = 0 is evaluated
  as the sinusoid) toward a square-like stroke (S = 4: 94 % of the cycle above half the peak).
* ``fourier``: odd harmonics 1, 3, 5, theta0 [sin x + b3 sin 3x + b5 sin 5x] / M with
  x = 2 pi f t and M the peak of the bracket, found numerically (a grid of the quarter
  cycle, to which the peak is confined by the half-wave symmetry, refined by Newton steps).
* ``intermittent``: burst and coast. Within a cycle of period 1/f the wing pitches one whole
  sine period compressed into duty/f (pitching frequency f/duty) and coasts at theta = 0
  for the rest. theta is continuous (zero at both ends of the burst) and so is the pitch
  acceleration (zero there); the rate jumps between 2 pi theta0 f/duty and 0 at the burst's
  ends, as today's sine cycles jump in rate between gaits of different (f, A*).

Every family starts and ends its cycle at theta = 0, rising, so theta stays continuous from
cycle to cycle whatever the gaits; the rate is continuous across cycles of one gait (except
the burst's ends). Times ``t`` are measured from the start of the cycle. The action map is
the env's: each action component in [-1, 1] (clipped) maps linearly onto its parameter's
box, ``lo + (a + 1) (hi - lo) / 2``, in the order (frequency, amplitude, *shape).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from solver import validate

__all__ = [
    "FAMILIES",
    "Gait",
    "GaitFamily",
    "ShapeParameter",
    "get_family",
]

_TWO_PI = 2 * np.pi
#: Nodes of the quarter-cycle grid on which the Fourier family's peak is first located.
PEAK_GRID = 4097
#: Newton steps that refine the grid's peak (each one squares the error of the last).
PEAK_NEWTON_STEPS = 6
#: Samples per cycle of the descriptors (their RMS values are periodic means: spectrally
#: accurate for the smooth families, first order at the burst's rate jumps).
DESCRIPTOR_SAMPLES = 1 << 15


@dataclass(frozen=True)
class ShapeParameter:
    """One shape parameter: the ``box`` actions span and the ``limits`` a gait accepts.

    ``box`` is closed; ``limits`` is (lo, hi] or [lo, hi] as ``lo_closed`` says (the duty
    cycle accepts any value in (0, 1], while actions span [0.25, 1]); ``sine`` is the value
    at which the family's stroke is the sinusoid (inside the box).
    """

    name: str
    box: tuple[float, float]
    limits: tuple[float, float]
    lo_closed: bool = True
    doc: str = ""
    sine: float = 0.0  # the value at which the family is the sinusoid

    def check(self, value: Any) -> float:
        """``value`` as a float; ValueError naming the parameter and its range otherwise."""
        return validate.in_range(self.name, value, *self.limits, lo_closed=self.lo_closed)


@dataclass(frozen=True)
class GaitFamily:
    """A family of pitch waveforms: its shape parameters and the action <-> parameter map."""

    name: str
    shape: tuple[ShapeParameter, ...] = ()
    doc: str = ""

    @property
    def param_names(self) -> tuple[str, ...]:
        """Parameter names in action order: frequency, amplitude, then the shape's."""
        return ("frequency", "amplitude", *(p.name for p in self.shape))

    @property
    def width(self) -> int:
        """Number of action components (2 + the shape parameters)."""
        return 2 + len(self.shape)

    def box(
        self, frequency_range: tuple[float, float], amplitude_range: tuple[float, float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) arrays (width,) of the parameter box over which actions range."""
        f_lo, f_hi = validate.interval("frequency_range", frequency_range, 0.0, np.inf)
        a_lo, a_hi = validate.interval("amplitude_range", amplitude_range, 0.0, 2.0)
        low = np.array([f_lo, a_lo, *(p.box[0] for p in self.shape)])
        high = np.array([f_hi, a_hi, *(p.box[1] for p in self.shape)])
        return low, high

    def to_params(
        self,
        action: Any,
        frequency_range: tuple[float, float],
        amplitude_range: tuple[float, float],
    ) -> np.ndarray:
        """Parameters (..., width) of actions (..., width) in [-1, 1] (clipped first).

        The same floating-point operations as the env's compiled step, so the sine family's
        (f, A*) are bit for bit the env's. ValueError for a wrong width or NaN/inf.
        """
        a = self._actions(action)
        low, high = self.box(frequency_range, amplitude_range)
        g = np.minimum(np.maximum(a, -1.0), 1.0)
        return low + 0.5 * (g + 1.0) * (high - low)

    def to_action(
        self,
        params: Any,
        frequency_range: tuple[float, float],
        amplitude_range: tuple[float, float],
    ) -> np.ndarray:
        """Actions (..., width) in [-1, 1] of parameters (..., width) inside the box (the
        inverse of :meth:`to_params`; 0 for a box of zero width). ValueError outside it."""
        p = self._actions(params, what="params")
        low, high = self.box(frequency_range, amplitude_range)
        if np.any(p < low) or np.any(p > high):
            raise ValueError(
                f"{self.name} parameters {self.param_names} must lie in the box "
                f"{low.tolist()} .. {high.tolist()}, got {p.tolist()}"
            )
        span = high - low
        safe = np.where(span > 0, span, 1.0)
        return np.where(span > 0, 2.0 * (p - low) / safe - 1.0, 0.0)

    @property
    def sine_shape(self) -> tuple[float, ...]:
        """Shape parameters at which this family plays the sinusoid (e.g. for baselines)."""
        return tuple(p.sine for p in self.shape)

    def gait(self, frequency: float, amplitude: float, *shape: float) -> Gait:
        """The :class:`Gait` of this family at (f, A*, *shape), validated."""
        return Gait(self.name, frequency, amplitude, tuple(shape))

    def from_action(
        self,
        action: Any,
        frequency_range: tuple[float, float],
        amplitude_range: tuple[float, float],
    ) -> Gait:
        """The :class:`Gait` one action (width,) selects."""
        params = self.to_params(action, frequency_range, amplitude_range)
        if params.ndim != 1:
            raise ValueError(f"one action of shape ({self.width},), got shape {params.shape}")
        return self.gait(*params.tolist())

    def _actions(self, value: Any, what: str = "action") -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0 or arr.shape[-1] != self.width:
            raise ValueError(
                f"the {self.name} gait's {what} has {self.width} components "
                f"{self.param_names}, got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{what} must be finite, got {arr.tolist()}")
        return arr


#: The gait families, by the name ``gait=`` takes.
FAMILIES: dict[str, GaitFamily] = {
    "sine": GaitFamily("sine", (), "theta0 sin(2 pi f t)"),
    "shaped": GaitFamily(
        "shaped",
        (ShapeParameter("shape", (0.0, 4.0), (0.0, 20.0), True, "S of tanh(S sin x)/tanh S"),),
        "theta0 tanh(S sin(2 pi f t)) / tanh(S): sinusoid (S = 0) toward a square stroke",
    ),
    "fourier": GaitFamily(
        "fourier",
        (
            ShapeParameter("b3", (-0.5, 0.5), (-0.5, 0.5), True, "3rd harmonic / 1st"),
            ShapeParameter("b5", (-0.5, 0.5), (-0.5, 0.5), True, "5th harmonic / 1st"),
        ),
        "theta0 (sin x + b3 sin 3x + b5 sin 5x) / peak, x = 2 pi f t",
    ),
    "intermittent": GaitFamily(
        "intermittent",
        (ShapeParameter("duty", (0.25, 1.0), (0.0, 1.0), False, "burst fraction", 1.0),),
        "one sine period in duty/f, then theta = 0 for the rest of the 1/f cycle",
    ),
}


def get_family(name: str | GaitFamily) -> GaitFamily:
    """The :class:`GaitFamily` called ``name`` (a family passes through); ValueError naming
    the valid choices otherwise."""
    if isinstance(name, GaitFamily):
        return name
    if not isinstance(name, str) or name not in FAMILIES:
        raise ValueError(f"gait must be one of {tuple(FAMILIES)}, got {name!r}")
    return FAMILIES[name]


def _fourier_bracket(phase: np.ndarray, b3: float, b5: float):
    """sin x + b3 sin 3x + b5 sin 5x (x = 2 pi phase) and its first two phase derivatives."""
    x = _TWO_PI * phase
    s1, s3, s5 = np.sin(x), np.sin(3 * x), np.sin(5 * x)
    c1, c3, c5 = np.cos(x), np.cos(3 * x), np.cos(5 * x)
    g = s1 + b3 * s3 + b5 * s5
    g1 = _TWO_PI * (c1 + 3 * b3 * c3 + 5 * b5 * c5)
    g2 = -(_TWO_PI**2) * (s1 + 9 * b3 * s3 + 25 * b5 * s5)
    return g, g1, g2


def fourier_peak(b3: float, b5: float) -> float:
    """max |sin x + b3 sin 3x + b5 sin 5x| over a cycle.

    Odd harmonics of sines are symmetric about the quarter cycle and antisymmetric over
    half a cycle, so |.| peaks in phase [0, 1/4]: located on a ``PEAK_GRID`` grid there,
    then refined by Newton steps on the derivative (kept only if they stay in the grid
    cell pair and raise the value).
    """
    grid = np.linspace(0.0, 0.25, PEAK_GRID)
    g = np.abs(_fourier_bracket(grid, b3, b5)[0])
    j = int(np.argmax(g))
    best = float(g[j])
    h = grid[1] - grid[0]
    p = float(grid[j])
    for _ in range(PEAK_NEWTON_STEPS):
        _, d1, d2 = _fourier_bracket(np.array(p), b3, b5)
        if d2 == 0:
            break
        p_new = p - float(d1) / float(d2)
        if not abs(p_new - grid[j]) <= h:
            break
        p = p_new
    value = abs(float(_fourier_bracket(np.array(p), b3, b5)[0]))
    return max(best, value)


@dataclass(frozen=True)
class Gait:
    """One gait: family, frequency f [Hz], amplitude A* and shape parameters, validated.

    ``theta``, ``rate`` and ``acceleration`` take the time since the cycle start [s]
    (a float or an array) and are analytic; ``waveform`` gives the unit-peak shape and its
    phase derivatives. ``theta0 = asin(A*/2)`` is the peak |theta|.
    """

    family: str
    frequency: float
    amplitude: float
    shape: tuple[float, ...] = ()
    theta0: float = field(init=False)
    norm: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        fam = get_family(self.family)
        fix = object.__setattr__
        fix(self, "frequency", validate.positive("frequency", self.frequency))
        a = validate.in_range("amplitude A*", self.amplitude, 0.0, 2.0, hi_closed=False)
        fix(self, "amplitude", a)
        if len(self.shape) != len(fam.shape):
            raise ValueError(
                f"the {fam.name} gait takes shape parameters {tuple(p.name for p in fam.shape)}"
                f", got {len(self.shape)} values {self.shape!r}"
            )
        fix(self, "shape", tuple(p.check(v) for p, v in zip(fam.shape, self.shape, strict=True)))
        # the same expression as solver.panel.kinematics.amplitude_to_theta0 (bitwise)
        fix(self, "theta0", float(np.arcsin(0.5 * a)))
        norm = fourier_peak(*self.shape) if fam.name == "fourier" else 1.0
        fix(self, "norm", norm)

    @property
    def params(self) -> tuple[float, ...]:
        """(f, A*, *shape) in the family's action order."""
        return (self.frequency, self.amplitude, *self.shape)

    def waveform(self, phase: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit-peak shape w(phase) and dw/dphase, d2w/dphase2 (phase = f t, in cycles)."""
        ph = np.asarray(phase, dtype=float)
        if self.family == "shaped" and self.shape[0] > 0:
            s = self.shape[0]
            x = _TWO_PI * ph
            u, u1, u2 = np.sin(x), _TWO_PI * np.cos(x), -(_TWO_PI**2) * np.sin(x)
            th = np.tanh(s * u)
            sech2 = 1.0 - th * th
            k = s / np.tanh(s)
            return th / np.tanh(s), k * sech2 * u1, k * sech2 * (u2 - 2 * s * th * u1 * u1)
        if self.family == "fourier":
            g, g1, g2 = _fourier_bracket(ph, *self.shape)
            return g / self.norm, g1 / self.norm, g2 / self.norm
        if self.family == "intermittent":
            d = self.shape[0]
            local = np.mod(ph, 1.0) / d  # burst phase; >= 1 while coasting
            on = local < 1.0
            x = _TWO_PI * np.where(on, local, 0.0)
            w = np.where(on, np.sin(x), 0.0)
            w1 = np.where(on, _TWO_PI / d * np.cos(x), 0.0)
            w2 = np.where(on, -((_TWO_PI / d) ** 2) * np.sin(x), 0.0)
            return w, w1, w2
        x = _TWO_PI * ph  # sine, and the shaped family's S = 0 limit
        return np.sin(x), _TWO_PI * np.cos(x), -(_TWO_PI**2) * np.sin(x)

    def theta(self, t: Any) -> Any:
        """Pitch angle [rad] at time ``t`` since the cycle start."""
        if self.family == "sine":  # SinusoidalPitch's own expression, bit for bit
            return self.theta0 * np.sin(2 * np.pi * self.frequency * t)
        return self.theta0 * self.waveform(self.frequency * np.asarray(t, dtype=float))[0]

    def rate(self, t: Any) -> Any:
        """Pitch rate d theta/dt [rad/s] at time ``t`` since the cycle start (analytic)."""
        if self.family == "sine":
            w = 2 * np.pi * self.frequency
            return self.theta0 * w * np.cos(w * t)
        f = self.frequency
        return self.theta0 * f * self.waveform(f * np.asarray(t, dtype=float))[1]

    def acceleration(self, t: Any) -> Any:
        """Pitch acceleration d2 theta/dt2 [rad/s^2] at time ``t`` since the cycle start."""
        f = self.frequency
        return self.theta0 * f * f * self.waveform(f * np.asarray(t, dtype=float))[2]

    def harmonics(self, n_max: int = 15) -> np.ndarray:
        """Amplitudes |theta_n| / theta0 of harmonics n = 1 .. n_max of the cycle (FFT of
        ``DESCRIPTOR_SAMPLES`` samples; phase dropped): 1, 0, ... for the sinusoid. The
        intermittent burst spreads over every harmonic of the cycle frequency f."""
        n_max = validate.integer("n_max", n_max, lo=1, hi=DESCRIPTOR_SAMPLES // 2 - 1)
        n = DESCRIPTOR_SAMPLES
        w = self.waveform(np.arange(n) / n)[0]
        return np.abs(np.fft.rfft(w))[1 : n_max + 1] * (2.0 / n)

    def descriptors(self, speed: float | None = None, chord: float | None = None) -> dict:
        """Nondimensional and RMS descriptors of the gait, sampled over one cycle.

        ``amplitude``: the peak-to-peak trailing-edge excursion over the chord,
        sin(theta_max) - sin(theta_min), extrema from ``DESCRIPTOR_SAMPLES`` samples
        refined by a parabola through the three samples around each; ``rms_rate``
        [rad/s] and ``rms_acceleration`` [rad/s^2] and their ratios to the sinusoid of the
        same (f, A*) (``rate_ratio``, ``acceleration_ratio``); with ``speed`` U [m/s] and
        ``chord`` c [m] also ``strouhal`` St = f A/U and ``reduced_frequency`` k = f c/U,
        f being the cycle frequency (the intermittent burst pitches at f/duty).
        """
        n = DESCRIPTOR_SAMPLES
        t = np.arange(n) / (n * self.frequency)
        th = self.theta(t)
        th_max, th_min = _extremum(th, +1), _extremum(th, -1)
        a_star = float(np.sin(th_max) - np.sin(th_min))
        rms_rate = float(np.sqrt(np.mean(self.rate(t) ** 2)))
        rms_acc = float(np.sqrt(np.mean(self.acceleration(t) ** 2)))
        w = _TWO_PI * self.frequency
        out = {
            "amplitude": a_star,
            "theta_max": th_max,
            "rms_rate": rms_rate,
            "rms_acceleration": rms_acc,
            "rate_ratio": rms_rate / (self.theta0 * w / np.sqrt(2.0)),
            "acceleration_ratio": rms_acc / (self.theta0 * w * w / np.sqrt(2.0)),
        }
        if speed is not None or chord is not None:
            u = validate.positive("speed", speed)
            c = validate.positive("chord", chord)
            out["strouhal"] = self.frequency * a_star * c / u
            out["reduced_frequency"] = self.frequency * c / u
        return out


def _extremum(values: np.ndarray, sign: int) -> float:
    """Largest (sign +1) or smallest (-1) value of periodic samples, parabola-refined."""
    v = sign * values
    j = int(np.argmax(v))
    y0, y1, y2 = v[j - 1], v[j], v[(j + 1) % v.size]
    curv = 2 * y1 - y0 - y2
    peak = y1 + (y2 - y0) ** 2 / (8 * curv) if curv > 0 else y1
    return float(sign * peak)
