"""One case of the self-propelled study: its inputs, their check, its run to cruise.

:mod:`training.study.sweep` runs many of them on dask; a case's record (the fields of
:data:`training.common.cases.FIELDS`) is written atomically by the worker that ran it.
"""

from __future__ import annotations

import itertools
import time
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from solver.laws.cruise import cruise, start_speed
from solver.surrogate.model import SurrogateModel
from swimenv.envs.config import BEM_AMPLITUDE_MAX, BEM_MASS_RATIO_MIN
from training.common.cases import FIELDS, case_key
from training.common.io import atomic_write_json

__all__ = [
    "BACKENDS",
    "CHORD",
    "DENSITY",
    "INPUT_RANGES",
    "PAPER_GRID",
    "Case",
    "check_cases",
    "grid",
    "run_case",
    "write_json_atomic",
]

#: The paper's computational inputs (its Table 1): 9 x 5 x 2 x 3 = 270 cases at m* = 1.
PAPER_GRID: dict[str, list[float]] = {
    "aspect_ratio": [1, 1.5, 2, 4, 6, 8, 10, 12, 1000],
    "amplitude": [0.2, 0.3, 0.4, 0.5, 0.6],
    "frequency": [1.0, 2.0],
    "lighthill": [0.05, 0.1, 0.15],
}
#: The backends a case can run on (``SOLVERS`` is the former name).
BACKENDS = ("bem", "surrogate")
SOLVERS = BACKENDS
#: Density [kg/m^3] and chord [m] of the paper's simulations.
DENSITY, CHORD = 1000.0, 0.1
#: The inputs a case accepts (the env's validated ranges; the BEM's tighter amplitude and
#: mass-ratio limits are checked per backend): (low, high, low open).
INPUT_RANGES: dict[str, tuple[float, float, bool]] = {
    "aspect_ratio": (1.0, 1000.0, False),
    "amplitude": (0.0, 2.0, True),
    "frequency": (0.0, 1e3, True),
    "lighthill": (0.0, 2.0, True),
    "mass_ratio": (0.0, 1e4, True),
}


@dataclass(frozen=True)
class Case:
    """One self-propelled case of the study."""

    aspect_ratio: float
    amplitude: float
    frequency: float
    lighthill: float
    mass_ratio: float = 1.0

    @property
    def key(self) -> str:
        """File-name-safe identifier, e.g. ``AR2_A0.4_f1_Li0.1_m1``."""
        return case_key(
            self.aspect_ratio, self.amplitude, self.frequency, self.lighthill, self.mass_ratio
        )


def grid(
    aspect_ratio: Sequence[float] = PAPER_GRID["aspect_ratio"],
    amplitude: Sequence[float] = PAPER_GRID["amplitude"],
    frequency: Sequence[float] = PAPER_GRID["frequency"],
    lighthill: Sequence[float] = PAPER_GRID["lighthill"],
    mass_ratio: float = 1.0,
) -> list[Case]:
    """All combinations of the given inputs (default: the paper's 270 cases)."""
    return [
        Case(float(ar), float(a), float(f), float(li), float(mass_ratio))
        for ar, a, f, li in itertools.product(aspect_ratio, amplitude, frequency, lighthill)
    ]


def write_json_atomic(path: Path, data: Any) -> None:
    """Write JSON (indent 1, sorted keys) to ``path`` atomically: the sweep's file format,
    through :func:`training.common.io.atomic_write_json`."""
    atomic_write_json(path, data, indent=1, sort_keys=True)


def _backend(backend: str | None, solver: str | None) -> str:
    """The backend, from ``backend`` or the deprecated keyword ``solver``."""
    if solver is not None:
        warnings.warn("solver= is deprecated: use backend=", DeprecationWarning, stacklevel=3)
        if backend is not None and backend != solver:
            raise ValueError(f"backend={backend!r} and solver={solver!r} disagree")
        backend = solver
    backend = "bem" if backend is None else backend
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    return backend


def check_cases(cases: Sequence[Case], backend: str) -> None:
    """ValueError naming the input, its range and the first bad case unless every case's
    inputs lie in :data:`INPUT_RANGES` (and, on the BEM, A* <= 1.9 and m* >= 0.1, the
    limits its stepper is validated for): a bad input is an error before any case runs,
    not a failed record."""
    ranges = dict(INPUT_RANGES)
    if backend == "bem":
        ranges["amplitude"] = (0.0, BEM_AMPLITUDE_MAX, True)
        ranges["mass_ratio"] = (BEM_MASS_RATIO_MIN, 1e4, False)
    for case in cases:
        for name, (lo, hi, lo_open) in ranges.items():
            value = getattr(case, name)
            ok = np.isfinite(value) and (value > lo if lo_open else value >= lo) and value <= hi
            if not ok:
                where = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]"
                raise ValueError(f"{name} must lie in {where} for the {backend} backend, got "
                                 f"{value:g} (case {case.key})")  # fmt: skip


