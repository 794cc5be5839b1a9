"""The surrogate's gait families: held-out accuracy against the BEM, speed, and the burst.

    python benchmarks/bench_gait_surrogate.py [--samples benchmarks/results/gait_samples.json]
        [--duration 2] [--repeats 3] [--no-bem]

* Accuracy: the held-out gaits of ``swimenv fit-gait``'s BEM samples (rl preset, fixed
  speed, settled cycle), evaluated with the shipped factors: per family and AR the largest
  error of the stroke's ratio to its sinusoid (what the family laws own) and of the
  absolute cycle means with the ``bem`` coefficients (which add the sinusoid's own law
  error at that point, reported beside them), thrust and power.
* Speed: the native vector env at 1024 sub-envs per family (random actions drawn
  beforehand), the sinusoid in the same run for the ratio: ``--repeats`` interleaved runs
  of ``--duration`` s each, the best and the median of each family.
* The burst: the BEM's first cycle from a fresh wake over its settled cycle, per family
  (the start transient the wake memory models for sinusoids), and the rl preset's
  intermittent power across duties a hair apart (the rate jump at the burst's end lands
  on or between the two levels' time steps), which the BEM runs here unless ``--no-bem``,
  as it does a few self-propelled cruises (sinusoid and shaped strokes, BEM vs surrogate).
* rl against the paper level on five strokes (read from ``--paper`` if present, else run):
  the BEM's ratios to the sinusoid on both, beside the surrogate's and the theory's; and
  the same beside ``bench_gait_linear``'s time-resolved coarse-mesh runs (64 steps).
"""

from __future__ import annotations

import argparse
import os
import statistics

import numpy as np
from bench_gait_speed import vector_rate
from outputs import add_out_argument

from solver.laws.gait_laws import load_corrections
from training.common.io import atomic_write_json, read_json
from training.study.fit_gait import evaluate, summary

FAMILIES = ("sine", "shaped", "fourier", "intermittent")


def start_transient(samples: list[dict]) -> dict:
    """Per family: the BEM's first fixed-speed cycle from a fresh wake over its settled
    (last) cycle, thrust and power, median and range over the samples."""
    out = {}
    for fam in FAMILIES[1:]:
        rows = [s for s in samples if s["family"] == fam]
        if not rows:
            continue
        t = [r["thrust"][0] / r["thrust"][-1] for r in rows]
        p = [r["power"][0] / r["power"][-1] for r in rows]
        out[fam] = {
            "first_over_settled_thrust": [float(np.min(t)), float(np.median(t)), float(np.max(t))],
            "first_over_settled_power": [float(np.min(p)), float(np.median(p)), float(np.max(p))],
        }
    ts = [r["sine_thrust"][0] / r["sine_thrust"][-1] for r in samples]
    ps = [r["sine_power"][0] / r["sine_power"][-1] for r in samples]
    out["sine"] = {
        "first_over_settled_thrust": [float(np.min(ts)), float(np.median(ts)), float(np.max(ts))],
        "first_over_settled_power": [float(np.min(ps)), float(np.median(ps)), float(np.max(ps))],
    }
    return out


def duty_sensitivity(cycles: int = 4) -> list[dict]:
    """rl-preset fixed-speed intermittent cycle means at duties a hair apart (AR 2)."""
    from solver.bem import make_swimmer
    from solver.gait import get_family

    amp, k = 0.3268912512702332, 0.4811588940589352
    rows = []
    for duty in (0.3475, 0.349369200506532, 0.35, 0.3525):
        s = make_swimmer(2.0, 0.0, resolution="rl", mode="fixed_velocity", speed=0.1 / k)
        for _ in range(cycles):
            st = s.run_cycle(gait=get_family("intermittent").gait(1.0, amp, duty))
        rows.append({"duty": duty, "thrust": float(st.thrust), "power": float(st.power)})
        print(f"intermittent duty {duty:.6f}: thrust {st.thrust:.5f} N, power {st.power:.5f} W",
              flush=True)  # fmt: skip
    return rows


#: Strokes (family, shape, A*, k) run on the rl preset and on the finer paper level (AR 2,
#: fixed speed, 4 cycles, each beside its sinusoid): where rl resolves the strokes.
PAPER_CASES = (
    ("intermittent", (0.35,), 0.33, 0.48),
    ("intermittent", (0.37,), 0.33, 0.48),
    ("fourier", (0.44, 0.49), 0.43, 0.61),
    ("fourier", (-0.25, 0.17), 0.57, 1.10),
    ("shaped", (3.69,), 0.36, 0.43),
)


