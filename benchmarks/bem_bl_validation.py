"""The seed's validation case: the AR 2 wing swimming on its own boundary layer's drag.

    python benchmarks/bem_bl_validation.py run [--resolution rl] [--workers 2]
                                              [--boundary-layer michel|en_bubble]
    python benchmarks/bem_bl_validation.py summary [--boundary-layer ...]
    python benchmarks/bem_bl_validation.py timing    # the boundary layer's cost per step

Ayancik et al. (2019), appendix A, validate their BEM against a self-propelled experiment:
an AR 2 NACA 0012 wing, chord 0.1 m, pitching about its leading edge at A* = 0.219, 0.313
and 0.466, f = 0.5 to 4 Hz, its drag the skin friction of a boundary layer on the wing
(von Karman momentum integral on the outer potential flow) plus the actuating rod's
cylinder drag. Here: ``drag_model="skin_friction"`` (:mod:`solver.panel.viscous`, water
nu = 1.0e-6 m^2/s, rho = 1000 kg/m^3, m* = 1), without and with a rod of ROD_DIAMETER x
ROD_LENGTH (stated below; the seed does not give its rod), each case swum to cruise
(|C_T,net| <= TOL within MAX_CYCLES). One JSON per case under
``benchmarks/results/bl_validation/cases/`` (atomic; a rerun skips finished cases), then
``summary`` writes ``bl_validation.json`` and ``bl_validation.png`` (speed and power
against f, one line per amplitude, like the seed's figure; ``bl_validation_<resolution>``
for another resolution than ``rl``, ``..._en_bubble`` for the boundary-layer model with e^9
transition, Green's closure and short bubbles instead of the first one, BL_MODELS).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from training.common.io import atomic_savefig, atomic_write_json  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "bl_validation"
AMPLITUDES = (0.219, 0.313, 0.466)
FREQUENCIES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0)
#: The rod: a 4 mm rod immersed 0.1 m (an assumption: the seed states neither).
ROD_DIAMETER, ROD_LENGTH = 0.004, 0.1
CHORD, DENSITY, ASPECT_RATIO, MASS_RATIO = 0.1, 1000.0, 2.0, 1.0
TOL, MAX_CYCLES = 1e-4, 40
#: The wing's boundary layer: the first model (Michel transition, Head, the layer stopped at
#: a laminar separation: friction-only upper bounds) and e^9 + Green + short bubbles; both
#: with White's Thwaites fit (the committed bl_validation.json and bl_validation_paper.json of
#: the first model predate it: Cebeci-Bradshaw's fit, 2 % lower laminar Cf).
BL_MODELS = {
    "michel": {"transition": "michel", "turbulent_closure": "head", "laminar_separation": "stop"},
    "en_bubble": {"transition": "e_n", "n_crit": 9.0, "turbulent_closure": "green",
                  "laminar_separation": "bubble"},
}  # fmt: skip


def _case_path(resolution: str, a: float, f: float, rod: bool, model: str = "michel") -> Path:
    bl = "" if model == "michel" else f"{model}_"
    tag = f"{resolution}_{bl}A{a:g}_f{f:g}_{'rod' if rod else 'norod'}"
    return OUT / "cases" / f"{tag}.json"


def run_case(resolution: str, a: float, f: float, rod: bool, model: str = "michel") -> dict:
    """One gait swum to cruise on the wing's own friction (and the rod)."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    from solver.bem import make_swimmer
    from solver.laws.cruise import start_speed

    kw = {"rod_diameter": ROD_DIAMETER, "rod_length": ROD_LENGTH} if rod else {}
    u0 = start_speed(ASPECT_RATIO, a, 0.1, f, CHORD)  # any start: the cruise is found
    sw = make_swimmer(ASPECT_RATIO, 0.1, MASS_RATIO, CHORD, density=DENSITY, initial_speed=u0,
                      resolution=resolution, drag_model="skin_friction", **kw,
                      **BL_MODELS[model])  # fmt: skip
    start = time.perf_counter()
    res = sw.run_to_cruise(f, a, tol=TOL, max_cycles=MAX_CYCLES, progress=False)
    st = res.stats
    return {
        "resolution": resolution, "boundary_layer": model, "amplitude": a, "frequency": f,
        "rod": rod,
        "converged": bool(res.converged), "cycles": int(res.cycles),
        "speed": st.speed, "power": st.power, "thrust": st.thrust, "drag": st.drag,
        "friction_drag": st.friction_drag, "rod_drag": st.rod_drag,
        "separation_upper": st.separation_upper, "separation_lower": st.separation_lower,
        "separated_fraction": st.separated_fraction, "C_T_net": st.C_T_net,
        "reynolds": st.speed * CHORD / 1.0e-6, "efficiency": st.efficiency,
        "wall_time_s": time.perf_counter() - start,
    }  # fmt: skip


