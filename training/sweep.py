"""The paper's self-propelled study (its Table 1) run with our own solvers, on dask.

Every case (AR, A*, f, Li, m*) swims to cruise, |C_T,net| <= tol as in the paper, and its
record (k, St, C_T, C_P, the dynamic-pressure forms, efficiency, cycles, wall time) is
written atomically to ``<out>/cases/<key>.json`` by the worker that ran it. A rerun skips
the cases already on disk, so a killed sweep loses at most the cases in flight; results of a
resumed sweep are identical to those of an uninterrupted one (the solvers are
deterministic). A case on disk counts as done only when its solver, resolution, steps per
cycle and tolerance are those asked: other settings are an error (use a new ``--out``, or
``--overwrite`` to rerun them); a case file that is not a valid record
(:mod:`training.common.cases`) is rerun with a warning naming it. ``<out>/results.csv`` is
the table of all finished cases.

    swimenv sweep --out runs/study --backend bem --resolution rl
    swimenv sweep --out runs/quick --backend surrogate --aspect-ratio 1 2 --lighthill 0.1

A record names its backend in the field ``solver`` (the name the committed study files
under ``benchmarks/results/`` use).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import os
import sys
import time
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from training.common.cases import FIELDS, case_key, scan_cases
from training.common.cli import add_bem_numerics, add_subcommand
from training.common.io import atomic_path, atomic_write_json, read_json

__all__ = [
    "BACKENDS",
    "FIELDS",
    "PAPER_GRID",
    "Case",
    "grid",
    "load_records",
    "register",
    "run_case",
    "run_sweep",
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
    from solver.cruise import cruise
    from solver.surrogate import SurrogateModel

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
    from solver.cruise import start_speed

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


# ------------------------------------------------------------------------------ the sweep
def load_records(out_dir: str | Path, status: str | None = "ok") -> list[dict[str, Any]]:
    """Valid records under ``<out_dir>/cases`` (only ``status`` ones unless None), sorted by
    key. Every file is checked by :func:`training.common.cases.read_case`; a bad one is
    left out with a warning naming it (``scan_cases`` gives the list)."""
    records, bad = scan_cases(out_dir)
    for _, why in bad:
        warnings.warn(f"skipped {why}", UserWarning, stacklevel=2)
    return [r for r in records if status is None or r.get("status") == status]


def write_table(out_dir: str | Path) -> Path:
    """Write ``results.csv`` (all finished cases) atomically and return its path."""
    out = Path(out_dir)
    rows, _ = scan_cases(out)
    with atomic_path(out / "results.csv") as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=FIELDS, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    return out / "results.csv"


def _settings(solver: str, resolution: Any, steps: Any, tol: Any) -> str:
    return f"solver {solver}, resolution {resolution}, {steps} steps per cycle, tol {tol:g}"


def _finished_cases(
    out: Path,
    cases: list[Case],
    backend: str,
    resolution: str,
    steps_per_cycle: int,
    tol: float,
    overwrite: bool,
) -> dict[str, dict[str, Any]]:
    """The valid records on disk made with the asked settings, by key (see run_sweep).

    A record's tolerance is its ``tol`` field, or for records written before it had one,
    the ``tol`` of the folder's ``sweep.json``."""
    records, bad = scan_cases(out)
    previous = read_json(out / "sweep.json")
    options = previous.get("options") if isinstance(previous, dict) else None
    folder_tol = options.get("tol") if isinstance(options, dict) else None
    res, steps = _numerics(backend, resolution, steps_per_cycle)
    asked = (backend, res, steps)
    mismatched = []
    for rec in records:
        rec_tol = rec.get("tol", folder_tol)
        same_tol = isinstance(rec_tol, int | float) and np.isclose(rec_tol, tol, rtol=1e-9, atol=0)
        if (rec["solver"], rec["resolution"], rec["steps_per_cycle"]) != asked or not same_tol:
            mismatched.append((rec, rec_tol))
    if mismatched and not overwrite:
        rec, rec_tol = mismatched[0]
        theirs = _settings(
            rec["solver"],
            rec["resolution"],
            rec["steps_per_cycle"],
            rec_tol if isinstance(rec_tol, int | float) else float("nan"),
        )
        raise ValueError(
            f"{out}: {len(mismatched)} of {len(records)} case files were run with other "
            f"settings than asked ({_settings(*asked, tol)}), e.g. "
            f"cases/{rec['key']}.json ({theirs}); sweep into a new --out folder to keep "
            "them, or pass --overwrite to delete and rerun them"
        )  # fmt: skip
    for rec, _ in mismatched:
        (out / "cases" / f"{rec['key']}.json").unlink(missing_ok=True)
    if mismatched:
        print(f"sweep: --overwrite: deleted {len(mismatched)} case files run with other "
              "settings; rerunning those of this grid", file=sys.stderr)  # fmt: skip
    keys = {c.key for c in cases}
    for path, why in bad:
        what = "rerunning it" if path.stem in keys else "ignored (not a case of this grid)"
        print(f"sweep: warning: {why}: {what}", file=sys.stderr)
    dropped = {id(rec) for rec, _ in mismatched}
    return {r["key"]: r for r in records if id(r) not in dropped}


