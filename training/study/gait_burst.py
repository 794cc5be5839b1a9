"""Burst-and-coast on the BEM: energy per distance against continuous swimming at one speed.

For each Lighthill number Li and duty cycle DC the ``intermittent`` stroke (one sine period
in DC/f, then theta = 0 for the rest of the 1/f cycle) cruises self-propelled at 1 Hz on the
``rl`` preset (AR 2, m* 1); its energy per distance is E = P / U (cycle means of the periodic
state) [J/m]. Continuous swimming at the same mean speed U is the sinusoid whose 1 Hz cruise
(U_1, P_1), played at f = U / U_1 (U ~ f, P ~ f^3 at a fixed stroke), reaches U: at the
burst's own amplitude A* (the comparison of Akoz & Moored 2018) and the best over an A*
grid of the env's box. DC = 1 is the sinusoid itself (the check that the ratio is 0).

The burst of DC 0.25 gets a quarter of the preset's 15 and 20 steps per cycle; the run is
repeated with every level's steps multiplied by ``step_factor`` (4 by default: 15-20 steps
per burst) at DC 0.25 and 1 for every Li (and 0.5 at ``li_check``), and with the ``paper``
preset at ``li_check`` (DC 0.25), and the change of the ratio is stated as its error.
Measured (AR 2, A* 0.4): the sinusoid (DC 1) is step-converged, the bursts are not: at
Li 0.1 the ratio moves +98 / -0 / +67 % (DC 0.25) and +37 / +13 / +38 % (DC 0.5) with
the steps x1 / x4 / x8, so no burst-and-coast saving or cost on this BEM is larger than
its resolution error. The cause, checked on one cheap case (:func:`burst_dt_sequence`,
fixed velocity, coarse mesh, duty 0.5): the burst's rate jump. Its start puts one power
sample ~1/dt (an impulsive added-mass moment times the full rate), a finite work per
cycle that the end's jump (rate 0 after it) does not mirror; the cycle-mean power moves
-5.8 / +2.8 / +3.4 % at 40 -> 80 -> 160 -> 320 steps. The rate-continuous
:func:`smooth_burst` has no spike and moves +0.7 % at 80 -> 160 (the sinusoid +0.6 %)
but +4.6 % at 160 -> 320 (the sinusoid +0.6 %), so the jump is not the only cause;
below 80 steps its third harmonic is not resolved (-47 / -19 % at 20 -> 40 -> 80). Writes
``burst_coast.json`` and ``burst_coast.png`` (atomically); cruises cached in
``points.json`` like the search's.
"""

from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from solver import validate
from training.common.io import atomic_savefig, atomic_write_json, output_lock
from training.study.gait_search import BemCruise, PointCache

__all__ = [
    "AKOZ_MOORED_2018",
    "burst_dt_sequence",
    "energy_ratios",
    "run_burst_coast",
    "smooth_burst",
]

#: What Akoz & Moored (2018, J. Fluid Mech., arXiv:1703.06185) report in their abstract
#: (2D inviscid BEM, virtual body, a foil pitching intermittently about its leading edge).
AKOZ_MOORED_2018 = [
    "intermittent swimming can save as much as 60 % of the energy of continuous swimming "
    "at the same speed (an inviscid 'Garrick' mechanism: a lower duty cycle raises the "
    "ratio of added-mass thrust to circulatory drag-inducing forces)",
    "the inviscid savings increase with the amplitude of motion",
    "the savings increase with decreasing Lighthill number",
    "they switch to an energetic cost above continuous swimming for sufficiently low duty cycle",
]
#: The sinusoids' A* grid over which the best continuous swimmer at a speed is taken.
SINE_GRID = (0.2, 0.3, 0.4, 0.5, 0.6)


def energy_ratios(
    burst: dict[str, Any], sines: dict[float, dict[str, Any]], amplitude: float
) -> dict[str, Any]:
    """E = P/U of a 1 Hz burst cruise ``burst`` against the sinusoids ``sines`` (A* ->
    1 Hz cruise) at its mean speed: ``vs_same_amplitude`` = E / E_sine(A*) - 1 and
    ``vs_best_sine`` = E / min over the grid - 1 (None where a cruise failed)."""
    u, p = burst.get("unit_speed"), burst.get("unit_power")
    if burst.get("error") or not u or not p:
        return {
            "speed": u,
            "power": p,
            "energy_per_distance": None,
            "vs_same_amplitude": None,
            "vs_best_sine": None,
        }
    e = p / u

    def e_sine(rec: dict[str, Any]) -> float | None:
        if rec.get("error") or not rec.get("unit_speed"):
            return None
        f = u / rec["unit_speed"]
        return rec["unit_power"] * f**3 / u

    same = e_sine(sines[amplitude])
    grid = {a: e_sine(r) for a, r in sines.items()}
    ok = {a: v for a, v in grid.items() if v is not None}
    best_a = min(ok, key=ok.get) if ok else None
    return {
        "speed": u,
        "power": p,
        "energy_per_distance": e,
        "vs_same_amplitude": None if same is None else e / same - 1.0,
        "vs_best_sine": None if best_a is None else e / ok[best_a] - 1.0,
        "best_sine_amplitude": best_a,
        "best_sine_frequency": None if best_a is None else u / sines[best_a]["unit_speed"],
    }


