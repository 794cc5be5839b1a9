"""Public face of the unsteady 3D boundary element method (see :mod:`solver.panel`).

Everything a user of the panel method needs, importable from one place::

    from solver.bem import Swimmer, Numerics, steady_wing, Resolution, SimulationError
    from solver.bem import make_swimmer  # a Swimmer, or the extrapolated pair of resolution='rl'

The named presets (``rl``, ``coarse``, ``paper``: meshes, steps per cycle, extrapolated
pairs, and how far each is from the converged answer) sit in one table,
:mod:`solver.panel.presets`. ``make_swimmer()`` without a resolution builds
:data:`DEFAULT_RESOLUTION` (``rl``), the env's default too; a :class:`Swimmer` is one mesh
and has no default (it needs ``resolution=`` a mesh preset or a :class:`Resolution`).
"""

from __future__ import annotations

from solver.panel.body import (
    KUTTA_CONDITIONS,
    BodySystem,
    KuttaCoupling,
    default_kutta,
    kutta_operator,
    matvec,
    mesh_quads,
)
from solver.panel.cycles import CruiseResult, CycleStats
from solver.panel.extrapolated import (
    EXTRAPOLATED_PRESETS,
    ExtrapolatedPreset,
    ExtrapolatedSwimmer,
    default_steps,
    make_swimmer,
    preset_steps,
)
from solver.panel.geometry import PanelMesh, Resolution, resolve_resolution, wing_mesh
from solver.panel.numerics import Numerics
from solver.panel.presets import DEFAULT_RESOLUTION, PRESET_NAMES
from solver.panel.state import SwimmerState
from solver.panel.steady import (
    SteadyResult,
    pressure_forces,
    solve_steady,
    steady_wake,
    steady_wing,
    surface_velocity,
)
from solver.panel.stepper import SimulationError, Swimmer

__all__ = [
    "DEFAULT_RESOLUTION",
    "EXTRAPOLATED_PRESETS",
    "KUTTA_CONDITIONS",
    "BodySystem",
    "CruiseResult",
    "CycleStats",
    "ExtrapolatedPreset",
    "ExtrapolatedSwimmer",
    "KuttaCoupling",
    "Numerics",
    "PRESET_NAMES",
    "PanelMesh",
    "Resolution",
    "SimulationError",
    "SteadyResult",
    "Swimmer",
    "SwimmerState",
    "default_kutta",
    "default_steps",
    "kutta_operator",
    "make_swimmer",
    "matvec",
    "mesh_quads",
    "preset_steps",
    "pressure_forces",
    "resolve_resolution",
    "solve_steady",
    "steady_wake",
    "steady_wing",
    "surface_velocity",
    "wing_mesh",
]