def run_sweep(
    cases: Iterable[Case],
    out_dir: str | Path,
    backend: str | None = None,
    resolution: str = "rl",
    steps_per_cycle: int | None = None,
    tol: float = 1e-5,
    max_cycles: int = 200,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: bool = True,
    retry_failed: bool = True,
    *,
    solver: str | None = None,
    overwrite: bool = False,
) -> list[dict[str, Any]]:
    """Run the cases not yet on disk on dask and return all records of ``cases``.

    ``backend`` is ``"bem"`` (default) or ``"surrogate"`` (``solver`` is its deprecated
    name).
    ``scheduler`` is the address of a running dask scheduler; by default a LocalCluster
    with ``n_workers`` single-threaded worker processes (one per core) is started. Cases
    already finished under ``out_dir`` are skipped (failed ones are retried when
    ``retry_failed``), but only when they were run with the same solver, resolution,
    steps per cycle and tolerance: case files made with other settings raise ValueError
    (sweep into a new folder), unless ``overwrite`` says to delete and rerun them. A case
    file that is not a valid record is rerun, with a warning naming it.
    """
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm.auto import tqdm

    backend = _backend(backend, solver)
    steps_per_cycle = _steps(backend, resolution, steps_per_cycle)
    out = Path(out_dir)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    cases = list(dict.fromkeys(cases))
    done = _finished_cases(out, cases, backend, resolution, steps_per_cycle, tol, overwrite)
    pending = [
        c
        for c in cases
        if c.key not in done or (retry_failed and done[c.key].get("status") != "ok")
    ]
    # a fixed shuffle: a sweep stopped part-way has still sampled the whole grid evenly
    pending = [pending[i] for i in np.random.default_rng(0).permutation(len(pending))]
    options = dict(
        backend=backend, resolution=resolution, steps_per_cycle=steps_per_cycle,
        tol=tol, max_cycles=max_cycles,
    )  # fmt: skip
    write_json_atomic(
        out / "sweep.json", {"options": options, "n_cases": len(cases), "started": time.time()}
    )
    if pending:
        cluster = None
        if scheduler is None:
            workers = n_workers or os.cpu_count() or 1
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
        with Client(scheduler or cluster) as client:
            futures = client.map(
                _run_and_write, pending, out_dir=str(out), options=options, pure=False
            )
            bar = tqdm(total=len(pending), desc=f"sweep ({backend})", disable=not progress)
            for future in as_completed(futures):
                rec = future.result()
                done[rec["key"]] = rec
                bar.set_postfix_str(f"{rec['key']} {rec['status']}")
                bar.update()
            bar.close()
        if cluster is not None:
            cluster.close()
    write_table(out)
    return [done[c.key] for c in cases if c.key in done]


# ------------------------------------------------------------------------------------ CLI
def register(subparsers) -> None:
    """Add the ``sweep`` subcommand to the ``swimenv`` CLI."""
    p = add_subcommand(
        subparsers, "sweep", "the paper's self-propelled study (Table 1) on dask, resumable",
        __doc__,
    )  # fmt: skip
    add_arguments(p)
    p.set_defaults(func=_main)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """Arguments of the sweep (shared by ``swimenv sweep`` and ``python -m training.sweep``)."""
    p.add_argument("--out", default="runs/study", help="output folder (cases/, results.csv)")
    p.add_argument("--backend", choices=BACKENDS, default="bem", help="physics of each case")
    # the former name of --backend: still accepted, not shown
    p.add_argument("--solver", choices=BACKENDS, dest="backend", help=argparse.SUPPRESS)
    add_bem_numerics(p)
    for name, values in PAPER_GRID.items():
        p.add_argument(
            "--" + name.replace("_", "-"), type=float, nargs="+", default=values,
            help=f"values (default: the paper's {' '.join(f'{v:g}' for v in values)})",
        )  # fmt: skip
    p.add_argument("--mass-ratio", type=float, default=1.0, help="m* (paper: 1)")
    p.add_argument("--tol", type=float, default=1e-5, help="cruise criterion |C_T,net| <= tol")
    p.add_argument("--max-cycles", type=int, default=200, help="give up after this many cycles")
    p.add_argument("--scheduler", default=None, help="dask scheduler ADDRESS (default: local)")
    p.add_argument("--workers", type=int, default=None, help="local workers (default: cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--overwrite", action="store_true",
        help="delete and rerun case files of --out made with other settings (solver, "
        "resolution, steps per cycle, tol); without it such files are an error",
    )  # fmt: skip


def _main(args: argparse.Namespace) -> int:
    cases = grid(args.aspect_ratio, args.amplitude, args.frequency, args.lighthill, args.mass_ratio)
    start = time.perf_counter()
    records = run_sweep(
        cases,
        args.out,
        backend=args.backend,
        resolution=args.resolution,
        steps_per_cycle=args.steps_per_cycle,
        tol=args.tol,
        max_cycles=args.max_cycles,
        scheduler=args.scheduler,
        n_workers=args.workers,
        progress=not args.no_progress,
        overwrite=args.overwrite,
    )
    ok = sum(r["status"] == "ok" for r in records)
    print(
        f"{ok}/{len(cases)} cases at cruise, {len(records) - ok} failed, "
        f"{time.perf_counter() - start:.1f} s; table: {Path(args.out) / 'results.csv'}"
    )
    return 0 if ok == len(cases) else 1


if __name__ == "__main__":
    from training.cli import run_command
    from training.common.cli import HelpFormatter, plain

    parser = argparse.ArgumentParser(
        prog="python -m training.sweep", description=plain(__doc__), formatter_class=HelpFormatter
    )
    add_arguments(parser)
    sys.exit(run_command(parser.prog, _main, parser.parse_args()))
