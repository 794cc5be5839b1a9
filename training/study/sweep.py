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
the table of all finished cases. Every input is checked before the first case runs (a bad
value is an error, not a failed record), and ``--out`` is locked while the sweep writes: a
second sweep into it is refused, naming the running one's pid.

    swimenv sweep --out runs/study --backend bem --resolution rl
    swimenv sweep --out runs/quick --backend surrogate --aspect-ratio 1 2 --lighthill 0.1

A record names its backend in the field ``solver`` (the name the committed study files
under ``benchmarks/results/`` use).
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import time
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from swimenv.dask_cluster import probe_scheduler
from training.common.cases import FIELDS, scan_cases
from training.common.cli import (
    BEM_RESOLUTIONS,
    MAX_CYCLES,
    add_bem_numerics,
    add_subcommand,
    float_arg,
    int_arg,
    output_dir_arg,
    threads_arg,
)
from training.common.io import atomic_path, output_lock, read_json
from training.study.sweep_case import (
    BACKENDS,
    CHORD,
    DENSITY,
    INPUT_RANGES,
    PAPER_GRID,
    SOLVERS,
    Case,
    _backend,
    _numerics,
    _run_and_write,
    _steps,
    check_cases,
    grid,
    run_case,
    write_json_atomic,
)

__all__ = [
    "BACKENDS",
    "CHORD",
    "DENSITY",
    "FIELDS",
    "INPUT_RANGES",
    "SOLVERS",
    "PAPER_GRID",
    "Case",
    "check_cases",
    "grid",
    "load_records",
    "register",
    "run_case",
    "run_sweep",
    "write_json_atomic",
]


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
    file that is not a valid record is rerun, with a warning naming it. Every input is
    checked before any case runs (:func:`check_cases`), and ``out_dir`` is locked while
    the sweep writes (:func:`training.common.io.output_lock`): a second sweep into it
    gets an error naming the running one.
    """
    backend = _backend(backend, solver)
    if backend == "bem" and isinstance(resolution, str) and resolution not in BEM_RESOLUTIONS:
        raise ValueError(f"resolution must be one of {BEM_RESOLUTIONS}, got {resolution!r}")
    steps_per_cycle = _steps(backend, resolution, steps_per_cycle)
    if not (np.isfinite(tol) and 0 < tol < 1):
        raise ValueError(f"tol must lie in (0, 1), got {tol!r}")
    if isinstance(max_cycles, bool) or not isinstance(max_cycles, int) or max_cycles < 1:
        raise ValueError(f"max_cycles must be an integer >= 1, got {max_cycles!r}")
    cases = list(dict.fromkeys(cases))
    check_cases(cases, backend)
    with output_lock(out_dir, "swimenv sweep") as out:
        return _sweep(cases, out, backend, resolution, steps_per_cycle, tol, max_cycles,
                      scheduler, n_workers, progress, retry_failed, overwrite)  # fmt: skip


#: How long a scheduler address may take to answer as a dask scheduler [s].
SCHEDULER_TIMEOUT_S = 10.0


def _connect(scheduler: str):
    """A dask Client of the scheduler at ``scheduler``; ValueError (one line) when none
    answers there, raised before the sweep writes anything."""
    from dask.distributed import Client

    try:
        # the probe bounds the handshake too: Client alone waits for ever on a silent server
        probe_scheduler(scheduler, SCHEDULER_TIMEOUT_S)
        return Client(scheduler, timeout=SCHEDULER_TIMEOUT_S)
    except (OSError, TimeoutError) as exc:  # an address with no scheduler behind it
        why = " ".join(str(exc).split())
        raise ValueError(f"cannot reach the dask scheduler {scheduler}: {why}") from None


def _sweep(cases, out, backend, resolution, steps_per_cycle, tol, max_cycles, scheduler,
           n_workers, progress, retry_failed, overwrite) -> list[dict[str, Any]]:  # fmt: skip
    remote = _connect(scheduler) if scheduler is not None else None
    try:
        return _run_pending(cases, out, backend, resolution, steps_per_cycle, tol, max_cycles,
                            remote, n_workers, progress, retry_failed, overwrite)  # fmt: skip
    finally:
        if remote is not None:
            remote.close()


def _run_pending(cases, out, backend, resolution, steps_per_cycle, tol, max_cycles, remote,
                 n_workers, progress, retry_failed, overwrite) -> list[dict[str, Any]]:  # fmt: skip
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm.auto import tqdm

    (out / "cases").mkdir(parents=True, exist_ok=True)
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
        if remote is None:
            workers = n_workers or os.cpu_count() or 1
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
        client = remote or Client(cluster)
        try:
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
        finally:
            if cluster is not None:
                client.close()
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
    """Arguments of the sweep (shared by ``swimenv sweep`` and ``python -m
    training.study.sweep``)."""
    p.add_argument(
        "--out",
        type=output_dir_arg,
        default="runs/study",
        help="output folder (cases/, results.csv)",
    )
    p.add_argument("--backend", choices=BACKENDS, default="bem", help="physics of each case")
    # the former name of --backend: still accepted, not shown
    p.add_argument("--solver", choices=BACKENDS, dest="backend", help=argparse.SUPPRESS)
    add_bem_numerics(p)
    for name, values in PAPER_GRID.items():
        lo, hi, lo_open = INPUT_RANGES[name]
        p.add_argument(
            "--" + name.replace("_", "-"), type=float_arg(lo, hi, lo_open=lo_open), nargs="+",
            default=values,
            help=f"values (default: the paper's {' '.join(f'{v:g}' for v in values)})",
        )  # fmt: skip
    lo, hi, _ = INPUT_RANGES["mass_ratio"]
    p.add_argument("--mass-ratio", type=float_arg(lo, hi, lo_open=True), default=1.0,
                   help="m* (paper: 1; the BEM needs >= 0.1)")  # fmt: skip
    p.add_argument("--tol", type=float_arg(0, 1, lo_open=True, hi_open=True), default=1e-5,
                   help="cruise criterion |C_T,net| <= tol")  # fmt: skip
    p.add_argument("--max-cycles", type=int_arg(1, MAX_CYCLES), default=200,
                   help="give up after this many cycles")  # fmt: skip
    p.add_argument("--scheduler", default=None, help="dask scheduler ADDRESS (default: local)")
    p.add_argument("--workers", type=threads_arg, default=None,
                   help="local workers, one case each (default: cores)")  # fmt: skip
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
        prog="python -m training.study.sweep",
        description=plain(__doc__),
        formatter_class=HelpFormatter,
    )
    add_arguments(parser)
    sys.exit(run_command(parser.prog, _main, parser.parse_args()))
