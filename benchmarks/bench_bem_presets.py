"""BEM presets: accuracy against the converged reference vs env cycles per second.

For each candidate numerics (the former RL default ``coarse`` at 30 steps, members of the
refinement family of ``benchmarks/bem_reference.py``, the ``paper`` preset and the
extrapolated ``rl`` preset):

* **speed**: env cycles per second on one core (one numba thread) at the cruise gait of
  AR 2, A* 0.4, Li 0.1, f 1 Hz, after ``warm`` cycles (the wake at its lumped size), the
  median of ``repeats`` cycles; for ``rl`` also through the registered env (``gym.make``).
* **breakdown** of a step: body solve (the wake potential at the collocation points and
  the dense products with the precomputed inverse), loads (Bernoulli, forces), roll-up
  (body-on-wake and wake-on-wake Biot-Savart) and bookkeeping (speed update, shedding,
  lumping), with the interactions per step and the rate they ran at, next to the kernel
  rates of ``bench_bem_speed.part_kernels`` measured in the same run;
* **accuracy**: cruise speed and cycle-mean power against the reference on every check
  case, read from the per-level records of ``bem_reference.py`` (run it first).

Writes ``bem_presets.json`` and ``bem_presets.png`` (error against the reference vs env
cycles per second) to ``benchmarks/results/local/`` (``--out
benchmarks/results/bem_presets.json`` regenerates the committed ones). Run: ``python
benchmarks/bench_bem_presets.py``; ``--replot`` only redraws the figure from the JSON.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import bem_reference as ref  # noqa: E402
from outputs import LOCAL, RESULTS, add_out_argument  # noqa: E402

from training.common.io import atomic_savefig, atomic_write_json, read_json  # noqa: E402

FIG = LOCAL / "bem_presets.png"
AR, AMP, LI, FREQ, CHORD = 2.0, 0.4, 0.1, 1.0, 0.1

#: candidate -> (record level in bem_reference, make_swimmer numerics keywords)
CANDIDATES: dict[str, tuple[str, dict]] = {
    "coarse, 30 steps (former default)": ("coarse30", {"resolution": "coarse",
                                                        "steps_per_cycle": 30}),
    "12x6, 15 steps": ("F12", {}),
    "16x8, 20 steps": ("F16", {}),
    "24x12, 30 steps": ("F24", {}),
    "28x14, 35 steps": ("L1", {}),
    "paper: 40x20, 50 steps": ("L2", {"resolution": "paper", "steps_per_cycle": 50}),
    "rl (12x6/15 + 16x8/20, extrapolated)": ("rl", {"resolution": "rl"}),
}  # fmt: skip


def _numerics(level: str, kwargs: dict) -> dict:
    """make_swimmer keywords of a candidate (family levels from bem_reference.LEVELS)."""
    if kwargs:
        return kwargs
    from solver.bem import Resolution

    lv = ref.ALL_LEVELS[level]
    res = Resolution(lv["n_chord"], lv["n_span"], lv["n_tip"], chordwise="half_cosine")
    out = {"resolution": res, "steps_per_cycle": lv["steps"]}
    if "free_wake_cycles" in lv:
        out["free_wake_cycles"] = lv["free_wake_cycles"]
    return out


class _PhaseTimer:
    """Wall time and call counts of the stepper's phases and kernels (patched in place)."""

    KERNELS = ("doublet_potential", "matvec", "body_velocity", "vortex_velocity")
    METHODS = ("_solve", "_loads", "_rollup", "_advance")

    def __init__(self) -> None:
        from solver.panel import stepper

        self.stepper = stepper
        self.times: dict[str, float] = {}
        self.work: dict[str, float] = {}
        self.saved: list = []

    def __enter__(self) -> _PhaseTimer:
        st = self.stepper
        for name in self.KERNELS:
            self._wrap(st, name, self._count(name))
        for name in self.METHODS:
            self._wrap(st.Swimmer, name, None)
        return self

    def __exit__(self, *exc) -> None:
        for owner, name, orig in self.saved:
            setattr(owner, name, orig)

    def _count(self, name: str):
        # interactions of one call: targets x sources
        if name == "doublet_potential":
            return lambda pts, quads, mu, far: len(pts) * len(quads)
        if name == "matvec":
            return lambda a, x: a.size
        if name == "body_velocity":
            return lambda pts, panels, *a: len(pts) * panels.n
        return lambda pts, a, *rest: len(pts) * len(a)

    def _wrap(self, owner, name: str, count) -> None:
        orig = getattr(owner, name)
        times, work = self.times, self.work

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            out = orig(*args, **kwargs)
            times[name] = times.get(name, 0.0) + time.perf_counter() - t0
            if count is not None:
                work[name] = work.get(name, 0.0) + count(*args)
            return out

        self.saved.append((owner, name, orig))
        setattr(owner, name, timed)


