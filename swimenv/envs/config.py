"""Keywords of ``swimenv/PitchingSwimmer-v0``: :class:`SwimmerConfig` validates them once.

The limits below bound what the constructor accepts (a clear ValueError naming the keyword
otherwise); the env class docstring tables them.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field, fields
from typing import Any

from solver import validate
from solver.gait import FAMILIES, GaitFamily, get_family
from solver.laws.scaling import ScalingCoefficients, get_coefficients
from solver.panel.presets import DEFAULT_RESOLUTION

__all__ = [
    "BACKENDS",
    "BACKEND_GAITS",
    "BEM_DEFAULTS",
    "BEM_MASS_RATIO_MIN",
    "DYNAMICS",
    "SwimmerConfig",
    "WAKE_LAG_GAITS",
    "make_config",
    "shape_box",
]

#: Physics backends, by the name ``gym.make(..., backend=name)`` takes.
BACKENDS = ("surrogate", "bem")
#: Surrogate dynamics: the quasi-steady scaling laws, or with the BEM's wake memory
#: (the thrust and power transient after a gait change, :mod:`solver.surrogate.wake_memory`).
DYNAMICS = ("quasi_steady", "wake_lag")
# validated ranges of the keywords: (low, high] unless noted; the largest values are far
# beyond the scaling laws' data (AR 1-8, Li 0.05-0.15 in Ayancik et al.) but finite
AR_RANGE = (1.0, 1000.0)  # closed: AR = 1 is a square wing
LIGHTHILL_MAX = 2.0
MASS_RATIO_MAX = 1e4
CHORD_MAX = 100.0  # m
DENSITY_MAX = 1e5  # kg/m^3
FREQUENCY_MAX = 1e3  # Hz
AMPLITUDE_MAX = 2.0  # A* <= 2: theta0 = asin(A*/2)
SPEED_MAX = 1e3  # m/s, for targets and initial speeds
INITIAL_RATIO_MAX = 10.0
WEIGHT_MAX = 1e6
N_SUBSTEPS_RANGE = (2, 1024)
MIN_BEM_STEPS = 8
#: Largest ``target_horizon`` [cycles]: 50 times the registered 200-cycle episode. The
#: switch cycles are drawn at every reset from num_envs x target_horizon random keys (8 B
#: each, plus their argsort), so 10^4 costs 160 kB per sub-env; 10^9 asked for 7.45 GiB.
TARGET_HORIZON_MAX = 10_000
#: Keywords that only the BEM backend uses, with their defaults there (None in the config
#: of a surrogate env: passing one with backend="surrogate" is a ValueError).
#: ``resolution`` is the solver's default (:data:`solver.panel.presets.DEFAULT_RESOLUTION`);
#: ``steps_per_cycle`` None resolves to the resolution's own from the same table
#: (:func:`solver.bem.default_steps`: rl 20, its only validated value; coarse 30; paper 50).
BEM_DEFAULTS = {
    "resolution": DEFAULT_RESOLUTION,
    "steps_per_cycle": None,
    "bem_threads": 1,
    "drag_model": "virtual_body",
    "viscosity": 1.0e-6,  # m^2/s, water at 20 C (solver.nondim.NU_WATER)
    "rod_diameter": None,
    "rod_length": None,
    "transition": "e_n",  # the wing's boundary layer (solver.panel.viscous.ViscousModel)
    "n_crit": 9.0,
    "turbulent_closure": "green",
    "laminar_separation": "stop",
}
#: The BEM integrates the swimming speed explicitly (U^{n+1} = U^n + F_x dt / M), and the
#: fluid's added mass acts on a light body like a negative mass: below this m* the speed
#: oscillation grows within the first cycle and reverses the swimmer (measured: m* = 0.01
#: and 0.03 fail in the first cycles at the corners of the default action box, m* = 0.1 and
#: 0.3 ran 6 cycles there; coarse mesh, 20 and 30 steps per cycle). The margin shrinks with
#: dt: at 10 steps per cycle m* = 0.1 reversed within 6 random corner cycles, m* = 0.3 did
#: not (a reversed speed is a flagged failure, never a silent one).
BEM_MASS_RATIO_MIN = 0.1
#: Gait families (:mod:`solver.gait`) each backend runs, by backend name.
SURROGATE_GAITS = tuple(FAMILIES)
BACKEND_GAITS = {"surrogate": SURROGATE_GAITS, "bem": tuple(FAMILIES)}
#: Gait families the surrogate's wake memory (``dynamics="wake_lag"``) runs: it is fitted
#: on gait switches between sinusoids only.
WAKE_LAG_GAITS = ("sine",)
#: Largest A* the BEM accepts: the kinematics need A* = 2 sin(theta0) < 2 strictly (A* = 2
#: is a 90 deg pitch, refused by the stepper in the middle of an episode), and at large
#: theta0 the trailing edge sweeps back toward its own wake. Measured (coarse mesh, 20
#: steps per cycle, m* = 1, 6 cycles alternating the corners of the action box): every
#: A* up to 1.95 ran without the wake crossing the body; 1.9 (theta0 = 72 deg) keeps a margin.
#: Such pitching is violent: with random corner gaits at A* up to 1.9 and 10 steps per cycle
#: the speed reversed (flagged failure) within 2 cycles for m* = 0.1 and 0.3 and in one of
#: two episodes for m* = 1; with A* <= 1.2, m* = 1, 30 steps, none did.
BEM_AMPLITUDE_MAX = 1.9


@dataclass(frozen=True)
class SwimmerConfig:
    """Validated keywords of ``swimenv/PitchingSwimmer-v0`` (see the env docstring)."""

    backend: str = "surrogate"
    aspect_ratio: float = 2.0
    lighthill: float = 0.1
    mass_ratio: float = 1.0
    chord: float = 0.1
    density: float = 1000.0
    coefficients: str | ScalingCoefficients = "numerical"
    dynamics: str = "quasi_steady"
    frequency_range: tuple[float, float] = (0.5, 2.5)
    amplitude_range: tuple[float, float] = (0.2, 0.6)
    target_speed: float | None = None
    target_speed_range: tuple[float, float] | None = None
    initial_speed: float | None = None
    initial_speed_ratio: tuple[float, float] = (0.5, 1.5)
    speed_weight: float = 10.0
    power_weight: float = 0.1
    n_substeps: int = 4
    target_changes: int = 0
    target_horizon: int = 200
    resolution: Any = None
    steps_per_cycle: int | None = None
    bem_threads: int | None = None
    drag_model: str | None = None
    viscosity: float | None = None
    rod_diameter: float | None = None
    rod_length: float | None = None
    transition: str | None = None
    n_crit: float | None = None
    turbulent_closure: str | None = None
    laminar_separation: str | None = None
    gait: str = "sine"
    shape_range: dict[str, tuple[float, float]] | None = None
    coeffs: ScalingCoefficients = field(init=False, repr=False)
    family: GaitFamily = field(init=False, repr=False)

    def __post_init__(self) -> None:
        validate.one_of("backend", self.backend, BACKENDS)
        fix = object.__setattr__
        fix(
            self,
            "aspect_ratio",
            validate.in_range("aspect_ratio", self.aspect_ratio, *AR_RANGE, lo_closed=True),
        )
        fix(self, "lighthill", validate.in_range("lighthill", self.lighthill, 0.0, LIGHTHILL_MAX))
        fix(
            self,
            "mass_ratio",
            validate.in_range("mass_ratio", self.mass_ratio, 0.0, MASS_RATIO_MAX),
        )
        fix(self, "chord", validate.in_range("chord", self.chord, 0.0, CHORD_MAX))
        fix(self, "density", validate.in_range("density", self.density, 0.0, DENSITY_MAX))
        try:
            coeffs = get_coefficients(self.coefficients)
        except ValueError as exc:
            raise ValueError(f"coefficients: {exc}") from None
        fix(self, "coeffs", coeffs)
        validate.one_of("dynamics", self.dynamics, DYNAMICS)
        if not isinstance(self.gait, str):  # a name: a family object could carry any box
            raise ValueError(f"gait must be one of {tuple(FAMILIES)} (a name), got {self.gait!r}")
        fix(self, "family", get_family(self.gait))  # ValueError naming the families
        fix(self, "gait", self.family.name)
        runs = BACKEND_GAITS[self.backend]
        if self.gait not in runs:
            others = [b for b, gaits in BACKEND_GAITS.items() if self.gait in gaits]
            raise ValueError(
                f"gait={self.gait!r} is not run by backend={self.backend!r}, which runs "
                f"{runs}; use one of those, or backend={others[0]!r} (runs {self.gait!r})"
            )
        if (
            self.backend == "surrogate"
            and self.dynamics == "wake_lag"
            and self.gait not in WAKE_LAG_GAITS
        ):
            raise ValueError(
                f"dynamics='wake_lag' runs the gaits {WAKE_LAG_GAITS} only (the wake memory is "
                f"fitted on sinusoids); use dynamics='quasi_steady' with gait={self.gait!r}"
            )
        family, box = shape_box(self.family, self.shape_range)
        fix(self, "family", family)
        fix(self, "shape_range", box)
        if self.backend == "bem" and self.dynamics != "quasi_steady":
            raise ValueError(
                f"dynamics={self.dynamics!r} is a surrogate option: the BEM carries its own "
                "wake; drop dynamics with backend='bem'"
            )
        fix(
            self,
            "frequency_range",
            validate.interval("frequency_range", self.frequency_range, 0.0, FREQUENCY_MAX),
        )
        fix(
            self,
            "amplitude_range",
            validate.interval("amplitude_range", self.amplitude_range, 0.0, AMPLITUDE_MAX),
        )
        if self.target_speed is not None and self.target_speed_range is not None:
            raise ValueError("give target_speed or target_speed_range, not both")
        fix(
            self,
            "target_speed",
            validate.optional(validate.in_range, "target_speed", self.target_speed, 0.0, SPEED_MAX),
        )
        fix(
            self,
            "target_speed_range",
            validate.optional(
                validate.interval, "target_speed_range", self.target_speed_range, 0.0, SPEED_MAX
            ),
        )
        fix(
            self,
            "initial_speed",
            validate.optional(
                validate.in_range,
                "initial_speed",
                self.initial_speed,
                0.0,
                SPEED_MAX,
                lo_closed=True,
            ),
        )
        ratio = validate.interval(
            "initial_speed_ratio", self.initial_speed_ratio, -math.inf, INITIAL_RATIO_MAX
        )
        validate.non_negative("initial_speed_ratio low", ratio[0])
        fix(self, "initial_speed_ratio", ratio)
        fix(
            self,
            "speed_weight",
            validate.in_range("speed_weight", self.speed_weight, 0.0, WEIGHT_MAX, lo_closed=True),
        )
        fix(
            self,
            "power_weight",
            validate.in_range("power_weight", self.power_weight, 0.0, WEIGHT_MAX, lo_closed=True),
        )
        n_sub = validate.integer("n_substeps (an even integer)", self.n_substeps, *N_SUBSTEPS_RANGE)
        if n_sub % 2:
            raise ValueError(f"n_substeps must be even (Simpson means), got {self.n_substeps!r}")
        fix(self, "n_substeps", n_sub)
        horizon = validate.integer(
            "target_horizon (cycles)", self.target_horizon, lo=2, hi=TARGET_HORIZON_MAX
        )
        fix(self, "target_horizon", horizon)
        fix(
            self,
            "target_changes",
            validate.integer(
                "target_changes (< target_horizon)", self.target_changes, 0, horizon - 1
            ),
        )
        if self.backend == "bem":
            self._validate_bem()
        else:
            given = [key for key in BEM_DEFAULTS if getattr(self, key) is not None]
            if given:
                hint = ""
                if any(k in given for k in ("drag_model", "viscosity", "rod_diameter",
                                            "transition", "n_crit")):  # fmt: skip
                    hint = (" (the surrogate has no boundary layer: its drag is the virtual "
                            "body's, D = 1/2 rho Li S_p U^2)")  # fmt: skip
                raise ValueError(
                    f"{', '.join(given)} apply to backend='bem' only, got "
                    + ", ".join(f"{key}={getattr(self, key)!r}" for key in given)
                    + f" with backend={self.backend!r}{hint}"
                )

    def _validate_bem(self) -> None:
        from solver.bem import EXTRAPOLATED_PRESETS, default_steps, resolve_resolution

        for key, default in BEM_DEFAULTS.items():
            if getattr(self, key) is None:
                object.__setattr__(self, key, default)
        res = self.resolution
        try:  # the one preset table: names, and an extrapolated preset's own steps
            steps = default_steps(res, self.steps_per_cycle)
            if not (isinstance(res, str) and res in EXTRAPOLATED_PRESETS):
                resolve_resolution(res)
        except ValueError as exc:
            raise ValueError(f"resolution: {exc}") from None
        object.__setattr__(self, "steps_per_cycle", steps)
        if self.mass_ratio < BEM_MASS_RATIO_MIN:
            raise ValueError(
                f"mass_ratio must be >= {BEM_MASS_RATIO_MIN:g} with backend='bem' (the explicit "
                f"speed update is unstable for lighter swimmers), got {self.mass_ratio!r}"
            )
        if self.amplitude_range[1] > BEM_AMPLITUDE_MAX:
            raise ValueError(
                f"amplitude_range must satisfy 0 < low <= high <= {BEM_AMPLITUDE_MAX:g} with "
                "backend='bem' (larger A* sweeps the trailing edge through its own wake), "
                f"got {self.amplitude_range!r}"
            )

        validate.integer("steps_per_cycle (for the BEM)", self.steps_per_cycle, lo=MIN_BEM_STEPS)
        validate.integer("bem_threads", self.bem_threads, lo=1)
        from solver.panel.viscous import ViscousModel

        ViscousModel(self.drag_model, self.viscosity, self.rod_diameter, self.rod_length,
                     self.transition, self.n_crit, self.turbulent_closure,
                     self.laminar_separation)  # fmt: skip
        if self.initial_speed is not None and self.initial_speed <= 0:
            raise ValueError("initial_speed must be > 0 with backend='bem' (no start from rest)")
        if self.initial_speed is None and self.initial_speed_ratio[0] <= 0:
            raise ValueError("initial_speed_ratio must be > 0 with backend='bem'")


def _limits_text(p: Any) -> str:
    lo, hi = p.limits
    return f"{'[' if p.lo_closed else '('}{lo:g}, {hi:g}]"


def shape_box(
    family: GaitFamily, shape_range: Any
) -> tuple[GaitFamily, dict[str, tuple[float, float]]]:
    """``family`` with its shape parameters' action box set by ``shape_range``, and the box.

    ``shape_range`` maps shape parameter names to (low, high) pairs, like
    ``frequency_range``: actions then span [low, high] for that parameter (low == high
    fixes it). Parameters it does not name keep the family's own box; None keeps them
    all. ValueError for a family without shape parameters, an unknown name (the valid
    ones named), a pair that is not real numbers with low <= high, or an end outside the
    parameter's limits (e.g. a duty cycle outside (0, 1]).
    """
    names = tuple(p.name for p in family.shape)
    if shape_range is None:
        return family, {p.name: p.box for p in family.shape}
    if not isinstance(shape_range, dict):
        raise ValueError(
            f"shape_range must be a dict of (low, high) pairs by shape parameter {names} of "
            f"the {family.name} gait, or None, got {shape_range!r}"
        )
    if shape_range and not names:
        raise ValueError(
            f"shape_range: the {family.name} gait has no shape parameters (the families with "
            f"some: {tuple(n for n, f in FAMILIES.items() if f.shape)}), got {shape_range!r}"
        )
    unknown = [key for key in shape_range if key not in names]
    if unknown:
        raise ValueError(
            f"shape_range: the {family.name} gait's shape parameters are {names}, got "
            f"{unknown[0]!r}"
        )
    params = []
    for p in family.shape:
        if p.name not in shape_range:
            params.append(p)
            continue
        value = shape_range[p.name]
        what = f"shape_range[{p.name!r}]"
        try:
            lo, hi = value
        except (TypeError, ValueError):
            raise ValueError(f"{what} must be a pair (low, high), got {value!r}") from None
        if isinstance(value, str | bytes) or not (validate.is_real(lo) and validate.is_real(hi)):
            raise ValueError(f"{what} must be a pair of real numbers, got {value!r}")
        limits = _limits_text(p)
        try:
            lo, hi = p.check(lo), p.check(hi)
        except ValueError:
            raise ValueError(
                f"{what} must lie in the {family.name} gait's {p.name} limits {limits} "
                f"(low <= high), got {value!r}"
            ) from None
        if lo > hi:
            raise ValueError(f"{what} must satisfy low <= high (inside {limits}), got {value!r}")
        params.append(dataclasses.replace(p, box=(lo, hi)))
    family = dataclasses.replace(family, shape=tuple(params))
    return family, {p.name: p.box for p in family.shape}


def make_config(kwargs: dict[str, Any]) -> SwimmerConfig:
    """:class:`SwimmerConfig` of the env keywords ``kwargs``; ValueError on an unknown one.

    The error names the unknown keyword, suggests the closest valid one (difflib) and lists
    them all, instead of Python's TypeError about the internal dataclass.
    """
    valid = [f.name for f in fields(SwimmerConfig) if f.init]
    unknown = [key for key in kwargs if key not in valid]
    if unknown:
        key = unknown[0]
        close = difflib.get_close_matches(str(key), valid, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(
            f"PitchingSwimmer got an unknown keyword {key!r}{hint}; valid keywords: "
            + ", ".join([*valid, "render_mode"])
        )
    return SwimmerConfig(**kwargs)
