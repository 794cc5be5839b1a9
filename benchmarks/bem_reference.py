"""Mesh- and dt-converged reference of the BEM on the check cases, by Richardson extrapolation.

Three levels refine the panels (chordwise, spanwise, tip) and the time step together by
~sqrt(2) each (h = 40 / n_chord: 1.43, 1, 0.71; ``paper`` is the middle level). Every check
case runs to cruise (|C_T,net| <= 1e-5, the paper's criterion) on each level; the cruise
speed and cycle-mean power are then extrapolated to h -> 0 from the three levels, assuming
f(h) = f* + C h^p with the observed order p (solved from the three values; the
extrapolation is reported only where the three levels converge monotonically, else the
finest level stands, flagged). Every (level, case) is written atomically to its own file
under ``benchmarks/results/bem_reference/``, so a killed run resumes where it stopped; the
summary (levels, per-case values, p, extrapolated values, the convergence table) is
``benchmarks/results/bem_reference.json``.

    python benchmarks/bem_reference.py run --workers 1       # ~1 h on one core
    python benchmarks/bem_reference.py summary               # table + bem_reference.json
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from training.common.io import atomic_write_json, read_json  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "bem_reference"
SUMMARY = ROOT / "benchmarks" / "results" / "bem_reference.json"
CHORD, FREQUENCY, MASS_RATIO = 0.1, 1.0, 1.0
#: Cruise criterion of the paper (|C_T,net| <= 1e-5) and a cap on the cycles.
TOL, MAX_CYCLES = 1e-5, 60
#: Cycles of the fixed-velocity case (its mean thrust settles to < 0.1 % by the fourth).
FIXED_CYCLES = 6

#: The levels: panels per side (chordwise x spanwise, tip rows) and steps per cycle, all
#: refined together, half-cosine chordwise spacing with the extrapolated Kutta condition.
LEVELS: dict[str, dict] = {
    "L1": {"n_chord": 28, "n_span": 14, "n_tip": 3, "steps": 35},
    "L2": {"n_chord": 40, "n_span": 20, "n_tip": 4, "steps": 50},  # = the paper preset
    "L3": {"n_chord": 56, "n_span": 28, "n_tip": 6, "steps": 70},
}
#: Coarser members of the same family (the two levels of the ``rl`` preset and one below),
#: run on the same cases to check that the family is in its asymptotic range down there;
#: not part of the extrapolation.
FAMILY: dict[str, dict] = {
    "F12": {"n_chord": 12, "n_span": 6, "n_tip": 2, "steps": 15, "free_wake_cycles": 1.0},
    "F16": {"n_chord": 16, "n_span": 8, "n_tip": 2, "steps": 20, "free_wake_cycles": 1.0},
    "F24": {"n_chord": 24, "n_span": 12, "n_tip": 3, "steps": 30, "free_wake_cycles": 1.0},
}
#: Other candidates measured against the reference: the former RL default (``coarse``
#: preset, cosine spacing, 30 steps, free wake 2 periods).
#: and the extrapolated ``rl`` preset itself (solver.bem.make_swimmer, its own 20 steps).
OTHERS: dict[str, dict] = {
    "coarse30": {"preset": "coarse", "steps": 30},
    "rl": {"preset": "rl", "steps": None},
    # one level past the reference, run on the cases whose order falls (a check of it)
    "L4": {"n_chord": 80, "n_span": 40, "n_tip": 8, "steps": 100},
}
ALL_LEVELS = {**LEVELS, **FAMILY, **OTHERS}


def check_cases() -> list[dict]:
    """The issue's check cases: self-propelled AR x A* at Li 0.1, two more Li, one fixed U."""
    cases = [
        {"mode": "self_propelled", "aspect_ratio": ar, "amplitude": a, "lighthill": 0.1}
        for ar in (1.0, 2.0, 4.0, 10.0, 1000.0)
        for a in (0.2, 0.4, 0.6)
    ]
    cases += [
        {"mode": "self_propelled", "aspect_ratio": 2.0, "amplitude": 0.4, "lighthill": li}
        for li in (0.05, 0.15)
    ]
    # fixed velocity at k = f c / U = 0.5
    cases.append(
        {
            "mode": "fixed_velocity",
            "aspect_ratio": 2.0,
            "amplitude": 0.4,
            "lighthill": 0.1,
            "k": 0.5,
        }
    )
    for c in cases:
        c["key"] = case_key(c)
    return cases


def case_key(case: dict) -> str:
    """File-name-safe identifier of a check case."""
    key = f"AR{case['aspect_ratio']:g}_A{case['amplitude']:g}_Li{case['lighthill']:g}"
    return key + (f"_fixed_k{case['k']:g}" if case["mode"] == "fixed_velocity" else "")


