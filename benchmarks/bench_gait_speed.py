"""The native vector env's speed with every gait family, beside the sinusoid in the same run.

    python benchmarks/bench_gait_speed.py [--num-envs 1024] [--duration 0.5] [--repeats 10]
        [--out benchmarks/results/gait_speed.json]

``--repeats`` interleaved runs of ``--duration`` s per family (each family sees the same
load drift), random actions drawn beforehand, after a warm-up that compiles and picks the
kernel; the best run of each family (the least disturbed on shared cores) and the median.
The ratio to the sinusoid times the idle 1024-env sine figure of
``benchmarks/results/env_speed.json`` estimates each family's idle rate, set against the
1e6 env-steps/s target. Also written: the harmonic table's interpolation error (the
folded circulatory term of the strokes, ``solver.laws.gait_harmonics``).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np
from outputs import RESULTS, add_out_argument

from solver.laws.gait_harmonics import harmonic_table_error
from training.common.io import atomic_write_json, read_json

FAMILIES = ("sine", "shaped", "fourier", "intermittent")
#: The 1024-env vector-env target [env-steps/s].
TARGET = 1e6


def vector_rate(family: str, num_envs: int, duration: float) -> float:
    """Env-steps per second of the native vector env of ``family`` (random actions)."""
    from swimenv.envs.vector import PitchingSwimmerVectorEnv

    env = PitchingSwimmerVectorEnv(num_envs=num_envs, gait=family)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    width = env.single_action_space.shape[0]
    pool = [rng.uniform(-1, 1, (num_envs, width)).astype(np.float32) for _ in range(16)]
    for a in pool[:8]:  # warm-up: compile (cached), the kernel chooser's trials
        env.step(a)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < duration:
        for a in pool:
            env.step(a)
        steps += len(pool)
    return steps * num_envs / (time.perf_counter() - start)


def build_parser() -> argparse.ArgumentParser:
    """The command line: timing settings and ``--out``."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=0.5)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--num-envs", type=int, default=1024)
    ap.add_argument("--machine", default="loaded shared 2-core box",
                    help="how the result file describes the machine")  # fmt: skip
    add_out_argument(ap, "gait_speed.json")
    return ap


def main(argv: list[str] | None = None) -> dict:
    """Measure and write the results to ``--out``."""
    args = build_parser().parse_args(argv)
    runs: dict[str, list[float]] = {fam: [] for fam in FAMILIES}
    for _ in range(args.repeats):
        for fam in FAMILIES:
            runs[fam].append(vector_rate(fam, args.num_envs, args.duration))
    best = {fam: max(v) for fam, v in runs.items()}
    median = {fam: statistics.median(v) for fam, v in runs.items()}
    ratio = {fam: best[fam] / best["sine"] for fam in FAMILIES}
    idle = read_json(RESULTS / "env_speed.json")["median"]["swimmer_vector_1024"]
    estimate = {fam: ratio[fam] * idle for fam in FAMILIES}
    for fam in FAMILIES:
        print(f"{args.num_envs} envs {fam:12s} best {best[fam] / 1e6:.3f} M env-steps/s "
              f"({ratio[fam]:.2f} x sine), median {median[fam] / 1e6:.3f} M; x idle sine "
              f"{estimate[fam] / 1e6:.2f} M", flush=True)  # fmt: skip
    result = {
        "what": "native vector env, env-steps/s per gait family, interleaved with the sinusoid",
        "num_envs": args.num_envs,
        "duration": args.duration,
        "repeats": args.repeats,
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "machine": args.machine,
        "env_steps_per_s_best": best,
        "env_steps_per_s_median": median,
        "best_over_sine": ratio,
        "idle_sine_1024": {"env_steps_per_s": idle, "source": "env_speed.json median"},
        "idle_estimate": estimate,
        "target": TARGET,
        "target_reached": {fam: bool(estimate[fam] >= TARGET) for fam in FAMILIES},
        "slowest_family_over_target": min(estimate.values()) / TARGET,
        "harmonic_table_error": harmonic_table_error(),
        "runs": runs,
        "command": "python benchmarks/bench_gait_speed.py --out benchmarks/results/gait_speed.json",
    }
    atomic_write_json(args.out, result)
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
