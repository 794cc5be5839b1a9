"""The policy side of ``swimenv transfer``: which policy, and its episodes on BEM and surrogate.

The policy is an agent given by the caller, a trained run folder (its model pickles loaded
with the pickle warning unless trusted, its files' digests naming it in the cache) or a
PPO trained here on the surrogate. Each
episode on the BEM is cached as its own JSON file (``<out>/cache/episode_<hash>.json``).
"""

from __future__ import annotations

import hashlib
import time
from pathlib import Path
from typing import Any

import swimenv
from agents import load_agent
from agents.learned import find_model
from training.common.cases import episode_record, episode_record_problems, read_cache_record
from training.common.episode import TRACE_KEYS, run_episode
from training.common.io import atomic_write_json, jsonable
from training.transfer.study import cache_key

__all__ = ["env_kwargs", "load_policy", "policy_episode", "train_policy"]


def env_kwargs(config, **extra: Any) -> dict[str, Any]:
    """The env keywords of the task ``config`` (a SwimmerConfig), updated by ``extra``."""
    return {
        "aspect_ratio": config.aspect_ratio,
        "lighthill": config.lighthill,
        "mass_ratio": config.mass_ratio,
        "chord": config.chord,
        "density": config.density,
        "coefficients": config.coefficients
        if isinstance(config.coefficients, str)
        else config.coeffs,
        "frequency_range": config.frequency_range,
        "amplitude_range": config.amplitude_range,
        **extra,
    }


def policy_episode(
    agent: Any,
    target: float,
    env_kwargs: dict[str, Any],
    cycles: int = 30,
    settle: int = 10,
    label: str | None = None,
    cache_dir: str | Path | None = None,
    progress: bool = False,
) -> dict[str, Any]:
    """Run ``agent`` at ``target`` for ``cycles`` cycles from U_0 = U_t; settled means.

    The env is ``gym.make(ENV_ID, target_speed=target, initial_speed=target, **env_kwargs)``.
    Returns the per-cycle traces (speed, power, frequency, amplitude, predicted speed and
    power) and their means over the last ``settle`` cycles with the speed error U/U_t - 1;
    with ``cache_dir`` and a ``label`` naming the policy the result is cached on disk.
    """
    import gymnasium as gym

    inputs = {
        "target": float(target),
        "cycles": int(cycles),
        "settle": int(settle),
        "label": label,
        **env_kwargs,
    }
    path = None
    if cache_dir is not None and label is not None:
        path = Path(cache_dir) / f"{cache_key('episode', **inputs)}.json"
        cached = read_cache_record(path, jsonable(inputs), episode_record_problems)
        if cached is not None:
            return {**cached, "cached": True}
    from tqdm.auto import tqdm

    start = time.perf_counter()
    env = gym.make(
        swimenv.ENV_ID, target_speed=float(target), initial_speed=float(target), **env_kwargs
    )
    with tqdm(
        total=cycles, disable=not progress, desc=f"policy U_t={target:.3g}", leave=False
    ) as bar:

        def tick(info: dict[str, Any]) -> None:
            bar.update(1)
            bar.set_postfix(
                U=f"{info['speed']:.4g}", f=f"{info['frequency']:.3g}", A=f"{info['amplitude']:.3g}"
            )

        ep = run_episode(env, agent, seed=0, cycles=cycles, keys=TRACE_KEYS, on_cycle=tick)
    env.close()
    rec = episode_record(inputs, target, ep, settle, time.perf_counter() - start)
    if path is not None:
        atomic_write_json(path, rec)
    return {**rec, "cached": False}


def _shown_path(path: Path) -> str:
    """``path`` relative to the working folder when it lies below it (labels land in result
    files, which must not carry machine paths), else as resolved."""
    resolved = path.resolve()
    try:
        return str(resolved.relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(resolved)


def _file_digest(path: Path) -> str:
    return hashlib.sha1(path.read_bytes()).hexdigest()[:16]


def load_policy(run_dir: str | Path, trusted: bool = False) -> tuple[Any, str]:
    """(agent, cache label) of a trained run folder; the label names the model zip and the
    digests of it and its VecNormalize statistics. The model pickles are loaded with the
    pickle warning unless ``trusted`` (a run this process trained, or ``--trust``); the
    statistics always through the restricted unpickler (:func:`agents.load_agent`)."""
    zip_path, norm = find_model(run_dir)
    label = f"{_shown_path(zip_path)}:{_file_digest(zip_path)}"
    if norm is not None:
        label += f":{_file_digest(norm)}"
    return load_agent(run_dir, trusted=trusted), label


def train_policy(
    env_kwargs: dict[str, Any], out: Path, timesteps: int | None, seed: int, progress: bool
) -> Path:
    """Train PPO on the surrogate (``ppo.yml``, ``timesteps`` overriding its budget) under
    ``<out>/train``; returns the run folder."""
    from training.learning.train import train

    res = train(
        "ppo",
        env_kwargs=env_kwargs,
        n_timesteps=timesteps,
        runs_root=out / "train",
        seed=seed,
        progress_bar=progress,
    )
    return res.run_dir