def _sines(bem: BemCruise, cache: PointCache, amplitudes) -> dict[float, dict[str, Any]]:
    return {a: cache.get(bem, "sine", a, (), bem.key("sine", a, ())) for a in amplitudes}


def _burst(bem: BemCruise, cache: PointCache, amplitude: float, duty: float) -> dict[str, Any]:
    return cache.get(
        bem, "intermittent", amplitude, (duty,), bem.key("intermittent", amplitude, (duty,))
    )


def run_burst_coast(
    out: str | Path,
    aspect_ratio: float = 2.0,
    lighthills: tuple[float, ...] = (0.05, 0.1, 0.2, 0.4),
    duties: tuple[float, ...] = (0.25, 0.5, 0.75, 1.0),
    amplitude: float = 0.4,
    tol: float = 1e-5,
    progress: bool = True,
    step_factor: int = 4,
    li_check: float = 0.1,
    base_factor: int = 1,
) -> dict[str, Any]:
    """The burst-and-coast table (module docstring) over ``lighthills`` x ``duties`` at
    ``amplitude``; writes ``burst_coast.json`` and ``.png`` under ``out``; returns it.
    ``base_factor`` > 1 runs the table itself with the rl levels' steps multiplied by it
    (the check then at ``base_factor * step_factor``) and writes
    ``burst_coast_steps<base_factor>.json`` and ``.png``."""
    base_factor = validate.integer("base_factor", base_factor, lo=1, hi=16)
    step_factor = validate.integer("step_factor", step_factor, lo=2, hi=16)
    for d in duties:
        if not 0.0 < d <= 1.0:
            raise ValueError(f"duty cycles must lie in (0, 1], got {d!r}")
    if amplitude not in SINE_GRID:
        raise ValueError(f"amplitude must be one of the sine grid {SINE_GRID}, got {amplitude!r}")
    out = Path(out)
    t0 = time.perf_counter()
    rows, checks = [], []
    with output_lock(out, "gait-search burst-and-coast"):
        cache = PointCache(out / "points.json")
        for li in lighthills:
            bem = BemCruise(aspect_ratio, li, tol=tol, step_factor=base_factor)
            sines = _sines(bem, cache, SINE_GRID)
            for d in duties:
                rec = _burst(bem, cache, amplitude, d)
                row = {
                    "lighthill": li,
                    "duty": d,
                    "cycles": rec.get("cycles"),
                    "error": rec.get("error"),
                    **energy_ratios(rec, sines, amplitude),
                }
                rows.append(row)
                if progress:
                    print(
                        f"burst Li {li} DC {d}: E/E_sine-1 {row['vs_same_amplitude']}, "
                        f"vs best {row['vs_best_sine']}",
                        flush=True,
                    )
            # the time-step check: every level at step_factor x its steps
            fine = replace(bem, step_factor=base_factor * step_factor)
            fs = _sines(fine, cache, (amplitude,))
            checked = [min(duties), 1.0] + [0.5] * (li == li_check and 0.5 in duties)
            for d in checked:
                r1 = (
                    next(r for r in rows if r["lighthill"] == li and r["duty"] == d)
                    if d in duties
                    else None
                )
                r4 = energy_ratios(_burst(fine, cache, amplitude, d), fs, amplitude)
                checks.append(_check(f"rl, steps x{base_factor * step_factor}", li, d, r1, r4))
            if li == li_check:
                paper = replace(bem, resolution="paper", step_factor=1)
                ps = _sines(paper, cache, (amplitude,))
                for d in (min(duties),):
                    r1 = next(r for r in rows if r["lighthill"] == li and r["duty"] == d)
                    rp = energy_ratios(_burst(paper, cache, amplitude, d), ps, amplitude)
                    checks.append(_check("paper preset", li, d, r1, rp))
        result = {
            "what": "burst-and-coast energy per distance E = P/U against continuous "
            "sinusoidal swimming at the same mean speed (BEM, self-propelled periodic state)",
            "aspect_ratio": aspect_ratio,
            "amplitude": amplitude,
            "mass_ratio": 1.0,
            "resolution": "rl",
            "step_factor": base_factor,
            "tol": tol,
            "sine_grid": list(SINE_GRID),
            "rows": rows,
            "resolution_checks": checks,
            "akoz_moored_2018": AKOZ_MOORED_2018,
            "wall_time_s": time.perf_counter() - t0,
        }
        name = "burst_coast" + ("" if base_factor == 1 else f"_steps{base_factor}")
        atomic_write_json(out / f"{name}.json", result)
        plot_burst(result, out / f"{name}.png")
    return result


def _check(what: str, li: float, duty: float, base: dict | None, other: dict) -> dict[str, Any]:
    """One resolution check: the ratio at the base numerics, at ``other``, and the change."""
    b = None if base is None else base.get("vs_same_amplitude")
    o = other.get("vs_same_amplitude")
    return {
        "numerics": what,
        "lighthill": li,
        "duty": duty,
        "base": b,
        "check": o,
        "change": None if b is None or o is None else o - b,
        "speed_change": None
        if base is None or not other.get("speed")
        else other["speed"] / base["speed"] - 1.0,
    }