def rl_paper_check(cycles: int = 4) -> list[dict]:
    """:data:`PAPER_CASES` on rl and paper: the BEM's ratios to the sinusoid on each level
    (slow: the paper level is ~40 s a cycle on the loaded box)."""
    from solver.bem import make_swimmer
    from solver.gait import get_family

    out = []
    for fam, shape, amp, k in PAPER_CASES:
        for res in ("rl", "paper"):
            row: dict = {"family": fam, "shape": list(shape), "amplitude": amp, "k": k,
                         "resolution": res}  # fmt: skip
            gaits = (("gait", get_family(fam).gait(1.0, amp, *shape)),
                     ("sine", get_family("sine").gait(1.0, amp)))  # fmt: skip
            for name, g in gaits:
                s = make_swimmer(2.0, 0.0, resolution=res, mode="fixed_velocity", speed=0.1 / k)
                for _ in range(cycles):
                    st = s.run_cycle(gait=g)
                row[name] = [float(st.thrust), float(st.power)]
            row["T_ratio"] = row["gait"][0] / row["sine"][0]
            row["P_ratio"] = row["gait"][1] / row["sine"][1]
            out.append(row)
    return out


def surrogate_on_paper_cases(rows: list[dict]) -> list[dict]:
    """The surrogate's ratios to the sinusoid (shipped factors, and the theory alone) on
    the rl/paper check cases, beside the BEM's on both levels."""
    from training.study.fit_gait import predict

    shipped = load_corrections()
    out = []
    for r in rows:
        if r["resolution"] != "paper":
            continue
        rl = next(q for q in rows if q["resolution"] == "rl" and q["family"] == r["family"]
                  and q["shape"] == r["shape"])  # fmt: skip
        keys = ("family", "shape", "amplitude", "k")
        case = {**{k: r[k] for k in keys}, "aspect_ratio": 2.0, "frequency": 1.0,
                "speed": 0.1 / r["k"]}  # fmt: skip
        entry = {**{k: r[k] for k in keys}, "paper": [r["T_ratio"], r["P_ratio"]],
                 "rl": [rl["T_ratio"], rl["P_ratio"]]}  # fmt: skip
        for name, corr in (("shipped", shipped), ("theory", {r["family"]: np.zeros(15)})):
            t, p, ts, ps = predict(case, corr)
            entry[name] = [t / ts, p / ps]
        out.append(entry)
        print(f"{r['family']:12s} {r['shape']!s:14s} T/T_sin, P/P_sin: paper "
              f"{entry['paper'][0]:.2f} {entry['paper'][1]:.2f} | rl {entry['rl'][0]:.2f} "
              f"{entry['rl'][1]:.2f} | surrogate {entry['shipped'][0]:.2f} "
              f"{entry['shipped'][1]:.2f} | theory {entry['theory'][0]:.2f} "
              f"{entry['theory'][1]:.2f}", flush=True)  # fmt: skip
    return out


def self_propelled_check() -> list[dict]:
    """Cruise of a few strokes on the BEM (rl, AR 2, Li 0.1, m* 1, f 1.5 Hz, A* 0.4) and
    on the surrogate (``bem`` coefficients, shipped factors, 400 cycles from the BEM's
    cruise speed): mean speed and power at cruise."""
    from solver.bem import make_swimmer
    from solver.gait import get_family
    from solver.laws.cruise import start_speed
    from solver.surrogate.gait_cycle import run_gait_cycles
    from solver.surrogate.model import SurrogateModel

    ar, li, f, a = 2.0, 0.1, 1.5, 0.4
    out = []
    for fam, shape in (("sine", ()), ("shaped", (1.5,)), ("shaped", (3.0,))):
        gait = get_family(fam).gait(f, a, *shape)
        u0 = float(start_speed(ar, a, li, f, 0.1))
        bem = make_swimmer(ar, li, resolution="rl", mass_ratio=1.0, initial_speed=u0)
        cruise = bem.run_to_cruise(gait=gait, progress=False)
        model = SurrogateModel(ar, li, mass_ratio=1.0, coeffs="bem")
        u = np.array([cruise.stats.speed])
        sh = np.array([shape]) if shape else np.zeros((1, 0))
        for _ in range(400):
            batch, _ = run_gait_cycles(model, fam, u, [f], [a], sh)
            u = batch.values[:, 0].copy()
        row = {"family": fam, "shape": list(shape), "bem_speed": float(cruise.stats.speed),
               "bem_power": float(cruise.stats.power), "bem_converged": bool(cruise.converged),
               "surrogate_speed": float(batch.values[0, 1]),
               "surrogate_power": float(batch.values[0, 6])}  # fmt: skip
        row["speed_error"] = row["surrogate_speed"] / row["bem_speed"] - 1.0
        row["power_error"] = row["surrogate_power"] / row["bem_power"] - 1.0
        print(f"cruise {fam:8s} {shape!s:8s} U BEM {row['bem_speed']:.4f} surrogate "
              f"{row['surrogate_speed']:.4f} ({100 * row['speed_error']:+.1f} %), P BEM "
              f"{row['bem_power']:.4f} surrogate {row['surrogate_power']:.4f} "
              f"({100 * row['power_error']:+.1f} %)", flush=True)  # fmt: skip
        out.append(row)
    return out


