"""The stages of ``swimenv learn --backend bem``: reproducible threads, reuse and resume.

* :func:`pinned_threads`: one BLAS thread (the panel method's LU solves give other last
  bits with another OpenBLAS thread count, which a PPO run on the BEM amplifies into
  another policy) and one torch thread, in this process and in the BEM worker processes
  it starts, so that a rerun on the same machine gives the same policy whatever its core
  count or load.
* :func:`train_stage`: a training stage whose complete run folder (same configuration,
  ``model.zip`` and ``train.json`` at its budget) is already under the runs root is
  reused; one that was interrupted after a checkpoint is resumed from it; anything else
  trains anew.
* :func:`check_cache`: a BEM cache record that is not a JSON mapping of finite numbers
  where numbers belong is set aside with a warning (and so recomputed), never a traceback.
"""

from __future__ import annotations

import contextlib
import ctypes
import math
import os
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import yaml

from training.common.io import read_json

__all__ = ["check_cache", "find_runs", "pinned_threads", "set_blas_threads", "train_stage"]

#: Variables that fix the BLAS/OpenMP thread count of the worker processes at their start.
THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
#: (get, set) entry points of the OpenBLAS builds numpy and scipy ship, and of a system one.
_OPENBLAS_API = (
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
)


def _loaded_openblas() -> list[str]:
    try:
        with open("/proc/self/maps") as fh:  # Linux; elsewhere the variables alone act
            return sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower() and ".so" in ln})
    except OSError:
        return []


def set_blas_threads(n: int) -> dict[str, int]:
    """Set the thread count of every OpenBLAS loaded in this process to ``n``; returns the
    previous count per library path (empty where none is found)."""
    previous = {}
    for path in _loaded_openblas():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get_name, set_name in _OPENBLAS_API:
            if hasattr(lib, set_name) and hasattr(lib, get_name):
                previous[path] = int(getattr(lib, get_name)())
                getattr(lib, set_name)(ctypes.c_int(int(n)))
                break
    return previous


@contextlib.contextmanager
def pinned_threads() -> Iterator[None]:
    """One BLAS and one torch thread here and in the worker processes started inside (the
    variables of :data:`THREAD_VARIABLES`); the previous settings come back on exit."""
    import scipy.linalg  # noqa: F401  (scipy's own OpenBLAS, the panel method's LU: load it)
    import torch

    saved_env = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    saved_torch = torch.get_num_threads()
    os.environ.update({k: "1" for k in THREAD_VARIABLES})  # for the libraries loaded later
    saved_blas = set_blas_threads(1)
    torch.set_num_threads(1)
    try:
        yield
    finally:
        for k, v in saved_env.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        for path, n in saved_blas.items():
            lib = ctypes.CDLL(path)
            for _, set_name in _OPENBLAS_API:
                if hasattr(lib, set_name):
                    getattr(lib, set_name)(ctypes.c_int(n))
                    break
        torch.set_num_threads(saved_torch)


# ------------------------------------------------------------------ reuse and resume
def _config(run_dir: Path) -> dict[str, Any] | None:
    try:
        config = yaml.safe_load((run_dir / "config.yml").read_text())
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return None
    return config if isinstance(config, dict) else None


def _complete(run_dir: Path, budget: int) -> bool:
    summary = read_json(run_dir / "train.json")
    steps = summary.get("timesteps") if isinstance(summary, dict) else None
    return (
        (run_dir / "model.zip").is_file()
        and isinstance(steps, int)
        and not isinstance(steps, bool)
        and steps >= budget
    )


def find_runs(runs_root: Path, want: dict[str, Any], init_from: Path | None) -> list[Path]:
    """The run folders under ``runs_root/ppo``, newest first, whose ``config.yml`` holds the
    seed and the resolved hyperparameter entry ``want`` (and, for a fine-tune, the run
    ``init_from`` it started from)."""
    folder = Path(runs_root) / "ppo"
    found = []
    for run_dir in folder.glob("*_*") if folder.is_dir() else ():
        if run_dir.is_symlink() or not run_dir.is_dir():
            continue
        config = _config(run_dir)
        if not config or config.get("seed") != want["seed"]:
            continue
        if config.get("hyperparams") != want["hyperparams"]:
            continue
        stored = (config.get("settings") or {}).get("init_from")
        if (init_from is None) != (stored is None):
            continue
        # the start run lies in the same root: its folder name names it (a stored relative
        # path is relative to the directory the run was started from)
        if init_from is not None and Path(str(stored)).name != Path(init_from).name:
            continue
        suffix = run_dir.name.rsplit("_", 1)[-1]
        found.append((int(suffix) if suffix.isdigit() else 0, run_dir))
    return [run_dir for _, run_dir in sorted(found, reverse=True)]