def measure_speed(kwargs: dict, warm: int, repeats: int) -> dict:
    """Cycles per second and the per-step breakdown of one candidate (one thread)."""
    import numba

    from solver.bem import make_swimmer
    from solver.laws.cruise import start_speed

    numba.set_num_threads(1)
    sw = make_swimmer(AR, LI, chord=CHORD, initial_speed=start_speed(AR, AMP, LI, FREQ, CHORD),
                      **kwargs)  # fmt: skip
    for _ in range(warm):
        sw.run_cycle(FREQ, AMP)
    walls = []
    with _PhaseTimer() as timer:
        for _ in range(repeats):
            t0 = time.perf_counter()
            sw.run_cycle(FREQ, AMP)
            walls.append(time.perf_counter() - t0)
    levels = getattr(sw, "levels", [sw])
    steps = repeats * sum(lv.steps_per_cycle for lv in levels)  # steps of all levels
    ms = {k: 1e3 * v / steps for k, v in timer.times.items()}
    t = timer.times
    phases = {
        "wake_potential": ms.get("doublet_potential", 0.0),
        "body_solve_products": ms.get("matvec", 0.0),
        "solve_other": ms["_solve"] - ms.get("doublet_potential", 0) - ms.get("matvec", 0),
        "loads": ms["_loads"],
        "rollup_body_on_wake": ms.get("body_velocity", 0.0),
        "rollup_wake_on_wake": ms.get("vortex_velocity", 0.0),
        "rollup_other": ms["_rollup"] - ms.get("body_velocity", 0) - ms.get("vortex_velocity", 0),
        "bookkeeping": ms["_advance"],
    }
    cycle = float(np.median(walls))
    # the rest of a step: pose, wake placement, the step record and the Python between
    phases["outside_phases"] = 1e3 * sum(walls) / steps - sum(ms[m] for m in _PhaseTimer.METHODS)
    rates = {k: timer.work[k] / t[k] / 1e6 for k in timer.work if t.get(k)}
    return {
        "cycles_per_s": 1.0 / cycle,
        "cycle_wall_s": walls,
        "ms_per_step": phases,
        "step_ms_total": 1e3 * sum(walls) / steps,
        "M_interactions_per_s": rates,
        "body_panels": sum(int(lv.mesh.n_panels) for lv in levels),
        "wake_panels": sum(int(lv.wake.n_panels) for lv in levels),
    }


def measure_env(warm: int, repeats: int) -> float:
    """Env steps (cycles) per second of the registered env at its default BEM numerics."""
    import gymnasium as gym

    import swimenv  # noqa: F401
    from agents.baselines import gait_to_action
    from solver.laws.cruise import start_speed
    from swimenv.envs.config import make_config

    u0 = start_speed(AR, AMP, LI, FREQ, CHORD)
    env = gym.make(swimenv.ENV_ID, backend="bem", aspect_ratio=AR, lighthill=LI,
                   target_speed=u0, initial_speed=u0)  # fmt: skip
    action = gait_to_action(make_config({"backend": "bem", "aspect_ratio": AR, "lighthill": LI}),
                            FREQ, AMP)  # fmt: skip
    env.reset(seed=0)
    for _ in range(warm):
        env.step(action)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        env.step(action)
        walls.append(time.perf_counter() - t0)
    return 1.0 / float(np.median(walls))


def accuracy(level: str) -> dict:
    """Cruise speed and power of a candidate's records against the reference, per case.

    Read from the records on disk, so rerunning ``bem_reference.py summary`` (a new
    reference) and then ``--errors-only`` refreshes the errors without new timings.
    """
    summary = read_json(ref.SUMMARY)
    if summary is None:
        return {}
    out = {}
    for row in summary["cases"]:
        rec = read_json(ref.OUT / level / f"{row['key']}.json")
        if rec is None:
            continue
        out[row["key"]] = {q: rec[q] / row[q]["reference"] - 1.0 for q in ("speed", "power")}
    return out


def worst_errors(candidate: dict) -> dict[str, float]:
    """Largest |error| of speed and power over the check cases (NaN without records)."""
    errs = candidate["errors"].values()
    return {
        q: max((abs(e[q]) for e in errs if q in e), default=float("nan"))
        for q in ("speed", "power")
    }


def table_rows(result: dict) -> list[str]:
    """The README's preset table: name, env cycles/s, max |speed| and |power| errors."""
    rows = []
    for name, c in result["candidates"].items():
        w = worst_errors(c)
        rows.append(
            f"| {name} | {c['speed']['cycles_per_s']:.1f} | {100 * w['speed']:.1f} % "
            f"| {100 * w['power']:.1f} % |"
        )
    return rows


#: Errors below this [%] are drawn at it: a log axis otherwise spans many decades for a
#: candidate that is its own reference on a case (an error of ~1e-14 %).
ERROR_FLOOR_PERCENT = 0.01
#: The speed at which the BEM env trains in reasonable time (the ``rl`` preset's goal).
RL_SPEED_GOAL = 10.0


def prescribed_speed_cases() -> set[str]:
    """Keys of the check cases whose speed is prescribed (fixed velocity): their speed
    error is zero by construction and is left out of the speed panel."""
    summary = read_json(ref.SUMMARY) or {}
    keys = {
        row["key"]
        for row in summary.get("cases", [])
        if row.get("case", {}).get("mode") == "fixed_velocity"
    }
    return keys