def level_h(level: str) -> float:
    """Refinement parameter h = 40 / n_chord (1 at the paper preset)."""
    return 40.0 / LEVELS[level]["n_chord"]


def run_one(level: str, case: dict, resolution=None, steps: int | None = None) -> dict:
    """Run one check case on one level (or on ``resolution``/``steps``) and return its record."""
    import numba

    from solver.bem import Resolution, make_swimmer
    from solver.laws.cruise import start_speed

    numba.set_num_threads(1)
    lv = ALL_LEVELS.get(level, {})
    extra = {"free_wake_cycles": lv["free_wake_cycles"]} if "free_wake_cycles" in lv else {}
    if resolution is None and "preset" in lv:
        resolution = lv["preset"]
    elif resolution is None:
        resolution = Resolution(lv["n_chord"], lv["n_span"], lv["n_tip"], chordwise="half_cosine")
    steps = lv.get("steps") if steps is None else steps
    ar, a, li = case["aspect_ratio"], case["amplitude"], case["lighthill"]
    start = time.perf_counter()
    if case["mode"] == "fixed_velocity":
        sw = make_swimmer(
            ar,
            li,
            chord=CHORD,
            mode="fixed_velocity",
            speed=FREQUENCY * CHORD / case["k"],
            resolution=resolution,
            steps_per_cycle=steps,
            **extra,
        )
        for _ in range(FIXED_CYCLES):
            st = sw.run_cycle(FREQUENCY, a)
        cycles, converged = FIXED_CYCLES, True
    else:
        u0 = start_speed(ar, a, li, FREQUENCY, CHORD)
        sw = make_swimmer(
            ar,
            li,
            mass_ratio=MASS_RATIO,
            chord=CHORD,
            initial_speed=u0,
            resolution=resolution,
            steps_per_cycle=steps,
            **extra,
        )
        res = sw.run_to_cruise(FREQUENCY, a, tol=TOL, max_cycles=MAX_CYCLES, progress=False)
        st, cycles, converged = res.stats, res.cycles, res.converged
    return {
        "level": level,
        "case": case,
        "steps_per_cycle": int(sw.steps_per_cycle),
        "n_panels": sum(int(m.mesh.n_panels) for m in getattr(sw, "levels", [sw])),
        "converged": bool(converged),
        "cycles": int(cycles),
        "speed": float(st.speed),
        "power": float(st.power),
        "thrust": float(st.thrust),
        "k": float(st.k),
        "C_T_net": float(st.C_T_net),
        "wall_time": time.perf_counter() - start,
    }


def _task(level: str, case: dict) -> str:
    path = OUT / level / f"{case['key']}.json"
    atomic_write_json(path, run_one(level, case), indent=1, sort_keys=True)
    return str(path)


def run(levels: list[str], workers: int) -> None:
    """Run every (level, case) not yet on disk, coarsest level first."""
    from tqdm.auto import tqdm

    todo = [
        (lv, c)
        for lv in levels
        for c in check_cases()
        if read_json(OUT / lv / f"{c['key']}.json") is None
    ]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(_task, lv, c) for lv, c in todo]
        for fut in tqdm(as_completed(futures), total=len(futures), desc="reference"):
            fut.result()


def richardson(h: list[float], f: list[float]) -> tuple[float, float | None]:
    """Extrapolate f(h) = f* + C h^p from three levels (h decreasing).

    Returns (f*, p); where the differences change sign (no monotone convergence) or p is
    outside (0.2, 4) the finest value is returned with p = None.
    """
    d1, d2 = f[0] - f[1], f[1] - f[2]
    if d1 == 0 or d2 == 0 or d1 * d2 < 0:
        return f[2], None

    def g(p: float) -> float:  # (h1^p - h2^p) / (h2^p - h3^p) - d1 / d2
        return (h[0] ** p - h[1] ** p) / (h[1] ** p - h[2] ** p) - d1 / d2

    lo, hi = 0.2, 4.0
    if g(lo) * g(hi) > 0:
        return f[2], None
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if g(lo) * g(mid) > 0 else (lo, mid)
    p = 0.5 * (lo + hi)
    c = d2 / (h[1] ** p - h[2] ** p)
    return f[2] - c * h[2] ** p, p


#: The scheme's formal order: its leading errors (the attached Kutta panel of 0.4 U dt, the
#: long half-cosine trailing-edge panels) are first order in h.
FORMAL_ORDER = 1.0
#: GCI safety factor of Roache (three levels, observed order used).
GCI_SAFETY = 1.25
QUANTITIES = ("speed", "power", "thrust")