def train_stage(label: str, runs_root: Path, seed: int, entry: dict[str, Any],
                train_kw: dict[str, Any]):  # fmt: skip
    """Train one stage, reusing or resuming its run folder (module docstring). ``entry``
    is the resolved hyperparameter entry the run would store; ``train_kw`` the keywords
    of :func:`training.learning.train.train`. Returns (the TrainResult, how: "trained", "reused" or
    "resumed"); a complete folder wins over an interrupted one, the newest over older."""
    from training.learning.train import TrainResult, train

    init_from = train_kw.get("init_from")
    want = {"seed": int(seed), "hyperparams": entry}
    budget = int(entry["n_timesteps"])
    runs = find_runs(runs_root, want, init_from)
    for run_dir in runs:
        if _complete(run_dir, budget):
            summary = read_json(run_dir / "train.json")
            print(f"({label}) reusing {run_dir} ({summary['timesteps']} steps, complete)")
            norm = run_dir / "vecnormalize.pkl"
            return TrainResult(
                run_dir, run_dir / "model.zip", norm if norm.is_file() else None,
                int(summary["timesteps"]), float(summary.get("wall_time_s", 0.0)),
                _config(run_dir), float(summary.get("cpu_time_last_session_s", 0.0)),
            ), "reused"  # fmt: skip
    for run_dir in runs:
        if any((run_dir / "checkpoints").glob("rl_model_*_steps.zip")):
            print(f"({label}) resuming the interrupted {run_dir} from its newest checkpoint")
            given = ("init_from", "conf_file", "hyperparams", "env_kwargs", "n_timesteps")
            kw = {k: v for k, v in train_kw.items() if k not in given}
            return train("ppo", resume=run_dir, n_timesteps=budget, **kw), "resumed"
    print(f"== ({label}) PPO: {entry['env_kwargs']} ==")
    return train("ppo", runs_root=runs_root, seed=seed, **train_kw), "trained"


# ------------------------------------------------------------------------ BEM cache
#: Number fields of the BEM cache records (a record holding one of these as anything but
#: a finite real number is set aside).
_CRUISE_NUMBERS = ("amplitude", "frequency", "speed", "power", "thrust", "drag", "efficiency",
                   "C_T_net", "k", "power_constant", "cycles")  # fmt: skip
_EPISODE_NUMBERS = ("target", "speed_error")


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _record_problem(path: Path) -> str | None:
    rec = read_json(path)
    if not isinstance(rec, dict) or not isinstance(rec.get("inputs"), dict):
        return "not a JSON record with its inputs"
    if path.name.startswith("cruise_"):
        if rec.get("status") != "ok":
            return None if rec.get("status") == "failed" else f"status {rec.get('status')!r}"
        for key in _CRUISE_NUMBERS:
            if not _is_number(rec.get(key)):
                return f"{key!r} is {rec.get(key)!r}, not a finite number"
        if rec["speed"] <= 0 or rec["k"] <= 0:
            return "a cruise speed that is not positive"
    elif path.name.startswith("episode_"):
        for key in _EPISODE_NUMBERS:
            if not _is_number(rec.get(key)) and rec.get("failure") is None:
                return f"{key!r} is {rec.get(key)!r}, not a finite number"
        traces, settled = rec.get("traces"), rec.get("settled")
        if not isinstance(traces, dict) or not isinstance(settled, dict):
            return "no traces or settled means"
        for key, values in traces.items():
            if not isinstance(values, list) or not all(
                v is None or isinstance(v, int | float) and not isinstance(v, bool) for v in values
            ):
                return f"trace {key!r} is not a list of numbers"
    return None


def check_cache(cache_dir: str | Path) -> list[Path]:
    """Set aside (``<name>.bad``, with a warning naming the file and the field) every record
    of the BEM cache ``cache_dir`` that :func:`_record_problem` rejects, so that it is
    computed again; returns the paths set aside."""
    bad = []
    folder = Path(cache_dir)
    for path in sorted(folder.glob("*.json")) if folder.is_dir() else ():
        problem = _record_problem(path)
        if problem is None:
            continue
        aside = path.with_suffix(".json.bad")
        os.replace(path, aside)
        warnings.warn(f"{path}: {problem}; set aside as {aside.name}, to be computed again",
                      stacklevel=2)  # fmt: skip
        bad.append(aside)
    return bad
