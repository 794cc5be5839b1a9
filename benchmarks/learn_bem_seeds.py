"""``swimenv learn --backend bem`` over seeds: how much its result moves from run to run.

The job is reproducible on one machine (one BLAS and one torch thread in every process,
fixed seeds), but another machine computes other last bits in the BEM, which PPO turns into
another policy; what holds across machines is what holds across seeds. Give the output
folders of runs of one task with other ``--seed`` values::

    for s in 0 1 2; do swimenv learn --backend bem --seed $s --out runs_learn/s$s \\
        --runs runs_learn/runs; done
    python benchmarks/learn_bem_seeds.py runs_learn/s0 runs_learn/s1 runs_learn/s2

Writes ``<out>/seeds.json`` (per policy and target the settled speed error, power gap and
gait std of each seed, per seed the verdict and the goals it failed) and ``<out>/seeds.png``
(speed error per seed); ``--out`` defaults to ``swimenv_learn_bem_seeds`` (the committed
results lie in ``benchmarks/results/learn_bem``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from training.common.io import atomic_write_json, read_json
from training.learning.learn_bem_report import plot_seeds, seeds_summary


def main(argv: list[str] | None = None) -> int:
    """Aggregate the ``learn.json`` of the given folders; returns the exit status."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="output folders of `swimenv learn --backend bem`")
    p.add_argument("--out", default="swimenv_learn_bem_seeds", help="output folder")
    args = p.parse_args(argv)
    summaries = []
    for folder in args.runs:
        summary = read_json(Path(folder) / "learn.json")
        if not isinstance(summary, dict) or "policies" not in summary:
            p.error(f"{folder}: no readable learn.json")
        summaries.append(summary)
    tasks = {(s["task"]["aspect_ratio"], s["task"]["lighthill"]) for s in summaries}
    if len(tasks) != 1:
        p.error(f"the runs are of different tasks (AR, Li): {sorted(tasks)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    seeds = seeds_summary(summaries)
    atomic_write_json(out / "seeds.json", seeds)
    plot_seeds(seeds, out / "seeds.png", summaries[0]["goals"]["speed_error"])
    for name, pol in seeds["policies"].items():
        verdicts = ", ".join(
            f"seed {s}: " + ("PASS" if ok else "FAIL (" + "; ".join(f) + ")")
            for s, ok, f in zip(seeds["seeds"], pol["passed"], pol["failed"], strict=True)
        )
        print(f"{name}: max |U/U_t-1| {pol['max_abs_speed_error']:.2%}, {verdicts}")
    print(f"wrote {out / 'seeds.json'}, {out / 'seeds.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
