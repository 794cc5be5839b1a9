"""BEM env throughput on dask actors (DaskVecEnv) -> benchmarks/results/bem_dask.json.

Measured, for ``backend="bem"`` at the env's default numerics (the extrapolated ``rl``
preset, AR 2, Li 0.1, every other keyword the env's default), at the centre gait after
``--warmup`` cycles (the wake near its lumped size):

* ``in_process`` (and ``in_process_end``, again after the dask runs: the load of a shared
  machine drifts): env cycles per second of one ``gym.make`` env stepped in this process;
* ``dask``: env cycles per second in total of a :class:`swimenv.dask_vec.DaskVecEnv` on
  a LocalCluster of 1 and of 2 single-threaded workers, one env per worker;
* ``overhead``: the per-step cost of the dask path, measured with the surrogate backend
  (a step of ~10 us, so the round trip dominates): ``overhead(N) = t_dask(N) -
  t_in_process`` for N = 1, 2 workers.

Model of the projection to N workers (one env each): a step waits for the slowest worker,
which costs ``t_cycle + t_overhead``, and the client sends and gathers one actor call per
sub-env, ``c_client`` each: ``t_step(N) = t_cycle + t_overhead + c_client * N``, with
``t_cycle`` the in-process cycle time (mean of the two runs), ``c_client`` the client's
CPU time per actor call in the surrogate runs (mean over 1 and 2 workers: the client's
event loop serialises this work, and CPU time, unlike the wall-time slope ``overhead(2) -
overhead(1)``, also reported, does not count waiting for a core on a busy machine) and
``t_overhead = overhead(1) - c_client`` (the latency of one round trip beyond it);
throughput ``N / t_step(N)`` env cycles per second. It assumes a worker per free core and
equal cycle times on every worker.

Run: ``python benchmarks/bench_bem_dask.py [--steps 40] [--out PATH]`` (~30 s on 2 cores).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from outputs import add_out_argument  # noqa: E402

from training.common.io import atomic_write_json  # noqa: E402

# swimenv.dask_vec (and with it Stable-Baselines3) is imported inside main(): the
# LocalCluster's spawned workers re-import this script's top level

BEM = dict(backend="bem", aspect_ratio=2.0, lighthill=0.1)
SURROGATE = dict(aspect_ratio=2.0, lighthill=0.1)
PROJECT = (1, 2, 4, 8, 16, 64)


def _timed_steps(step, n_envs: int, warmup: int, steps: int) -> dict:
    """Run ``warmup`` then ``steps`` calls of ``step(actions)`` at the centre gait."""
    actions = np.zeros((n_envs, 2), np.float32)
    for _ in range(warmup):
        step(actions)
    times, cpu = [], time.process_time()  # this process's CPU time, all its threads
    for _ in range(steps):
        start = time.perf_counter()
        step(actions)
        times.append(time.perf_counter() - start)
    mean = float(np.mean(times))
    return {
        "step_s": mean,
        "median_step_s": float(np.median(times)),
        "cycles_per_s": n_envs / mean,
        "client_cpu_per_env_step_s": (time.process_time() - cpu) / steps / n_envs,
        "steps": steps,
    }


def in_process(kwargs: dict, warmup: int, steps: int) -> dict:
    """One ``gym.make`` env stepped here (no vector env, no copies)."""
    import gymnasium as gym

    import swimenv

    env = gym.make(swimenv.ENV_ID, max_episode_steps=warmup + steps + 1, **kwargs)
    env.reset(seed=0)
    out = _timed_steps(lambda a: env.step(a[0]), 1, warmup, steps)
    env.close()
    return out


def on_dask(client, n_envs: int, kwargs: dict, warmup: int, steps: int) -> dict:
    """A DaskVecEnv of ``n_envs`` sub-envs on ``client``'s workers, stepped as SB3 does."""
    from swimenv.dask_vec import DaskVecEnv

    start = time.perf_counter()
    venv = DaskVecEnv(n_envs, client=client, max_episode_steps=warmup + steps + 1, **kwargs)
    made = time.perf_counter() - start
    assert len(set(venv.addresses)) == n_envs, "one env per worker"
    try:
        venv.seed(0)
        venv.reset()
        out = _timed_steps(venv.step, n_envs, warmup, steps)
    finally:
        venv.close()
    return {**out, "make_s": made}


def project(t_cycle: float, t_overhead: float, c_client: float) -> list[dict]:
    """The model's step time and throughput for ``PROJECT`` workers (one env each)."""
    rows = []
    for n in PROJECT:
        t_step = t_cycle + t_overhead + c_client * n
        rate = n / t_step
        rows.append({"workers": n, "step_s": t_step, "cycles_per_s": rate,
                     "speedup": rate * t_cycle, "efficiency": rate * t_cycle / n})  # fmt: skip
    return rows


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=40, help="timed BEM cycles per run")
    ap.add_argument("--warmup", type=int, default=10, help="BEM cycles before timing")
    ap.add_argument("--surrogate-steps", type=int, default=300, help="timed surrogate steps")
    add_out_argument(ap, "bem_dask.json")
    return ap


