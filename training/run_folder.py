"""Run folders of ``swimenv train``: ``runs/<algo>/<env>_<n>/``, their config and summary.

A new run gets the next free ``<env>_<n>`` (created atomically, so two trainings never
share one) and its resolved configuration as ``config.yml``; ``--resume`` reads that
file back. The newest checkpoint, the final model files and ``train.json`` (timesteps,
wall and CPU time) are found and written here.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

import swimenv
from training.common.io import atomic_path, atomic_write_json, atomic_write_text
from training.hyperparameters import load_hyperparams

__all__ = [
    "RunFolder",
    "latest_checkpoint",
    "new_run",
    "next_run_dir",
    "resume_run",
    "save_model_files",
    "write_summary",
]


@dataclass
class RunFolder:
    """A run folder and what it trains: algorithm, env id, seed and the resolved
    hyperparameter entry (``config["hyperparams"]``), plus whether it is resumed."""

    run_dir: Path
    algo: str
    env_id: str
    seed: int
    entry: dict[str, Any]
    config: dict[str, Any]
    resumed: bool = False


def next_run_dir(root: Path, algo: str, env_id: str) -> Path:
    """Create and return ``root/<algo>/<env name>_<n>`` with the smallest free ``n``."""
    folder = Path(root) / algo
    folder.mkdir(parents=True, exist_ok=True)
    name = env_id.split("/")[-1]
    n = 1
    while True:
        try:
            (folder / f"{name}_{n}").mkdir()
            return folder / f"{name}_{n}"
        except FileExistsError:
            n += 1


def new_run(
    algo: str,
    env_id: str = swimenv.ENV_ID,
    env_kwargs: dict[str, Any] | None = None,
    hyperparams: dict[str, Any] | None = None,
    n_timesteps: int | None = None,
    runs_root: str | Path = "runs",
    seed: int = 0,
    conf_file: str | Path | None = None,
) -> RunFolder:
    """A new run folder with its ``config.yml``: the YAML entry of ``algo`` for ``env_id``
    updated by ``hyperparams``, ``env_kwargs`` (key by key) and ``n_timesteps``."""
    algo = algo.lower()
    entry = load_hyperparams(algo, env_id, conf_file)
    entry.update(hyperparams or {})
    entry["env_kwargs"] = {**(entry.get("env_kwargs") or {}), **(env_kwargs or {})}
    if n_timesteps is not None:
        entry["n_timesteps"] = int(n_timesteps)
    run_dir = next_run_dir(Path(runs_root), algo, env_id)
    config = {"algo": algo, "env_id": env_id, "seed": int(seed), "hyperparams": entry}
    atomic_write_text(run_dir / "config.yml", yaml.safe_dump(config, sort_keys=False))
    return RunFolder(run_dir, algo, env_id, int(seed), entry, config)


def resume_run(run_dir: str | Path, n_timesteps: int | None = None) -> RunFolder:
    """The run folder ``run_dir`` as its ``config.yml`` describes it (``n_timesteps``, if
    given, replaces the budget in memory; the file keeps the original)."""
    run_dir = Path(run_dir)
    config = yaml.safe_load((run_dir / "config.yml").read_text())
    entry = config["hyperparams"]
    if n_timesteps is not None:
        entry["n_timesteps"] = int(n_timesteps)
    return RunFolder(run_dir, config["algo"], config["env_id"], config["seed"], entry, config, True)


def latest_checkpoint(run_dir: str | Path) -> tuple[Path, Path | None, int] | None:
    """(model zip, VecNormalize pickle or None, timesteps) of a run's newest checkpoint."""
    folder = Path(run_dir) / "checkpoints"
    best = None
    for p in folder.glob("rl_model_*_steps.zip"):
        m = re.fullmatch(r"rl_model_(\d+)_steps\.zip", p.name)
        if m and (best is None or int(m.group(1)) > best[2]):
            best = (p, None, int(m.group(1)))
    if best is None:
        return None
    norm = folder / f"rl_model_vecnormalize_{best[2]}_steps.pkl"
    return best[0], norm if norm.is_file() else None, best[2]


def save_model_files(model: Any, run_dir: Path, normalized: bool) -> tuple[Path, Path | None]:
    """Write ``model.zip`` (and ``vecnormalize.pkl`` when ``normalized``) atomically;
    returns their paths (the second None without normalisation)."""
    model_path = run_dir / "model.zip"
    with atomic_path(model_path) as tmp:
        model.save(tmp)
    norm_path = None
    if normalized:
        norm_path = run_dir / "vecnormalize.pkl"
        with atomic_path(norm_path) as tmp:
            model.get_vec_normalize_env().save(str(tmp))
    return model_path, norm_path


def write_summary(
    run: RunFolder,
    timesteps: int,
    wall: float,
    cpu: float,
    resumed_from: int | None,
    torch_threads: int,
) -> dict[str, Any]:
    """Write ``train.json`` (atomically) and return it: timesteps, wall time (summed over
    the sessions of a resumed run), this session's wall and CPU time, the checkpoint it
    resumed from, the torch threads and the CPU count."""
    previous = {}
    path = run.run_dir / "train.json"
    if path.is_file():
        previous = json.loads(path.read_text())
    summary = {
        "algo": run.algo,
        "env_id": run.env_id,
        "timesteps": int(timesteps),
        "wall_time_s": wall + float(previous.get("wall_time_s", 0.0)) * (resumed_from is not None),
        "wall_time_last_session_s": wall,
        # CPU seconds of this process (all threads): robust to other load on shared cores
        "cpu_time_last_session_s": cpu,
        "resumed_from": resumed_from,
        "torch_threads": torch_threads,
        "cpu_count": os.cpu_count(),
    }
    atomic_write_json(path, summary)
    return summary
