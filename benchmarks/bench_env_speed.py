"""Env throughput: single env and native vector env vs CartPole-v1, measured in one run.

    python benchmarks/bench_env_speed.py [--duration 2] [--repeats 3]

Single envs are timed with Gymnasium's ``benchmark_step`` (random actions from the action
space, reset at episode end). Vector envs (1, 64, 1024 sub-envs) are stepped with random
actions drawn beforehand, so the figure is the env's own cost. Each figure is the median of
``--repeats`` runs; results go to ``benchmarks/results/local/env_speed.json`` (``--out
benchmarks/results/env_speed.json`` regenerates the committed reference).
Targets: single env >= CartPole-v1; 1024-env vector env >= 1e6 env-steps/s on 2 cores,
also with the wake memory of the surrogate (``dynamics="wake_lag"``, the ``*_wake_lag``
figures).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import tempfile
import time

import gymnasium as gym
import numpy as np
from gymnasium.utils.performance import benchmark_step
from outputs import add_out_argument

import swimenv


def vector_rate(env_id: str, num_envs: int, duration: float, **kwargs) -> float:
    """Env-steps per second of ``gym.make_vec(..., vectorization_mode="vector_entry_point")``."""
    mode = "vector_entry_point"
    venv = gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=mode, **kwargs)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    pool = (
        [venv.action_space.sample() for _ in range(16)]
        if env_id.startswith("CartPole")
        else [rng.uniform(-1, 1, (num_envs, 2)).astype(np.float32) for _ in range(16)]
    )
    for a in pool[:4]:  # warm-up (numba caches, allocator)
        venv.step(a)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < duration:
        for a in pool:
            venv.step(a)
        steps += len(pool)
    rate = steps * num_envs / (time.perf_counter() - start)
    venv.close()
    return rate


def single_rate(env_id: str, duration: float, **kwargs) -> float:
    """Steps per second of one ``gym.make`` env (Gymnasium's ``benchmark_step``)."""
    env = gym.make(env_id, **kwargs)
    benchmark_step(env, target_duration=0.2)  # warm-up
    return float(benchmark_step(env, target_duration=duration))


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=2.0, help="seconds per measurement")
    parser.add_argument("--repeats", type=int, default=3)
    add_out_argument(parser, "env_speed.json")
    return parser


def main(argv: list[str] | None = None) -> dict:
    """Measure, print the table and write the JSON; returns the results."""
    args = build_parser().parse_args(argv)

    from tqdm.auto import tqdm

    lag = {"dynamics": "wake_lag", "coefficients": "bem"}
    figures = {
        "cartpole_single": lambda: single_rate("CartPole-v1", args.duration),
        "swimmer_single": lambda: single_rate(swimenv.ENV_ID, args.duration),
        "cartpole_vector_64": lambda: vector_rate("CartPole-v1", 64, args.duration),
        **{
            f"swimmer_vector_{n}": (lambda n=n: vector_rate(swimenv.ENV_ID, n, args.duration))
            for n in (1, 64, 1024)
        },
        "swimmer_single_wake_lag": lambda: single_rate(swimenv.ENV_ID, args.duration, **lag),
        "swimmer_vector_1024_wake_lag": lambda: vector_rate(
            swimenv.ENV_ID, 1024, args.duration, **lag
        ),
    }
    runs: dict[str, list[float]] = {}
    # one bar over every measurement (the first vector runs also compile the kernels)
    with tqdm(total=args.repeats * len(figures), desc="env speed", unit="run") as bar:
        for _ in range(args.repeats):  # interleave so load changes hit every figure alike
            for key, measure in figures.items():
                bar.set_postfix_str(key)
                runs.setdefault(key, []).append(measure())
                bar.update(1)
    med = {k: statistics.median(v) for k, v in runs.items()}
    result = {
        "units": "env-steps per second (median of repeats)",
        "machine": {"cpus": os.cpu_count(), "platform": platform.platform()},
        "median": med,
        "runs": runs,
        "ratios": {
            "single_vs_cartpole": med["swimmer_single"] / med["cartpole_single"],
            "vector64_vs_cartpole_vector64": med["swimmer_vector_64"] / med["cartpole_vector_64"],
            "vector1024_vs_1e6_target": med["swimmer_vector_1024"] / 1e6,
            "vector1024_wake_lag_vs_1e6_target": med["swimmer_vector_1024_wake_lag"] / 1e6,
            "wake_lag_vs_quasi_steady_1024": med["swimmer_vector_1024_wake_lag"]
            / med["swimmer_vector_1024"],
        },
        "command": "python benchmarks/bench_env_speed.py",
    }
    print(f"{'benchmark':<28}{'env-steps/s':>16}")
    for key, value in med.items():
        print(f"{key:<28}{value:>16,.0f}")
    for key, value in result["ratios"].items():
        print(f"{key:<28}{value:>16.2f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=args.out.parent, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(result, fh, indent=2)
    os.replace(tmp, args.out)
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
