"""The ``rl`` preset on non-sinusoidal gaits against the finer ``paper`` level.

The ``rl`` preset (two cheap levels, Richardson-extrapolated cycle means) was validated on
sinusoids. This runs each gait at a fixed swimming speed on ``rl`` and on the ``paper``
level (40 x 20 panels, 50 steps a cycle: the middle level of the converged reference) and
reports the difference of the settled cycle-mean thrust and power, so that a gait whose
difference is far beyond the sinusoid's shows where the preset's extrapolation does not
carry over. ``paper`` is finer, not converged: the sinusoid's own difference is the yardstick.

    python benchmarks/bench_gait_rl.py [--cycles 6]
"""

from __future__ import annotations

import argparse
import time

from outputs import add_out_argument

from solver.bem import make_swimmer
from solver.gait import get_family

GAITS = [
    ("sine", ()),
    ("shaped", (1.5,)),
    ("shaped", (3.0,)),
    ("fourier", (0.3, 0.0)),
    ("intermittent", (0.5,)),
]


def settled(resolution: str, gait, aspect_ratio: float, speed: float, cycles: int):
    """Last-cycle mean thrust [N] and power [W] of ``gait`` at a fixed speed."""
    s = make_swimmer(aspect_ratio, 0.0, resolution=resolution, mode="fixed_velocity",
                     speed=speed)  # fmt: skip
    for _ in range(cycles):
        st = s.run_cycle(gait=gait)
    return st.thrust, st.power


def build_parser() -> argparse.ArgumentParser:
    """The command line: the run's settings and ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=6)
    add_out_argument(ap, "gait_rl_check.json")
    return ap


def main(argv: list[str] | None = None) -> None:
    """Run the comparison and write it to ``--out``."""
    from training.common.io import atomic_write_json

    args = build_parser().parse_args(argv)
    ar, f, amp, speed = 2.0, 1.0, 0.4, 0.3
    rows, t0 = [], time.perf_counter()
    for name, shape in GAITS:
        gait = get_family(name).gait(f, amp, *shape)
        rl = settled("rl", gait, ar, speed, args.cycles)
        fine = settled("paper", gait, ar, speed, args.cycles)
        row = {
            "family": name, "shape": list(shape), "rl_thrust": rl[0], "rl_power": rl[1],
            "paper_thrust": fine[0], "paper_power": fine[1],
            "thrust_difference": rl[0] / fine[0] - 1, "power_difference": rl[1] / fine[1] - 1,
        }  # fmt: skip
        rows.append(row)
        print(f"{name:12s} {shape!s:12s} rl - paper: thrust {100 * row['thrust_difference']:+.2f}"
              f" %, power {100 * row['power_difference']:+.2f} %", flush=True)  # fmt: skip
    atomic_write_json(
        args.out,
        {
            "what": "rl preset against the paper level, fixed speed, settled cycle means",
            "aspect_ratio": ar,
            "frequency": f,
            "amplitude": amp,
            "speed": speed,
            "cycles": args.cycles,
            "seconds": time.perf_counter() - t0,
            "rows": rows,
        },  # fmt: skip
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