def time_resolved_check(path: str = "benchmarks/results/gait_linear.json") -> list[dict]:
    """The surrogate's (shipped factors, and the theory alone) ratios to the sinusoid on
    the strokes of ``bench_gait_linear`` (coarse mesh at 64 steps a cycle, AR 2, k 1/3:
    time-resolved strokes, whose mesh error largely cancels in the ratio)."""
    from training.study.fit_gait import predict

    if not os.path.exists(path):
        return []
    data = read_json(path)
    shipped = load_corrections()
    out = []
    for r in data["rows"]:
        if r["family"] == "sine" or r["aspect_ratio"] != 2.0:
            continue
        case = {"family": r["family"], "shape": r["shape"], "amplitude": r["amplitude"],
                "k": data["reduced_frequency"], "aspect_ratio": 2.0, "frequency": 1.0,
                "speed": data["speed"]}  # fmt: skip
        entry = {k: case[k] for k in ("family", "shape", "amplitude", "k")}
        entry["bem"] = [r["bem_thrust_ratio"], r["bem_power_ratio"]]
        for name, corr in (("shipped", shipped), ("theory", {r["family"]: np.zeros(15)})):
            t, p, ts, ps = predict(case, corr)
            entry[name] = [t / ts, p / ps]
        out.append(entry)
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command line: inputs, timing settings and ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", default="benchmarks/results/gait_samples.json")
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--no-bem", action="store_true", help="skip the BEM duty check")
    ap.add_argument("--paper", default="benchmarks/results/gait_rl_paper.json",
                    help="rl/paper check file: read if present, else run and written")  # fmt: skip
    add_out_argument(ap, "gait_surrogate.json")
    return ap


def main(argv: list[str] | None = None) -> None:
    """Measure and write the results to ``--out``."""
    args = build_parser().parse_args(argv)
    samples = [s for s in read_json(args.samples) if "failed" not in s]
    corrections = load_corrections()
    rows = evaluate(samples, corrections)
    held = summary(rows)
    for fam, cells in held.items():
        for ar, c in cells.items():
            print(f"{fam:12s} AR {ar:>3s} held-out n {c['n']}: ratio T "
                  f"{100 * c['thrust_ratio_error']:.1f} % P {100 * c['power_ratio_error']:.1f} %"
                  f" | absolute T {100 * c['thrust_error']:.1f} % P "
                  f"{100 * c['power_error']:.1f} % | sine law T "
                  f"{100 * c['sine_thrust_error']:.1f} % P {100 * c['sine_power_error']:.1f} %",
                  flush=True)  # fmt: skip
    if os.path.exists(args.paper):
        paper = read_json(args.paper)["rows"]
    else:
        paper = rl_paper_check()
        atomic_write_json(args.paper, {"what": "BEM ratios to the sinusoid on rl and paper, "
                          "AR 2, fixed speed, 4 cycles", "rows": paper})  # fmt: skip
    speed = {}
    for _ in range(args.repeats):
        for fam in FAMILIES:  # interleaved: each family sees the same load drift
            speed.setdefault(fam, []).append(vector_rate(fam, args.num_envs, args.duration))
    # on shared cores the load swings between runs: the best run of each family is the
    # least disturbed one (and what the ratio compares); the median is reported beside it
    rates = {fam: statistics.median(v) for fam, v in speed.items()}
    best = {fam: max(v) for fam, v in speed.items()}
    for fam in FAMILIES:
        print(f"vector env {args.num_envs} envs {fam:12s} best {best[fam] / 1e6:.3f} M "
              f"env-steps/s ({best[fam] / best['sine']:.2f} x sine), median "
              f"{rates[fam] / 1e6:.3f} M", flush=True)  # fmt: skip
    result = {
        "what": "gait-family surrogate: held-out accuracy against the BEM (rl, fixed speed), "
        "vector-env speed, the burst's start transient and the rl duty sensitivity",
        "samples": args.samples,
        "held_out_max_error": held,
        "fit_max_error": summary(rows, "fit"),
        "vector_env": {
            "num_envs": args.num_envs,
            "duration": args.duration,
            "repeats": args.repeats,
            "env_steps_per_s_median": rates,
            "env_steps_per_s_best": best,
            "best_over_sine": {fam: best[fam] / best["sine"] for fam in FAMILIES},
            "runs": speed,
            "machine": "loaded shared 2-core box",
        },
        "start_transient": start_transient(samples),
        "rl_vs_paper": surrogate_on_paper_cases(paper),
        "coarse_64_steps": time_resolved_check(),
        "rl_duty_sensitivity": [] if args.no_bem else duty_sensitivity(),
        "self_propelled": [] if args.no_bem else self_propelled_check(),
        "rows": rows,
    }
    atomic_write_json(args.out, result)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