def extrapolate(h: list[float], f: list[float]) -> dict:
    """Reference value of one quantity from three levels, with its order and uncertainty.

    The observed order p_obs comes from :func:`richardson`; the extrapolation from the two
    finest levels uses p = p_obs clipped to [FORMAL_ORDER, 2]: where the observed order
    is below the formal one (the local order of the low-AR speeds falls from ~1.1 at
    n_chord 12-24 to ~0.6 at 28-56: a second, slower error term) extrapolating with it
    would run far past the data, so the formal order is used and the difference to the
    p_obs extrapolation is reported as ``order_spread``. ``gci`` = 1.25 |f2 - f3| /
    (r^p - 1) relative to the reference (Roache's grid convergence index, fine level).
    """
    _, p_obs = richardson(h, f)
    if abs(f[1] - f[2]) <= 1e-12 * abs(f[2]):  # held fixed (the fixed-velocity speed)
        return {"levels": f, "order": p_obs, "order_used": None, "reference": f[2],
                "gci": 0.0, "order_spread": 0.0}  # fmt: skip
    p = FORMAL_ORDER if p_obs is None else min(max(p_obs, FORMAL_ORDER), 2.0)
    r = h[1] / h[2]
    ref = f[2] + (f[2] - f[1]) / (r**p - 1.0)
    ref_obs = ref if p_obs is None else f[2] + (f[2] - f[1]) / (r**p_obs - 1.0)
    return {
        "levels": f,
        "order": p_obs,
        "order_used": p,
        "reference": ref,
        "gci": GCI_SAFETY * abs(f[2] - f[1]) / (r**p - 1.0) / abs(ref),
        "order_spread": abs(ref_obs / ref - 1.0),
        "finest_minus_reference": f[2] / ref - 1.0,
    }


def summary() -> dict:
    """Per-case level values, observed orders and extrapolated references; writes the JSON."""
    levels = list(LEVELS)
    h = [level_h(lv) for lv in levels]
    rows = []
    for case in check_cases():
        recs = [read_json(OUT / lv / f"{case['key']}.json") for lv in levels]
        if any(r is None for r in recs):
            continue
        row = {"key": case["key"], "case": case}
        for q in QUANTITIES:
            row[q] = extrapolate(h, [r[q] for r in recs])
        row["converged"] = all(r["converged"] for r in recs)
        row["wall_time"] = [r["wall_time"] for r in recs]
        rows.append(row)
    out = {
        "description": __doc__.split("\n\n")[0],
        "command": "python benchmarks/bem_reference.py run && "
        "python benchmarks/bem_reference.py summary",
        "levels": {
            lv: {**LEVELS[lv], "h": level_h(lv), "chordwise": "half_cosine"} for lv in levels
        },
        "formal_order": FORMAL_ORDER,
        "frequency": FREQUENCY,
        "chord": CHORD,
        "mass_ratio": MASS_RATIO,
        "tol": TOL,
        "cases": rows,
    }
    atomic_write_json(SUMMARY, out, indent=1)
    return out


def print_table(out: dict) -> None:
    """Convergence table: values per level, observed order, reference, GCI and spread."""
    print(
        f"{'case':28s} {'q':6s} {'L1':>10s} {'L2':>10s} {'L3':>10s} {'p_obs':>5s} "
        f"{'ref':>10s} {'L2/ref-1':>9s} {'L3/ref-1':>9s} {'GCI':>6s} {'spread':>6s}"
    )
    for row in out["cases"]:
        for q in QUANTITIES:
            r = row[q]
            if r["order_used"] is None:
                continue  # held fixed (the speed of the fixed-velocity case)
            p = "-" if r["order"] is None else f"{r['order']:.2f}"
            v = r["levels"]
            print(
                f"{row['key']:28s} {q:6s} "
                + " ".join(f"{x:10.5g}" for x in v)
                + f" {p:>5s} {r['reference']:10.5g} {v[1] / r['reference'] - 1:+9.2%}"
                f" {v[2] / r['reference'] - 1:+9.2%} {r['gci']:6.1%} {r['order_spread']:6.1%}"
            )


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="cmd", required=True)
    p_run = sub.add_parser("run", help="run the levels (resumes)")
    p_run.add_argument("--levels", nargs="+", default=list(LEVELS), choices=list(ALL_LEVELS))
    p_run.add_argument("--workers", type=int, default=1)
    sub.add_parser("summary", help="extrapolate and write bem_reference.json")
    args = parser.parse_args(argv)
    if args.cmd == "run":
        run(args.levels, args.workers)
    out = summary()
    print_table(out)


if __name__ == "__main__":
    main()
