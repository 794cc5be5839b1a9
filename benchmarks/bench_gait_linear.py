"""Non-sinusoidal gaits on the BEM against linear theory summed over harmonics.

In Garrick's small-amplitude theory the cycle-mean thrust and power are quadratic in the
motion, so the harmonics of a periodic stroke add without cross terms:
T = sum_n rho S_p (n f)^2 A_n^2 C_T(n k), P = sum_n rho S_p (n f)^2 A_n^2 U C_P(n k), with
A_n = 2 c theta_n and C_T, C_P Garrick's leading-edge pitching coefficients (Theodorsen's
function at n pi k). This prints and stores, per gait, the BEM's thrust and power relative
to the sinusoid of the same (f, A*) at a fixed swimming speed beside that theory's ratio,
the first check of a per-harmonic surrogate. Coarse mesh: the ratios, not the absolute
values, are the comparison (both carry the mesh's error on the sinusoid too).

    python benchmarks/bench_gait_linear.py [--steps 64] [--cycles 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from outputs import add_out_argument

from solver.bem import Swimmer
from solver.gait import get_family
from solver.laws.theory import garrick_leading_edge

GAITS = [
    ("sine", ()),
    ("shaped", (1.5,)),
    ("shaped", (3.0,)),
    ("fourier", (0.3, 0.0)),
    ("fourier", (-0.3, 0.1)),
    ("intermittent", (0.5,)),
]
N_HARMONICS = 31


def linear_ratio(gait, k: float) -> tuple[float, float]:
    """Garrick's thrust and power of ``gait`` over the sinusoid's at reduced frequency k."""
    amp = gait.harmonics(N_HARMONICS)
    n = np.arange(1, N_HARMONICS + 1)
    c_t, c_p = garrick_leading_edge(n * k)
    c_t1, c_p1 = garrick_leading_edge(k)
    weight = (n * amp) ** 2
    return float(np.sum(weight * c_t) / c_t1), float(np.sum(weight * c_p) / c_p1)


def bem_means(gait, aspect_ratio: float, speed: float, steps: int, cycles: int):
    """Last-cycle mean thrust [N] and power [W] of ``gait`` at fixed speed (coarse mesh)."""
    s = Swimmer(aspect_ratio, 0.0, resolution="coarse", steps_per_cycle=steps,
                mode="fixed_velocity", speed=speed)  # fmt: skip
    for _ in range(cycles):
        st = s.run_cycle(gait=gait)
    return st.thrust, st.power


def build_parser() -> argparse.ArgumentParser:
    """The command line: the run's settings and ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=64)
    ap.add_argument("--cycles", type=int, default=3)
    add_out_argument(ap, "gait_linear.json")
    return ap


def main(argv: list[str] | None = None) -> None:
    """Run the comparison and write it to ``--out``."""
    from training.common.io import atomic_write_json

    args = build_parser().parse_args(argv)
    f, speed, chord = 1.0, 0.3, 0.1
    k = f * chord / speed
    rows = []
    t0 = time.perf_counter()
    for ar in (2.0, 1000.0):
        for amp in (0.1, 0.4):
            base = None
            for name, shape in GAITS:
                gait = get_family(name).gait(f, amp, *shape)
                thrust, power = bem_means(gait, ar, speed, args.steps, args.cycles)
                base = base or (thrust, power)
                lt, lp = linear_ratio(gait, k)
                row = {
                    "aspect_ratio": ar, "amplitude": amp, "family": name, "shape": list(shape),
                    "thrust": thrust, "power": power,
                    "bem_thrust_ratio": thrust / base[0], "bem_power_ratio": power / base[1],
                    "linear_thrust_ratio": lt, "linear_power_ratio": lp,
                    "rate_ratio": gait.descriptors()["rate_ratio"],
                }  # fmt: skip
                rows.append(row)
                print(f"AR {ar:6g} A* {amp:.1f} {name:12s} {shape!s:12s} T/T_sin BEM "
                      f"{row['bem_thrust_ratio']:.3f} lin {lt:.3f} | P/P_sin BEM "
                      f"{row['bem_power_ratio']:.3f} lin {lp:.3f}", flush=True)  # fmt: skip
    atomic_write_json(
        args.out,
        {
            "what": "BEM (coarse mesh, fixed speed) thrust/power of non-sinusoidal gaits over "
            "the sinusoid of the same (f, A*), beside Garrick's theory summed over harmonics",
            "frequency": f,
            "speed": speed,
            "chord": chord,
            "reduced_frequency": k,
            "steps_per_cycle": args.steps,
            "cycles": args.cycles,
            "seconds": time.perf_counter() - t0,
            "rows": rows,
        },  # fmt: skip
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
