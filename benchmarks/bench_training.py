"""Training benchmark: PPO on the surrogate (AR 2, Li 0.1) vs the scaling-law optimum.

Runs the README's main job (``swimenv learn``: one PPO policy per coefficient set,
numerical and experimental, budget from ``training/hyperparams/ppo.yml``), then writes
``benchmarks/results/local/training.json`` (atomically; ``--results-file
benchmarks/results/training.json`` regenerates the committed reference) with, per set, the
settled speed error and power gap to the optimum per target and averaged, the tracking
results, the training wall and CPU time, and the machine (CPU count, load average: the
cores may be shared).

    python benchmarks/bench_training.py [--timesteps N] [--out DIR]
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from outputs import add_out_argument

from training.common.io import atomic_write_json
from training.learning.learn import run_learn


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--timesteps", type=int, default=None, help="default: ppo.yml")
    parser.add_argument("--out", default=None, help="work folder (default: a temp folder)")
    parser.add_argument("--seed", type=int, default=0)
    add_out_argument(parser, "training.json", flag="--results-file")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and write the results file; returns 0 if every set passes."""
    args = build_parser().parse_args(argv)
    work = Path(args.out or tempfile.mkdtemp(prefix="bench_training_"))
    load_before = os.getloadavg()
    summary = run_learn(
        timesteps=args.timesteps,
        out_dir=work / "learn",
        runs_root=work / "runs",
        seed=args.seed,
        progress_bar=True,
    )
    summary["machine"]["load_average_before"] = load_before
    summary["machine"]["load_average_after"] = os.getloadavg()
    # result files carry no machine paths: the runs relative to the work folder
    for result in summary["results"].values():
        for key in ("run_dir", "evaluation"):
            if isinstance(result.get(key), str):
                result[key] = os.path.relpath(result[key], work)
    summary["work_dir"] = args.out or "a temporary folder"
    atomic_write_json(args.results_file, summary)
    for coeffs, r in summary["results"].items():
        print(
            f"{coeffs}: mean |U/U_t-1| {r['mean_abs_speed_error']:.3%}, mean P/P_opt-1 "
            f"{r['mean_power_gap']:+.3%} (same-U {r['mean_power_gap_equal_speed']:+.3%}), "
            f"train {r['train_wall_time_s']:.0f} s wall / {r['train_cpu_time_s']:.0f} s CPU"
        )
    print(f"wrote {args.results_file}")
    return 0 if all(r["passed"] for r in summary["results"].values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
