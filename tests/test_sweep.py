"""The study sweep (dask, atomic per-case files, resume after a kill) and the refit."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from solver.laws.cruise import cruise
from solver.laws.scaling import NUMERICAL, get_coefficients
from training.study.fit import fit_sweep
from training.study.sweep import PAPER_GRID, Case, grid, load_records, run_case, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def test_paper_grid_has_270_cases():
    cases = grid()
    assert len(cases) == 270 == np.prod([len(v) for v in PAPER_GRID.values()])
    assert len({c.key for c in cases}) == 270


def test_surrogate_case_reaches_cruise_criterion():
    case = Case(2.0, 0.4, 1.0, 0.1)
    rec = run_case(case, backend="surrogate")
    assert rec["status"] == "ok"
    assert abs(rec["C_T_net"]) <= 1e-5
    expected = cruise(2.0, 0.4, 0.1)
    assert rec["k"] == pytest.approx(expected.k, rel=1e-4)
    assert rec["C_T"] == pytest.approx(expected.C_T, rel=1e-4)
    assert rec["C_P"] == pytest.approx(expected.C_P, rel=1e-4)
    # dynamic-pressure forms: C_T,dyn = 2 St^2 C_T = Li at cruise
    assert rec["C_T_dyn"] == pytest.approx(2 * rec["St"] ** 2 * rec["C_T"], rel=1e-12)
    assert rec["C_T_dyn"] == pytest.approx(0.1, rel=1e-4)


def test_failed_case_is_recorded_not_raised():
    rec = run_case(Case(2.0, 0.4, 1.0, 0.1), backend="surrogate", max_cycles=1)
    assert rec["status"] == "failed" and "no cruise" in rec["error"]


def _strip(records):
    return [{k: v for k, v in r.items() if k != "wall_time"} for r in records]


def test_sweep_writes_atomically_and_skips_finished_cases(tmp_path):
    cases = grid([1.0, 2.0], [0.3], [1.0], [0.1])
    first = run_sweep(cases, tmp_path, backend="surrogate", n_workers=1, progress=False)
    assert [r["status"] for r in first] == ["ok", "ok"]
    files = sorted((tmp_path / "cases").glob("*.json"))
    assert [f.stem for f in files] == sorted(c.key for c in cases)
    assert not list((tmp_path / "cases").glob("*.tmp"))
    stamp = [f.stat().st_mtime_ns for f in files]
    again = run_sweep(cases, tmp_path, backend="surrogate", n_workers=1, progress=False)
    assert [f.stat().st_mtime_ns for f in files] == stamp  # nothing rerun
    assert _strip(again) == _strip(first)
    assert (tmp_path / "results.csv").read_text().count("\n") == 3


def test_killed_sweep_resumes_to_identical_results(tmp_path):
    """SIGKILL a sweep mid-way (client, scheduler and workers); the rerun finishes the rest
    and the results equal those of an uninterrupted sweep."""
    args = ["--backend", "surrogate", "--workers", "2", "--no-progress"]
    grid_args = ["--aspect-ratio", "1", "2", "4", "8", "1000", "--lighthill", "0.05", "0.1"]
    n_cases = 5 * 5 * 2 * 2
    killed = tmp_path / "killed"
    cmd = [sys.executable, "-m", "training.study.sweep", "--out", str(killed), *args, *grid_args]
    proc = subprocess.Popen(cmd, cwd=ROOT, start_new_session=True)
    deadline = time.time() + 120
    cases_dir = killed / "cases"
    while time.time() < deadline:
        n = len(list(cases_dir.glob("*.json"))) if cases_dir.is_dir() else 0
        if n >= 3 or proc.poll() is not None:
            break
        time.sleep(0.005)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = load_records(killed)
    assert 0 < len(partial) < n_cases, "the sweep was not interrupted mid-way"
    assert all(json.loads(p.read_text()) for p in cases_dir.glob("*.json"))  # no torn files

    resumed = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert resumed.returncode == 0, resumed.stderr[-2000:]
    clean = tmp_path / "clean"
    cmd_clean = [
        sys.executable,
        "-m",
        "training.study.sweep",
        "--out",
        str(clean),
        *args,
        *grid_args,
    ]
    assert subprocess.run(cmd_clean, cwd=ROOT, capture_output=True, timeout=240).returncode == 0
    assert _strip(load_records(killed)) == _strip(load_records(clean))
    assert len(load_records(clean)) == n_cases


def test_fit_recovers_numerical_set_from_surrogate_sweep(tmp_path):
    """The surrogate swims on the NUMERICAL laws, so refitting its cruise records must give
    back the NUMERICAL constants and a perfect collapse (end-to-end check of the pipeline)."""
    cases = grid([1.0, 2.0, 6.0, 1000.0], [0.2, 0.4, 0.6], [1.0], [0.05, 0.15])
    run_sweep(cases, tmp_path, backend="surrogate", n_workers=1, progress=False)
    study = fit_sweep(tmp_path, name="refit", save=tmp_path / "refit.json", plots=True)
    fitted = get_coefficients(str(tmp_path / "refit.json"))
    # cruise is stopped at |C_T,net| <= 1e-5, which bounds the error of the records
    np.testing.assert_allclose(fitted.thrust, NUMERICAL.thrust, rtol=2e-3)
    np.testing.assert_allclose(fitted.power, NUMERICAL.power, rtol=2e-3)
    assert study["collapse"]["full"]["thrust_max_dev"] < 1e-3
    assert study["collapse"]["full"]["power_max_dev"] < 1e-3
    # without the circulatory correction the thrust data do not collapse
    assert study["collapse"]["added_mass"]["thrust_max_dev"] > 0.05
    for png in study["figures"]:
        assert Path(png).stat().st_size > 10_000


def test_backend_option_and_the_deprecated_solver_alias():
    from training.cli import build_parser

    parser = build_parser()
    assert parser.parse_args(["sweep", "--backend", "surrogate"]).backend == "surrogate"
    # the former --solver still works, hidden from --help
    assert parser.parse_args(["sweep", "--solver", "surrogate"]).backend == "surrogate"
    assert parser.parse_args(["sweep"]).backend == "bem"
    case = Case(2.0, 0.4, 1.0, 0.1)
    with pytest.warns(DeprecationWarning, match="backend"):
        old = run_case(case, solver="surrogate")
    new = run_case(case, backend="surrogate")
    assert old["solver"] == new["solver"] == "surrogate" and old["speed"] == new["speed"]
    with pytest.raises(ValueError, match="backend"):
        run_case(case, backend="panel")
