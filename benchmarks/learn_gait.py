"""Agents that learn the gait families on the BEM, against the best sinusoid and the optimum.

For each family given (``shaped`` first) ``swimenv learn --gait FAMILY --backend bem`` is run
(:mod:`training.learning.learn_gait`: PPO on the surrogate playing the family, fine-tuned on
the BEM at the rl preset, evaluated on the BEM at the three targets of ``learn --backend
bem``), its training runs and BEM cache under ``--work`` (``runs/learn_gait`` by default,
ignored by git; a rerun reuses them). Per family the output folder gets
``<family>.json`` (the job's ``learn_gait.json``) and ``<family>_strokes.png`` (theta over
the phase of the learned strokes beside the best sinusoid and the optimum), and
``learn_gait.json`` the table of every family run so far: per target the power at equal
speed of the learned stroke, the best sinusoid and the family's optimum, each difference
with its rl-vs-paper resolution error and whether it is a finding.

    nice -n 5 python benchmarks/learn_gait.py --gait shaped [--out benchmarks/results/learn_gait]
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path
from typing import Any

from outputs import LOCAL

from solver.gait import FAMILIES
from training.common.io import atomic_write_json, read_json

#: The committed results' folder (``--out`` to regenerate them).
NAME = "learn_gait"


def table_rows(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """The comparison rows of one family's ``learn_gait.json``, without the bulky parts."""
    rows = []
    for c in summary["comparisons"]:
        rows.append(
            {
                "family": summary["task"]["gait"],
                "target": c["target"],
                "learned_gait": c["learned"]["gait_at_target"],
                "learned_speed_error": c["learned"]["speed_error"],
                "learned_steady": c["learned"]["steady"],
                "sine_gait": None
                if c["sine"] is None
                else {k: c["sine"][k] for k in ("frequency", "amplitude")},
                "optimum_gait": None
                if c["optimum"] is None
                else {k: c["optimum"][k] for k in ("frequency", "amplitude", "shape")},
                "power": c["power"],
                "difference": c["difference"],
                "difference_paper": c.get("difference_paper", {}),
                "resolution_error": c["resolution_error"],
                "finding": c["finding"],
            }
        )
    return rows


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:+.1f} %"


def readme_rows(index: dict[str, Any]) -> list[str]:
    """The README table's rows from ``learn_gait.json``: per family and target the learned
    A* and shape, the speed error, and each difference (* a finding) with its error."""
    from solver.gait import get_family

    out = []
    for family, entry in index["families"].items():
        names = get_family(family).param_names[2:]
        short = {"shape": "S"}
        for r in entry["rows"]:
            g = r["learned_gait"]
            shape = ", ".join(
                f"{short.get(n, n)} {v:.2f}" for n, v in zip(names, g["shape"], strict=True)
            )
            cells = []
            for key in ("learned_vs_sine", "optimum_vs_sine", "learned_vs_optimum"):
                d = r["difference"].get(key)
                mark = "*" if r["finding"].get(key) else ""
                cells.append(
                    "-"
                    if d is None
                    else f"{_pct(d)}{mark} ({_pct(r['resolution_error'].get(key))})"
                )
            out.append(
                f"| {family} | {r['target']:.3f} | {g['amplitude']:.3f}, {shape} | "
                f"{100 * r['learned_speed_error']:+.2f} % | " + " | ".join(cells) + " |"
            )
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command line: families, work folder, budgets and ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--gait", nargs="+", choices=[f for f in FAMILIES if f != "sine"],
                    default=["shaped"], help="families, in turn")  # fmt: skip
    ap.add_argument("--work", type=Path, default=Path("runs") / NAME,
                    help="training runs and BEM cache (reused by a rerun)")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--surrogate-timesteps", type=int, default=None)
    ap.add_argument("--finetune-timesteps", type=int, default=None)
    ap.add_argument("--no-resolution-check", action="store_true")
    ap.add_argument(
        "--out",
        type=Path,
        default=LOCAL / NAME,
        help=f"output folder (default: benchmarks/results/local/{NAME}; --out "
        f"benchmarks/results/{NAME} regenerates the reference the README quotes)",
    )
    return ap


def main(argv: list[str] | None = None) -> None:
    """Run each family's job and collect its results under ``--out``."""
    from training.learning.learn_gait import run_learn_gait

    args = build_parser().parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    index_path = args.out / "learn_gait.json"
    for gait in args.gait:
        t0 = time.perf_counter()
        summary = run_learn_gait(
            gait,
            out_dir=args.work / gait,
            runs_root=args.work / "runs",
            seed=args.seed,
            surrogate_timesteps=args.surrogate_timesteps,
            finetune_timesteps=args.finetune_timesteps,
            resolution_check=not args.no_resolution_check,
            progress=False,
        )
        atomic_write_json(args.out / f"{gait}.json", summary)
        shutil.copyfile(
            args.work / gait / "learn_gait_strokes.png", args.out / f"{gait}_strokes.png"
        )
        # read just before writing: another family's run may have added itself meanwhile
        index = read_json(index_path) if index_path.is_file() else None
        index = index if isinstance(index, dict) and "families" in index else {"families": {}}
        index["families"][gait] = {
            "rows": table_rows(summary),
            "seed": args.seed,
            "stages": summary["stages"],
            "train_wall_time_s": summary["total_train_wall_time_s"],
            "evaluation_wall_time_s": summary["evaluation_wall_time_s"],
            "wall_time_s": time.perf_counter() - t0,
            "machine": summary["machine"],
        }
        index["what"] = (
            "power at equal speed on the BEM (rl preset) of the strokes learned by PPO "
            "(surrogate, then BEM fine-tune) against the best sinusoid and the family's "
            "direct-search optimum; resolution_error: (P_a/P_b)_rl / (P_a/P_b)_paper - 1; "
            "finding: rl and paper differences of one sign, each larger than their gap"
        )
        atomic_write_json(index_path, index)
        print(f"wrote {args.out / f'{gait}.json'} and {index_path}")


if __name__ == "__main__":
    main()