def main(argv: list[str] | None = None) -> dict:
    """Measure, project, print the table and write the JSON; returns the results."""
    args = build_parser().parse_args(argv)
    from dask.distributed import Client

    from swimenv.dask_vec import local_cluster

    load_start, start = os.getloadavg(), time.perf_counter()
    sur_warm = max(10, args.surrogate_steps // 10)
    out: dict = {"in_process": in_process(BEM, args.warmup, args.steps), "dask": {}}
    out["surrogate_in_process"] = in_process(SURROGATE, sur_warm, args.surrogate_steps)
    out["surrogate_dask"] = {}
    for n in (1, 2):
        cluster = local_cluster(n)
        with Client(cluster, direct_to_workers=True) as client:
            client.wait_for_workers(n)
            out["dask"][n] = on_dask(client, n, BEM, args.warmup, args.steps)
            out["surrogate_dask"][n] = on_dask(client, n, SURROGATE, sur_warm, args.surrogate_steps)
        cluster.close()
    # again at the end: the shared machine's load drifts, t_cycle is the mean of both
    out["in_process_end"] = in_process(BEM, args.warmup, args.steps)
    t_cycle = (out["in_process"]["step_s"] + out["in_process_end"]["step_s"]) / 2
    for row in out["dask"].values():
        row["speedup_vs_in_process"] = row["cycles_per_s"] * t_cycle
    t_sur = out["surrogate_in_process"]["step_s"]
    overhead = {n: out["surrogate_dask"][n]["step_s"] - t_sur for n in (1, 2)}
    slope = overhead[2] - overhead[1]
    cpu = [out["surrogate_dask"][n]["client_cpu_per_env_step_s"] for n in (1, 2)]
    c_client = float(np.mean(cpu))
    t_overhead = overhead[1] - c_client
    out["overhead"] = {"overhead_s": overhead, "slope_s": slope, "client_cpu_per_call_s": cpu,
                       "c_client_s": c_client, "t_overhead_s": t_overhead}  # fmt: skip
    out["model"] = {
        "formula": "t_step(N) = t_cycle + t_overhead + c_client * N; rate = N / t_step(N)",
        "t_cycle_s": t_cycle,
        "projection": project(t_cycle, t_overhead, c_client),
        "model_vs_measured_cycles_per_s": {
            n: {
                "model": n / (t_cycle + t_overhead + c_client * n),
                "measured": out["dask"][n]["cycles_per_s"],
            }
            for n in (1, 2)
        },  # fmt: skip
    }
    load_end = os.getloadavg()
    out["settings"] = {**BEM, "resolution": "rl (default)", "warmup": args.warmup,
                       "steps": args.steps, "surrogate_steps": args.surrogate_steps,
                       "wall_s": time.perf_counter() - start}  # fmt: skip
    out["machine"] = {"cpu_count": os.cpu_count(), "platform": platform.platform(),
                      "processor": platform.processor(), "python": platform.python_version(),
                      "load_average_1min": [load_start[0], load_end[0]]}  # fmt: skip
    out["note"] = (
        f"{os.cpu_count()}-core sandbox, shared with other jobs during the run (1-min load "
        f"average {load_start[0]:.1f} at the start, {load_end[0]:.1f} at the end): 2 workers "
        "can at most double the in-process rate, and the client, scheduler and both workers "
        "share these cores, so the 2-worker figures (and the wall-time slope of the "
        "overhead) include CPU contention that a worker per free core would not have; "
        "c_client is the client's CPU time per actor call for that reason. The projection "
        "assumes one free core per worker and equal cycle times."
    )
    _print(out)
    atomic_write_json(args.out, out, indent=1)
    return out


def _print(out: dict) -> None:
    over = out["overhead"]
    print(f"{'run':28s} {'step [ms]':>10s} {'cycles/s':>9s}")
    for key, label in (
        ("in_process", "in-process BEM"),
        ("in_process_end", "  (again, at the end)"),
    ):
        ip = out[key]
        print(f"{label:28s} {ip['step_s'] * 1e3:10.1f} {ip['cycles_per_s']:9.2f}")
    for n, row in out["dask"].items():
        label = f"DaskVecEnv BEM, {n} worker(s)"
        print(f"{label:28s} {row['step_s'] * 1e3:10.1f} {row['cycles_per_s']:9.2f} "
              f"x{row['speedup_vs_in_process']:.2f} in-process")  # fmt: skip
    sur = out["surrogate_in_process"]["step_s"] * 1e3
    print(f"{'in-process surrogate':28s} {sur:10.3f}")
    for n, row in out["surrogate_dask"].items():
        label = f"DaskVecEnv surrogate, {n} w."
        print(f"{label:28s} {row['step_s'] * 1e3:10.3f} {'':9s} overhead "
              f"{over['overhead_s'][n] * 1e3:.2f} ms")  # fmt: skip
    print(f"model: t_cycle {out['model']['t_cycle_s'] * 1e3:.1f} ms, t_overhead "
          f"{over['t_overhead_s'] * 1e3:.2f} ms, c_client {over['c_client_s'] * 1e3:.2f} ms "
          f"per actor (client CPU; wall-time slope {over['slope_s'] * 1e3:.2f} ms)")  # fmt: skip
    print(f"{'workers':>8s} {'step [ms]':>10s} {'cycles/s':>9s} {'speedup':>8s} {'eff.':>6s}")
    for r in out["model"]["projection"]:
        print(f"{r['workers']:8d} {r['step_s'] * 1e3:10.1f} {r['cycles_per_s']:9.1f} "
              f"{r['speedup']:8.2f} {r['efficiency']:6.1%}")  # fmt: skip


if __name__ == "__main__":
    main()