def _job(args: tuple) -> dict[str, Any]:
    path = _case_path(*args)
    rec = run_case(*args)
    atomic_write_json(path, rec)
    return rec


def run(resolution: str, workers: int, rods: tuple[bool, ...], model: str = "michel") -> None:
    """Every case not yet on disk, on ``workers`` processes (forkserver)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from tqdm.auto import tqdm

    jobs = [(resolution, a, f, rod, model) for rod, a, f in itertools.product(rods, AMPLITUDES,
            FREQUENCIES) if not _case_path(resolution, a, f, rod, model).exists()]  # fmt: skip
    ctx = mp.get_context("forkserver")
    with ProcessPoolExecutor(workers, mp_context=ctx) as pool, tqdm(total=len(jobs)) as bar:
        for fut in as_completed([pool.submit(_job, j) for j in jobs]):
            rec = fut.result()
            bar.set_postfix(A=rec["amplitude"], f=rec["frequency"], U=f"{rec['speed']:.3f}")
            bar.update()


def summary(resolution: str, model: str = "michel") -> dict[str, Any]:
    """Collect the cases, write the JSON and the figure, print the table."""
    paths = sorted((OUT / "cases").glob(f"{resolution}_*.json"))
    rows = [json.loads(p.read_text()) for p in paths]
    rows = [r for r in rows if r.get("boundary_layer", "michel") == model]
    if not rows:  # never overwrite a committed summary with an empty one
        raise SystemExit(f"no {resolution}/{model} cases under {OUT / 'cases'}: run them first")
    rows.sort(key=lambda r: (r["rod"], r["amplitude"], r["frequency"]))
    result = {
        "case": "Ayancik et al. (2019) appendix A: AR 2 NACA 0012, c 0.1 m, LE pitching, "
        "self-propelled on the wing's skin friction (+ rod)",
        "resolution": resolution, "boundary_layer": {"name": model, **BL_MODELS[model]},
        "tol": TOL, "max_cycles": MAX_CYCLES,
        "rod": {"diameter_m": ROD_DIAMETER, "length_m": ROD_LENGTH},
        "fluid": {"density": DENSITY, "viscosity": 1.0e-6}, "mass_ratio": MASS_RATIO,
        "cases": rows,
    }  # fmt: skip
    name = "bl_validation" if resolution == "rl" else f"bl_validation_{resolution}"
    name += "" if model == "michel" else f"_{model}"
    atomic_write_json(OUT / f"{name}.json", result)
    _plot(rows, OUT / f"{name}.png", resolution, model)
    print(f"{'rod':>4} {'A*':>6} {'f':>4} {'U [m/s]':>8} {'P [mW]':>8} {'Re':>7} {'sep up':>6} "
          f"{'conv':>5}")  # fmt: skip
    for r in rows:
        print(f"{'yes' if r['rod'] else 'no':>4} {r['amplitude']:6.3f} {r['frequency']:4.1f} "
              f"{r['speed']:8.4f} {1e3 * r['power']:8.2f} {r['reynolds']:7.0f} "
              f"{r['separation_upper']:6.2f} {str(r['converged']):>5}")  # fmt: skip
    return result


def _plot(rows: list[dict[str, Any]], path: Path, resolution: str, model: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_u, ax_p) = plt.subplots(1, 2, figsize=(10, 4))
    for i, a in enumerate(AMPLITUDES):
        for rod, style in ((False, "o-"), (True, "s--")):
            sel = [r for r in rows if r["amplitude"] == a and r["rod"] == rod]
            if not sel:
                continue
            f = [r["frequency"] for r in sel]
            label = f"A* = {a:g}" + (" + rod" if rod else "")
            ax_u.plot(f, [r["speed"] for r in sel], style, color=f"C{i}", label=label)
            ax_p.plot(f, [1e3 * r["power"] for r in sel], style, color=f"C{i}", label=label)
    ax_u.set(xlabel="f [Hz]", ylabel="U [m/s]", title="swimming speed")
    ax_p.set(xlabel="f [Hz]", ylabel="P [mW]", title="power", yscale="log")
    ax_u.legend(fontsize=7)
    bl = {"michel": "Michel transition, Head, stopped at separation",
          "en_bubble": "e^9 transition, Green, short bubbles"}[model]  # fmt: skip
    fig.suptitle(f"AR 2 wing on its own skin friction (BEM {resolution}; boundary layer: {bl})")
    fig.tight_layout()
    atomic_savefig(fig, path, dpi=110)
    plt.close(fig)


def step_cost(repeats: int = 5, cycles: int = 8) -> dict[str, Any]:
    """Cycles/s of the BEM at the rl preset (AR 2, A* 0.4, 1 Hz, after a warm-up) with
    the virtual body and with the boundary layer (e^9, Green, short bubbles), interleaved
    repeats, medians and bests. Both at the same held speed (0.25 m/s): a free swimmer on its
    friction alone swims faster, and the BEM's cost per cycle depends on the flow (the wake's
    near field), not only on the model. On loaded shared cores the two rates scatter by more
    than the difference, so the cost reported (``boundary_layer_cost``) is measured directly:
    the time in the drag model's step code over the rest of the same cycles, with the
    boundary layer minus with the virtual body."""
    import statistics

    import solver.panel.stepper as stepper
    from solver.bem import make_swimmer

    rates: dict[str, list[float]] = {"virtual_body": [], "skin_friction": []}
    bl = BL_MODELS["en_bubble"]
    swimmers = {m: make_swimmer(ASPECT_RATIO, 0.1, mode="fixed_velocity", speed=0.25,
                                resolution="rl", drag_model=m,
                                **(bl if m == "skin_friction" else {})) for m in rates}  # fmt: skip
    for sw in swimmers.values():
        for _ in range(4):
            sw.run_cycle(1.0, 0.4)
    inner, spent = stepper.viscous_loads, [0.0]

    def timed(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            spent[0] += time.perf_counter() - start

    stepper.viscous_loads = timed  # the drag model's whole step code, in both swimmers
    share: dict[str, list[float]] = {m: [] for m in rates}
    for _ in range(repeats):
        for m, sw in swimmers.items():
            spent[0] = 0.0
            start = time.perf_counter()
            for _ in range(cycles):
                sw.run_cycle(1.0, 0.4)
            wall = time.perf_counter() - start
            rates[m].append(cycles / wall)
            share[m].append(spent[0] / (wall - spent[0]))
    stepper.viscous_loads = inner
    shares = [f - v for f, v in zip(share["skin_friction"], share["virtual_body"], strict=True)]
    med = {m: statistics.median(v) for m, v in rates.items()}
    best = {m: max(v) for m, v in rates.items()}
    out = {"cycles_per_s": med, "best_cycles_per_s": best, "runs": rates,
           "boundary_layer": bl,
           "boundary_layer_cost": statistics.median(shares), "friction_shares": shares,
           "rate_ratio_cost": med["virtual_body"] / med["skin_friction"] - 1.0,
           "rate_ratio_cost_best": best["virtual_body"] / best["skin_friction"] - 1.0,
           "note": "boundary_layer_cost: the time in the drag model's step code over the rest "
                   "of the same cycles, skin friction minus virtual body (median of the "
                   "repeats); rate_ratio_cost: the ratio of the two swimmers' cycle rates, "
                   "noise-dominated on loaded cores",
           "goal": "<= 0.10 (the boundary layer adds at most 10 % to a cycle)",
           "machine": {"cpus": os.cpu_count(), "load_average": os.getloadavg()}}  # fmt: skip
    atomic_write_json(OUT / "step_cost.json", out)
    print(
        f"rl preset: {med['virtual_body']:.2f} cycles/s virtual body, "
        f"{med['skin_friction']:.2f} with the boundary layer "
        f"(rate ratio {100 * out['rate_ratio_cost']:+.1f} %); the boundary layer's step code "
        f"adds {100 * out['boundary_layer_cost']:.1f} % to the rest of the step"
    )
    return out


def main(argv: list[str] | None = None) -> int:
    """``run`` (then ``summary``), ``summary`` or ``timing``."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=("run", "summary", "timing"))
    p.add_argument("--resolution", default="rl", help="BEM numerics (the seed: paper, 50 steps)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--no-rod", action="store_true", help="only the cases without the rod")
    p.add_argument("--boundary-layer", choices=tuple(BL_MODELS), default="michel",
                   help="the wing's boundary-layer model (BL_MODELS)")  # fmt: skip
    args = p.parse_args(argv)
    if args.what == "timing":
        step_cost()
        return 0
    if args.what == "run":
        run(args.resolution, args.workers, (False,) if args.no_rod else (False, True),
            args.boundary_layer)  # fmt: skip
    summary(args.resolution, args.boundary_layer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