def plot_burst(result: dict[str, Any], path: str | Path) -> Path:
    """E / E_continuous - 1 against the duty cycle, one line per Li (solid: continuous at
    the same A*; dashed: the best sinusoid of the grid), error bars from the step check."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.6, 4.0))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    lis = sorted({r["lighthill"] for r in result["rows"]})
    for i, li in enumerate(lis):
        rs = [
            r for r in result["rows"] if r["lighthill"] == li and r["vs_same_amplitude"] is not None
        ]
        d = np.array([r["duty"] for r in rs])
        same = 100 * np.array([r["vs_same_amplitude"] for r in rs])
        best = 100 * np.array([r["vs_best_sine"] for r in rs])
        err = np.zeros_like(d)
        for c in result["resolution_checks"]:
            if c["lighthill"] == li and c["change"] is not None and c["duty"] in d:
                j = int(np.flatnonzero(d == c["duty"])[0])
                err[j] = max(err[j], 100 * abs(c["change"]))
        ax.errorbar(d, same, yerr=err, color=colors[i], marker="o", capsize=3, label=f"Li {li:g}")
        ax.plot(d, best, color=colors[i], ls="--", marker=".")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set(
        xlabel="duty cycle DC",
        ylabel="E / E_continuous - 1 [%]",
        title=f"burst and coast, AR {result['aspect_ratio']:g}, A* {result['amplitude']:g}, rl "
        f"steps x{result.get('step_factor', 1)} "
        "(dashed: vs best sinusoid)",
    )
    ax.title.set_fontsize(9)
    ax.legend(fontsize=8)
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=120)
    plt.close(fig)
    return Path(path)


def smooth_burst(frequency: float, amplitude: float, duty: float):
    """(theta, rate) callables of the rate-continuous burst: theta0 sin^3(2 pi f t / duty)
    within the burst, theta = 0 while coasting (theta0 = asin(A*/2), so A* stays the
    peak-to-peak TE excursion). theta, rate and acceleration vanish at both burst ends
    (sin^3 is O(s^3) there); the jerk jumps. A study stroke, not a registered family."""
    f = validate.positive("frequency", frequency)
    a = validate.in_range("amplitude A*", amplitude, 0.0, 2.0, hi_closed=False)
    d = validate.in_range("duty", duty, 0.0, 1.0, lo_closed=False)
    th0 = float(np.arcsin(0.5 * a))

    def theta(t: Any) -> Any:
        s = np.mod(f * np.asarray(t, dtype=float), 1.0) / d
        return np.where(s < 1.0, th0 * np.sin(2 * np.pi * np.minimum(s, 1.0)) ** 3, 0.0)

    def rate(t: Any) -> Any:
        s = np.mod(f * np.asarray(t, dtype=float), 1.0) / d
        x = 2 * np.pi * np.minimum(s, 1.0)
        w1 = 3 * np.sin(x) ** 2 * np.cos(x) * 2 * np.pi * f / d
        return np.where(s < 1.0, th0 * w1, 0.0)

    return theta, rate


def burst_dt_sequence(
    stroke: str,
    steps: tuple[int, ...] = (20, 40, 80, 160),
    duty: float = 0.5,
    amplitude: float = 0.4,
    speed: float = 0.15,
    cycles_run: int = 4,
    resolution: str = "coarse",
) -> list[dict[str, Any]]:
    """Cycle-mean thrust and power [N, W] of ``stroke`` ("sine", "intermittent" or
    "smooth", :func:`smooth_burst`) at 1 Hz on a fixed-velocity AR 2 wing of the
    ``resolution`` mesh at each steps-per-cycle count of ``steps``: the time-step check of
    burst-and-coast on one cheap case (the last of ``cycles_run`` cycles is the periodic
    state; all are returned)."""
    from solver.gait import get_family
    from solver.panel import cycles
    from solver.panel.stepper import Swimmer

    stroke = validate.one_of("stroke", stroke, ("sine", "intermittent", "smooth"))
    th = smooth_burst(1.0, amplitude, duty)[0]
    rows = []
    for n in steps:
        sw = Swimmer(2.0, 0.1, mode="fixed_velocity", speed=speed, resolution=resolution,
                     steps_per_cycle=int(n))  # fmt: skip
        thrust, power = [], []
        for _ in range(cycles_run):
            if stroke == "smooth":  # its rate: CallablePitch's central difference
                st = cycles.run_cycle(sw, 1.0, amplitude, schedule=lambda t: float(th(t)))
            else:
                shape = (duty,) if stroke == "intermittent" else ()
                st = cycles.run_cycle(sw, gait=get_family(stroke).gait(1.0, amplitude, *shape))
            thrust.append(st.thrust)
            power.append(st.power)
        rows.append({"stroke": stroke, "steps_per_cycle": int(n), "thrust": thrust,
                     "power": power})  # fmt: skip
    return rows
