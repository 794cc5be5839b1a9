"""The swimmer's drag model: the virtual body, the wing's own skin friction, and a rod.

``drag_model`` (a :class:`ViscousModel` field, a :class:`solver.bem.Swimmer` keyword):

* ``"virtual_body"`` (default, the paper's self-propelled model): D = 1/2 rho Li S_p U^2;
* ``"skin_friction"``: the boundary layer on the wing itself (:mod:`solver.panel.friction`),
  its wall shear integrated into the streamwise force and the pitching power, as the
  seed's validation case does (its appendix A), instead of the virtual body;
* ``"both"``: the sum.

A rod of diameter ``rod_diameter`` and immersed length ``rod_length`` (the actuating rod
of the experiments) adds 1/2 rho C_d(Re_d) d L U^2 in every model, with C_d of a circular
cylinder in cross flow from White's correlation C_d = 1 + 10 Re_d^(-2/3), 1 <= Re_d <=
2e5 (F. M. White, *Viscous Fluid Flow*, 3rd ed., 2006, eq. 3-225); Re_d = U d / nu.
Outside that range the correlation is not extrapolated: C_d is held at its end values
(Re_d < 1 only happens at U < 1 mm/s for a 1 mm rod in water; beyond 2e5 lies the drag
crisis, which no smooth fit captures).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from solver import validate
from solver.nondim import NU_WATER, body_drag
from solver.panel.friction import FrictionLoads, friction_loads_nb
from solver.viscous.boundary_layer_nb import options_codes

__all__ = [
    "DRAG_MODELS",
    "LAMINAR_SEPARATIONS",
    "ViscousModel",
    "cylinder_drag_coefficient",
    "viscous_loads",
]

DRAG_MODELS = ("virtual_body", "skin_friction", "both")
#: What a laminar separation does: end the layer (no friction behind it) or open a short
#: bubble (transition at its end, reattachment checked; :mod:`solver.viscous.boundary_layer`).
LAMINAR_SEPARATIONS = ("stop", "bubble")
#: Validity range of White's cylinder correlation (Re_d).
CYLINDER_RE_RANGE = (1.0, 2.0e5)


def cylinder_drag_coefficient(reynolds: float) -> float:
    """C_d of a circular cylinder in cross flow at Re_d (White 2006, eq. 3-225), held at
    the ends of its range 1 <= Re_d <= 2e5."""
    re = min(max(float(reynolds), CYLINDER_RE_RANGE[0]), CYLINDER_RE_RANGE[1])
    return 1.0 + 10.0 * re ** (-2.0 / 3.0)


@dataclass(frozen=True)
class ViscousModel:
    """Which drag the swimmer feels (module docstring). ``viscosity`` nu [m^2/s] (water at
    20 C: 1.0e-6), ``rod_diameter`` d and ``rod_length`` L [m] (None: no rod); the wing's
    boundary layer: ``transition`` ("e_n" at N = ``n_crit``, "michel", "none"),
    ``turbulent_closure`` ("green", "head") and ``laminar_separation`` ("stop", "bubble")."""

    drag_model: str = "virtual_body"
    viscosity: float = NU_WATER
    rod_diameter: float | None = None
    rod_length: float | None = None
    transition: str = "e_n"
    n_crit: float = 9.0
    turbulent_closure: str = "green"
    laminar_separation: str = "stop"

    def __post_init__(self) -> None:
        validate.one_of("drag_model", self.drag_model, DRAG_MODELS)
        validate.one_of("laminar_separation", self.laminar_separation, LAMINAR_SEPARATIONS)
        bubble = "transition" if self.laminar_separation == "bubble" else "stop"
        codes = options_codes("white", self.transition, self.n_crit, self.turbulent_closure,
                              bubble)  # fmt: skip
        object.__setattr__(self, "n_crit", codes[2])
        object.__setattr__(self, "_codes", codes)
        object.__setattr__(self, "viscosity", validate.positive("viscosity", self.viscosity))
        d = validate.optional(validate.positive, "rod_diameter", self.rod_diameter)
        length = validate.optional(validate.positive, "rod_length", self.rod_length)
        if (d is None) != (length is None):
            raise ValueError(
                "give rod_diameter and rod_length together (the rod's immersed length is a "
                f"property of the set-up), got rod_diameter={d!r}, rod_length={length!r}"
            )
        object.__setattr__(self, "rod_diameter", d)
        object.__setattr__(self, "rod_length", length)

    @property
    def friction(self) -> bool:
        """True when the wing's boundary layer is solved."""
        return self.drag_model != "virtual_body"

    def rod_drag(self, density: float, speed: float) -> float:
        """1/2 rho C_d(Re_d) d L U^2 [N], 0 without a rod."""
        if self.rod_diameter is None:
            return 0.0
        re = abs(speed) * self.rod_diameter / self.viscosity
        cd = cylinder_drag_coefficient(re)
        return 0.5 * density * cd * self.rod_diameter * self.rod_length * speed * speed


def viscous_loads(swimmer: Any, pose: Any, q_b: np.ndarray, speed: float) -> tuple:
    """(drag [N], extra power [W], step record entries) of ``swimmer``'s drag model at
    this step: the virtual body and/or the friction on the wing (along +x, opposing the
    swimming), plus the rod."""
    model: ViscousModel = swimmer.viscous
    rho = swimmer.density
    drag = (
        0.0
        if model.drag_model == "skin_friction"
        else body_drag(rho, swimmer.lighthill, swimmer.s_p, speed)
    )
    power, friction = 0.0, 0.0
    rec: dict[str, Any] = {}
    if model.friction:
        mesh = swimmer.mesh
        try:
            fl: FrictionLoads = friction_loads_nb(
                mesh.centroids, mesh.frames[:, 0], mesh.areas, q_b, swimmer._omega_cross_r,
                pose.rate, swimmer.strip_loops, rho, model.viscosity, swimmer.chord,
                options=model._codes,
            )  # fmt: skip
        except (ArithmeticError, ValueError) as exc:
            # a flagged failure of this step, never a traceback out of env.step (deferred:
            # the stepper imports this module)
            from solver.panel.stepper import SimulationError

            raise SimulationError(f"boundary layer failed on the wing: {exc!r}") from exc
        friction = float((pose.rot @ fl.force_b)[0])
        power = fl.power
        rec = {
            "separation_upper": _mean_or_nan(fl.separation_upper),
            "separation_lower": _mean_or_nan(fl.separation_lower),
            "separated_fraction": float(np.mean(np.isfinite(fl.separation_upper))
                                        + np.mean(np.isfinite(fl.separation_lower))) / 2,
            "stagnation_x": float(np.mean(fl.stagnation_x)),
        }  # fmt: skip
    rod = model.rod_drag(rho, speed)
    rec.update(friction_drag=friction, rod_drag=rod)
    return drag + friction + rod, power, rec


def _mean_or_nan(values: np.ndarray) -> float:
    finite = values[np.isfinite(values)]
    return float(finite.mean()) if finite.size else float("nan")