def plot(result: dict, path: Path = FIG) -> Path:
    """Write :func:`figure` of ``result`` to ``path``; returns the path."""
    path = Path(path)
    atomic_savefig(figure(result), path, dpi=110)
    return path


def figure(result: dict):
    """Max |error| against the reference vs env cycles per second, one point per candidate
    (mean and min-max over the check cases; speed over the self-propelled ones)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fixed = prescribed_speed_cases()
    floor = ERROR_FLOOR_PERCENT
    fig = Figure(figsize=(11, 4.4))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, 2, sharex=True)
    for ax, q, goal in ((axes[0], "speed", 0.015), (axes[1], "power", 0.03)):
        counts, lows = set(), []
        for name, c in result["candidates"].items():
            errs = [
                abs(e[q])
                for key, e in c["errors"].items()
                if q in e and not (q == "speed" and key in fixed)
            ]
            if not errs:
                continue
            counts.add(len(errs))
            x = c["speed"]["cycles_per_s"]
            mean, lo, hi = (max(100 * v, floor) for v in (np.mean(errs), min(errs), max(errs)))
            lows.append(lo)
            ax.errorbar(x, mean, yerr=[[mean - lo], [hi - mean]], fmt="o", capsize=3,
                        label=name)  # fmt: skip
        ax.axhline(100 * goal, color="k", ls="--", lw=1, label=f"goal {100 * goal:g} %")
        ax.axvline(RL_SPEED_GOAL, color="grey", ls=":", lw=1,
                   label=f"{RL_SPEED_GOAL:g} env cycles/s (training speed goal)")  # fmt: skip
        n = "/".join(str(k) for k in sorted(counts))
        what = "self-propelled check cases" if q == "speed" else "check cases"
        ax.set(xscale="log", yscale="log", xlabel="env cycles per second (one core)",
               ylabel=f"|{q} error| vs reference [%] (mean, min-max)",
               title=f"cruise {q}: {n} {what}")  # fmt: skip
        if lows:
            ax.set_ylim(bottom=0.5 * min(lows))
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle(
        "BEM numerics: accuracy against the converged reference vs speed "
        f"(errors below {floor:g} % drawn at {floor:g} %; the fixed-velocity case's "
        "speed is prescribed)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--warm", type=int, default=10, help="cycles before timing")
    ap.add_argument("--repeats", type=int, default=5, help="timed cycles (median)")
    ap.add_argument("--no-kernels", action="store_true", help="skip the kernel rates")
    ap.add_argument(
        "--errors-only",
        action="store_true",
        help="keep the timings of --source, redo the errors and the figure",
    )
    ap.add_argument(
        "--replot",
        action="store_true",
        help="only draw the figure of --source (no BEM, no JSON written)",
    )
    ap.add_argument("--source", type=Path, default=RESULTS / "bem_presets.json",
                    help="the JSON that --errors-only and --replot read (default: the "
                    "committed benchmarks/results/bem_presets.json)")  # fmt: skip
    add_out_argument(ap, "bem_presets.json", what="result file; the figure goes beside it")
    return ap


def main(argv: list[str] | None = None) -> None:
    """Measure (or re-read) the candidates, print the table, write the JSON and figure."""
    args = build_parser().parse_args(argv)
    out, fig = args.out, args.out.with_suffix(".png")
    if args.replot:
        print("wrote", plot(read_json(args.source), fig))
        return
    if args.errors_only:
        result = read_json(args.source)
        for c in result["candidates"].values():
            c["errors"] = accuracy(c["level"])
        atomic_write_json(out, result, indent=1)
        print("\n".join(table_rows(result)), "\nwrote", out, plot(result, fig))
        return
    result: dict = {"machine": {"cpu_count": os.cpu_count(),
                                "load_average_at_start": os.getloadavg()},
                    "case": {"aspect_ratio": AR, "amplitude": AMP, "lighthill": LI,
                             "frequency": FREQ}, "candidates": {}}  # fmt: skip
    if not args.no_kernels:
        import bench_bem_speed

        result["kernels"] = bench_bem_speed.part_kernels()
    for name, (level, kwargs) in CANDIDATES.items():
        speed = measure_speed(_numerics(level, kwargs), args.warm, args.repeats)
        result["candidates"][name] = {"level": level, "speed": speed, "errors": accuracy(level)}
        errs = result["candidates"][name]["errors"].values()
        worst = {
            q: max((abs(e[q]) for e in errs), default=float("nan")) for q in ("speed", "power")
        }
        print(f"{name:40s} {speed['cycles_per_s']:7.2f} cycles/s  max |err| speed "
              f"{worst['speed']:6.1%} power {worst['power']:6.1%}", flush=True)  # fmt: skip
    result["env_rl_cycles_per_s"] = measure_env(args.warm, args.repeats)
    print(f"registered env (rl): {result['env_rl_cycles_per_s']:.2f} cycles/s")
    result["machine"]["load_average_after"] = os.getloadavg()
    atomic_write_json(out, result, indent=1)
    print("wrote", out, plot(result, fig))


if __name__ == "__main__":
    main()