# ------------------------------------------------------------------------------ one case
def _record(case: Case, backend: str, resolution: str, steps: int, **values: Any) -> dict[str, Any]:
    """A full record: inputs, derived coefficients in the paper's normalisations."""
    rec: dict[str, Any] = {name: None for name in FIELDS}
    rec.update(asdict(case), key=case.key, solver=backend, resolution=resolution)
    rec["steps_per_cycle"] = steps
    rec.update(values)
    if rec.get("status") == "ok":
        u, f, a_star = rec["speed"], case.frequency, case.amplitude
        s_p = case.aspect_ratio * CHORD**2
        added_mass = DENSITY * s_p * (f * a_star * CHORD) ** 2
        dynamic = 0.5 * DENSITY * s_p * u**2
        rec.update(
            k=f * CHORD / u,
            St=f * a_star * CHORD / u,
            C_T=rec["thrust"] / added_mass,
            C_P=rec["power"] / (added_mass * u),
            C_T_dyn=rec["thrust"] / dynamic,
            C_P_dyn=rec["power"] / (dynamic * u),
            efficiency=rec["thrust"] * u / rec["power"],
            C_T_net=(rec["thrust"] - rec["drag"]) / dynamic,
        )
    return rec


def _surrogate_to_cruise(case: Case, tol: float, max_cycles: int) -> dict[str, Any]:
    """Integrate the scaling-law dynamics from half the cruise speed until |C_T,net| <= tol."""
    model = SurrogateModel(
        case.aspect_ratio, case.lighthill, case.mass_ratio, chord=CHORD, density=DENSITY
    )
    u = np.array(
        [
            0.5
            * cruise(case.aspect_ratio, case.amplitude, case.lighthill).speed(case.frequency, CHORD)
        ]
    )
    f, a = np.array([case.frequency]), np.array([case.amplitude])
    s_p = case.aspect_ratio * CHORD**2
    for cycle in range(1, max_cycles + 1):  # noqa: B007 (the count is the result)
        out = model.run_cycles(u, f, a)
        u = out.speed_end.copy()
        mean = float(out.speed_mean[0])
        net = (float(out.thrust[0]) - float(out.drag[0])) / (0.5 * DENSITY * s_p * mean**2)
        if abs(net) <= tol:
            break
    else:
        raise RuntimeError(f"no cruise within {max_cycles} cycles (|C_T,net| = {abs(net):.2e})")
    return {
        "speed": mean,
        "thrust": float(out.thrust[0]),
        "drag": float(out.drag[0]),
        "power": float(out.power[0]),
        "cycles": cycle,
    }


def _bem_to_cruise(
    case: Case, tol: float, max_cycles: int, resolution: str, steps: int
) -> dict[str, Any]:
    """Run the unsteady BEM swimmer to cruise (the paper's criterion).

    One numba thread per case: the sweep's parallelism is one case per dask worker, and
    extra kernel threads on busy cores idle-wait (measured 4-6x slower per step).
    """
    import numba

    from solver.bem import make_swimmer

    numba.set_num_threads(1)
    swimmer = make_swimmer(
        case.aspect_ratio,
        case.lighthill,
        mass_ratio=case.mass_ratio,
        chord=CHORD,
        resolution=resolution,
        steps_per_cycle=steps,
        initial_speed=start_speed(
            case.aspect_ratio, case.amplitude, case.lighthill, case.frequency, CHORD
        ),
    )
    result = swimmer.run_to_cruise(
        case.frequency, case.amplitude, tol=tol, max_cycles=max_cycles, progress=False
    )
    stats = result.stats
    if not result.converged:
        raise RuntimeError(
            f"no cruise within {max_cycles} cycles (|C_T,net| = {abs(stats.C_T_net):.2e})"
        )
    return {
        "speed": float(stats.speed),
        "thrust": float(stats.thrust),
        "drag": float(stats.drag),
        "power": float(stats.power),
        "cycles": int(result.cycles),
    }


def run_case(
    case: Case,
    backend: str | None = None,
    resolution: str = "rl",
    steps_per_cycle: int | None = None,
    tol: float = 1e-5,
    max_cycles: int = 200,
    *,
    solver: str | None = None,
) -> dict[str, Any]:
    """Swim one case to cruise on ``backend`` (``"bem"``, the default, or
    ``"surrogate"``) and return its record; failures become ``status="failed"``.
    ``solver`` is the deprecated name of ``backend``."""
    backend = _backend(backend, solver)
    steps_per_cycle = _steps(backend, resolution, steps_per_cycle)
    start = time.perf_counter()
    try:
        if backend == "surrogate":
            values = _surrogate_to_cruise(case, tol, max_cycles)
        else:
            values = _bem_to_cruise(case, tol, max_cycles, resolution, steps_per_cycle)
        values["status"] = "ok"
    except Exception as exc:  # a failed case is data, not a crash of the sweep
        values = {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
    values["wall_time"] = time.perf_counter() - start
    res, steps = _numerics(backend, resolution, steps_per_cycle)
    return _record(case, backend, res, steps, tol=float(tol), **values)


def _steps(backend: str, resolution: str, steps_per_cycle: int | None) -> int:
    """Steps per cycle of a BEM case (None: the resolution's own); 0 for the surrogate."""
    from solver.bem import default_steps

    return default_steps(resolution, steps_per_cycle) if backend == "bem" else 0


def _numerics(backend: str, resolution: str, steps_per_cycle: int) -> tuple[str, int]:
    """(resolution, steps per cycle) as a record of ``backend`` names them."""
    return (resolution, int(steps_per_cycle)) if backend == "bem" else ("-", 0)


def _run_and_write(case: Case, out_dir: str, options: dict[str, Any]) -> dict[str, Any]:
    """Worker task: run a case and write its record atomically (survives a killed client)."""
    rec = run_case(case, **options)
    write_json_atomic(Path(out_dir) / "cases" / f"{case.key}.json", rec)
    return rec
