"""Garrick's 2D theory vs the BEM's ``rl`` preset -> bem_garrick_rl.json (see --out).

AR 1000, A* 0.05, fixed velocity at k = 0.25-1.35 (f = 1 Hz, c = 0.1 m), 4 cycles on each
level of the preset alone, then the preset's extrapolation. C_T has the closed body's
steady discretisation drag removed (C_D0 / (2 St^2), from ``steady_wing`` at each level's
mesh) as in ``tests/test_bem_unsteady.py::test_garrick_table``. Run:
``python benchmarks/bench_bem_garrick.py`` (~2 min on one core).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from outputs import add_out_argument  # noqa: E402

from training.common.io import atomic_write_json  # noqa: E402

C, AMPLITUDE, CYCLES = 0.1, 0.05, 4
KS = (0.25, 0.5, 0.75, 1.0, 1.35)


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_out_argument(ap, "bem_garrick_rl.json")
    return ap


def main(argv: list[str] | None = None) -> dict:
    """Run the cases, print the errors and write the JSON; returns the results."""
    args = build_parser().parse_args(argv)
    import numba

    from solver.bem import EXTRAPOLATED_PRESETS, Swimmer, steady_wing
    from solver.laws.theory import garrick_leading_edge

    numba.set_num_threads(1)
    rl = EXTRAPOLATED_PRESETS["rl"]
    out = {"preset": "rl", "aspect_ratio": 1000.0, "amplitude": AMPLITUDE, "cases": {}}
    for k in KS:
        levels = []
        for num in (rl.coarse, rl.fine):
            s = Swimmer(1000.0, 0.0, chord=C, mode="fixed_velocity", speed=C / k, numerics=num)
            for _ in range(CYCLES):
                st = s.run_cycle(1.0, AMPLITUDE)
            cd0 = steady_wing(1000.0, 0.0, num.resolution).CDi_pressure
            levels.append((st.C_T + cd0 / (2 * st.St**2), st.C_P))
        (ct_c, cp_c), (ct_f, cp_f) = levels
        ct = ct_f + rl.weight(rl.speed_order) * (ct_f - ct_c)  # forces: the speed's order
        cp = cp_f + rl.weight(rl.power_order) * (cp_f - cp_c)
        g_ct, g_cp = (float(x) for x in garrick_leading_edge(k))
        out["cases"][f"{k:g}"] = {
            "C_T": ct, "C_P": cp, "C_T_fine_level": ct_f, "C_P_fine_level": cp_f,
            "C_T_garrick": g_ct, "C_P_garrick": g_cp,
            "C_T_error": ct / g_ct - 1, "C_P_error": cp / g_cp - 1,
            "C_T_error_fine_level": ct_f / g_ct - 1, "C_P_error_fine_level": cp_f / g_cp - 1,
        }  # fmt: skip
        e = out["cases"][f"{k:g}"]
        alone = (e["C_T_error_fine_level"], e["C_P_error_fine_level"])
        print(f"k {k:g}: C_T {e['C_T_error']:+.1%} (16x8 alone {alone[0]:+.1%}),",
              f"C_P {e['C_P_error']:+.1%} (16x8 alone {alone[1]:+.1%})")  # fmt: skip
    atomic_write_json(args.out, out, indent=1)
    print(f"wrote {args.out}")
    return out


if __name__ == "__main__":
    main()
