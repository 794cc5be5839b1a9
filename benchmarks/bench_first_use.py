"""First use on a fresh install: seconds to the first result of each documented snippet.

    python benchmarks/bench_first_use.py [--out first_use.json] [--stages import single ...]

Each stage runs in a fresh Python process, first with an empty numba cache (a fresh
install: ``NUMBA_CACHE_DIR`` a new temporary folder, so every kernel compiles) and then
again on the cache that run left (the second use). Stages: ``import`` (``import
swimenv``), ``single`` (the README's quick start to its first step), ``vector`` (the
README's vectorised line, ``gym.make_vec(..., num_envs=1024)``, to its first step and its
second, which runs the other kernel), ``bem`` (``backend="bem"`` to its first step) and
``compile`` (``swimenv compile``, everything at once). Each process also reports the
seconds numba spent compiling the project's kernels (``solver.compile_notice``), its CPU
seconds (steadier than wall time on a shared machine) and whether the compile notice showed.
The committed ``benchmarks/results/first_use.json`` is the figure the README quotes; reruns
go to ``--out`` (default ``first_use.json`` here).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from outputs import add_out_argument

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from training.common.io import atomic_write_json  # noqa: E402

#: The committed figures the README quotes.
RESULTS = Path(__file__).parent / "results" / "first_use.json"
STAGES = ("import", "single", "vector", "bem", "compile")

# One stage, run in its own process: prints one JSON line of timings.
_PROBE = r"""
import json, sys, time
t0 = time.perf_counter()
stage = sys.argv[1]
out = {}
if stage == "compile":
    from training.cli import main
    main(["compile", "--quiet"])
    out["first_result_s"] = time.perf_counter() - t0
else:
    import gymnasium as gym
    import numpy as np
    import swimenv
    out["import_s"] = time.perf_counter() - t0
    if stage == "single":
        env = gym.make(swimenv.ENV_ID, aspect_ratio=2.0, lighthill=0.1, target_speed=0.2)
        env.reset(seed=0)
        env.step(env.action_space.sample())
    elif stage == "vector":
        env = gym.make_vec(swimenv.ENV_ID, num_envs=1024)
        env.reset(seed=0)
        env.step(env.action_space.sample())
        out["first_step_s"] = time.perf_counter() - t0
        env.step(env.action_space.sample())
    elif stage == "bem":
        env = gym.make(swimenv.ENV_ID, backend="bem")
        env.reset(seed=0)
        env.step(env.action_space.sample())
    out["first_result_s"] = time.perf_counter() - t0
try:
    from solver import compile_notice
    out["compiling_s"] = compile_notice.seconds_compiling()
except ImportError:  # a version without the notice (a before/after comparison)
    pass
out["cpu_s"] = time.process_time()  # all threads of the process: steadier under load
print("RESULT " + json.dumps(out))
"""


def run_stage(stage: str, cache_dir: str, root: Path = ROOT) -> dict:
    """Timings of ``stage`` in a fresh process on numba cache ``cache_dir`` (wall seconds
    and whether the compile notice showed on stderr), importing the project from
    ``root``."""
    env = {**os.environ, "NUMBA_CACHE_DIR": cache_dir}
    start = time.perf_counter()
    proc = subprocess.run(
        [sys.executable, "-c", _PROBE, stage],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"stage {stage} failed:\n{proc.stderr[-2000:]}")
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT "))
    out = json.loads(line[len("RESULT ") :])
    out["process_s"] = wall
    out["notice_shown"] = "swimenv: compiling" in proc.stderr
    return {k: round(v, 2) if isinstance(v, float) else v for k, v in out.items()}


def readme_text(doc: dict) -> str:
    """The README's sentence of figures from a results document (tests/ check it)."""
    st = doc["stages"]
    cold = {k: v["cold"] for k, v in st.items()}
    warm = {k: v["warm"] for k, v in st.items()}
    return (
        f"{cold['single']['first_result_s']:.0f} s to the quick start's first step, "
        f"{cold['vector']['first_step_s']:.0f} s to the 1024-env vector env's first step, "
        f"{cold['bem']['first_result_s']:.0f} s to the first BEM step "
        f"({warm['single']['first_result_s']:.1f}, {warm['vector']['first_step_s']:.1f} and "
        f"{warm['bem']['first_result_s']:.1f} s on the warm cache)"
    )


def build_parser() -> argparse.ArgumentParser:
    """The command line: the stages, ``--out`` and the source tree to measure."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stages", nargs="+", choices=STAGES, default=list(STAGES))
    add_out_argument(parser, "first_use.json")
    parser.add_argument(
        "--root", type=Path, default=ROOT, help="source tree to measure (before/after)"
    )
    return parser


def main(argv: list[str] | None = None) -> dict:
    """Run the stages cold and warm and write the results to ``--out``."""
    args = build_parser().parse_args(argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    results: dict = {}
    for stage in args.stages:
        with tempfile.TemporaryDirectory(prefix="numba-cache-") as cache:
            cold = run_stage(stage, cache, args.root)
            warm = run_stage(stage, cache, args.root)
        results[stage] = {"cold": cold, "warm": warm}
        print(f"{stage:8s} cold {cold['first_result_s']:6.1f} s   warm "
              f"{warm['first_result_s']:5.1f} s   notice cold/warm "
              f"{cold['notice_shown']}/{warm['notice_shown']}")  # fmt: skip
    doc = {
        "what": "seconds from process start to the first result of each documented snippet, "
        "with an empty numba cache (cold: a fresh install) and on the cache it left (warm)",
        "command": "python benchmarks/bench_first_use.py",
        "cpu_count": os.cpu_count(),
        "load_average_1min_at_start": load,
        "platform": platform.platform(),
        "python": platform.python_version(),
        "stages": results,
    }
    atomic_write_json(args.out, doc)
    print(f"wrote {args.out}")
    return doc


if __name__ == "__main__":
    main()
