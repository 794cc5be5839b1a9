"""The callbacks and logs of ``swimenv train`` that survive a kill and continue on resume.

* :class:`AtomicCheckpoint` writes each checkpoint as a pair (VecNormalize pickle, then
  the replay buffer, then the model zip, each through a temporary file and an atomic
  rename), so a checkpoint whose zip exists is whole; a resume tries the newest pair
  first and falls back to the next older one when a file is missing or unreadable.
* :class:`ContinuedEval` is SB3's ``EvalCallback`` continuing a resumed run's
  ``evaluations.npz`` (the entries up to the checkpoint it resumed from, then the new
  ones; every save an atomic rename) and saving ``best_model.zip`` with
  ``best_vecnormalize.pkl`` atomically, only when it beats the best of the whole history.
* :func:`monitor` is SB3's ``VecMonitor`` writing ``monitor.csv``: a new file for a new
  run; on resume the old file is continued (no second header, the ``t`` column still
  counting from the first session's start, a torn last line from a kill dropped).
  ``monitor.csv`` is an append-only log flushed row by row, not rewritten atomically: a
  kill can tear at most its last line, which the next resume removes.

* :func:`progress_bar` counts the env steps a ``learn`` call really runs, never past them.

Every file is written inside the run folder only: each destination goes through
:func:`training.learning.run_folder.check_inside` (no symbolic link on the way, resolved under the
folder) before it is opened.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from training.common.io import atomic_path
from training.learning.run_folder import check_inside

__all__ = ["AtomicCheckpoint", "ContinuedEval", "monitor", "progress_bar", "save_checkpoint"]


def save_checkpoint(model: Any, folder: Path, steps: int, replay: bool) -> Path:
    """Write checkpoint ``steps`` of ``model`` to ``folder``: ``rl_model_vecnormalize_<n>_
    steps.pkl`` (when normalised), ``rl_model_replay_buffer_<n>_steps.pkl`` (``replay``, if
    the model has a buffer), then ``rl_model_<n>_steps.zip`` last, each atomically; returns
    the zip's path (its presence marks the pair complete). ``folder`` is the run folder's
    ``checkpoints/``: every file is checked to stay inside the run folder (its parent)."""
    folder = Path(folder)
    check_inside(folder.parent, folder)
    folder.mkdir(parents=True, exist_ok=True)

    def inside(name: str) -> Path:
        return check_inside(folder.parent, folder / name)

    norm = model.get_vec_normalize_env()
    if norm is not None:
        with atomic_path(inside(f"rl_model_vecnormalize_{steps}_steps.pkl")) as tmp:
            norm.save(str(tmp))
    if replay and getattr(model, "replay_buffer", None) is not None:
        with atomic_path(inside(f"rl_model_replay_buffer_{steps}_steps.pkl")) as tmp:
            model.save_replay_buffer(tmp)
    zip_path = inside(f"rl_model_{steps}_steps.zip")
    with atomic_path(zip_path) as tmp:
        model.save(tmp)
    return zip_path


def _callback_base():
    from stable_baselines3.common.callbacks import BaseCallback

    return BaseCallback


class AtomicCheckpoint(_callback_base()):
    """A checkpoint every ``period`` env steps (when ``num_timesteps`` crosses a multiple
    of it: for a new run the steps SB3's ``CheckpointCallback`` saves at), written by
    :func:`save_checkpoint` under ``folder``."""

    def __init__(self, folder: Path, period: int, replay: bool) -> None:
        super().__init__()
        self.folder, self.period, self.replay = Path(folder), int(period), bool(replay)
        self._last = 0

    def _init_callback(self) -> None:
        self._last = self.model.num_timesteps // self.period  # a resumed run: its steps

    def _on_step(self) -> bool:
        k = self.num_timesteps // self.period
        if k > self._last:
            self._last = k
            save_checkpoint(self.model, self.folder, self.num_timesteps, self.replay)
        return True


def _history(path: Path, up_to: int) -> dict[str, list]:
    """The entries of ``evaluations.npz`` at ``path`` with timesteps <= ``up_to``."""
    out: dict[str, list] = {"timesteps": [], "results": [], "ep_lengths": [], "successes": []}
    if not path.is_file():
        return out
    try:
        with np.load(path) as data:
            keep = np.asarray(data["timesteps"]) <= up_to
            for key in out:
                if key in data.files:
                    out[key] = [v.tolist() for v in np.asarray(data[key])[keep]]
    except (OSError, ValueError, KeyError, EOFError) as exc:
        print(f"swimenv-train: {path} unreadable ({exc}): evaluations start anew")
    return out


def _eval_base():
    from stable_baselines3.common.callbacks import EvalCallback

    return EvalCallback


class ContinuedEval(_eval_base()):
    """SB3's ``EvalCallback`` writing ``<run_dir>/evaluations.npz`` and the best model
    atomically; with ``resumed_from`` (the checkpoint's timesteps) it continues the
    history already in the folder (entries up to that step kept, the best of them the
    mark to beat)."""

    def __init__(self, eval_env: Any, run_dir: Path, resumed_from: int | None, **kwargs: Any):
        super().__init__(eval_env, log_path=None, best_model_save_path=None, **kwargs)
        self.run_dir = Path(run_dir)
        self.log_path = str(self.run_dir / ".evaluations.partial")  # np.savez adds .npz
        if resumed_from is not None:
            old = _history(self.run_dir / "evaluations.npz", resumed_from)
            self.evaluations_timesteps = [int(t) for t in old["timesteps"]]
            self.evaluations_results = old["results"]
            self.evaluations_length = old["ep_lengths"]
            self.evaluations_successes = old["successes"]
            if old["results"]:
                self.best_mean_reward = max(float(np.mean(r)) for r in old["results"])

    def _inside(self, name: str) -> Path:
        return check_inside(self.run_dir, self.run_dir / name)

    def _on_step(self) -> bool:
        n, best = len(self.evaluations_timesteps), self.best_mean_reward
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self._inside(Path(self.log_path).name + ".npz")  # np.savez follows links
        go_on = super()._on_step()
        if len(self.evaluations_timesteps) > n:
            os.replace(self.log_path + ".npz", self._inside("evaluations.npz"))
            if self.best_mean_reward > best:
                norm = self.model.get_vec_normalize_env()
                if norm is not None:
                    with atomic_path(self._inside("best_vecnormalize.pkl")) as tmp:
                        norm.save(str(tmp))
                with atomic_path(self._inside("best_model.zip")) as tmp:
                    self.model.save(tmp)
        return go_on


def _continue_csv(path: Path) -> float | None:
    """Prepare ``monitor.csv`` at ``path`` for appending: drop a torn last line; returns
    the first session's ``t_start``, or None when the file has no whole header."""
    if not path.is_file():
        return None
    data = path.read_bytes()
    if not data.endswith(b"\n"):
        data = data[: data.rfind(b"\n") + 1]
        with open(path, "r+b") as fh:
            fh.truncate(len(data))
    lines = data.split(b"\n")
    if len(lines) < 3 or not lines[0].startswith(b"#") or not lines[1].startswith(b"r,l,t"):
        return None
    try:
        return float(json.loads(lines[0][1:])["t_start"])
    except (ValueError, KeyError, TypeError):
        return None


def monitor(venv: Any, path: Path, resumed: bool) -> Any:
    """``VecMonitor(venv)`` logging episodes to ``path`` (``monitor.csv``): a new file, or,
    when ``resumed`` and the file has a whole header, the old one continued (see the
    module docstring)."""
    from stable_baselines3.common.monitor import ResultsWriter
    from stable_baselines3.common.vec_env import VecMonitor

    check_inside(Path(path).parent, path)  # the run folder's own file, not a link
    t_start = _continue_csv(path) if resumed else None
    if t_start is None:
        return VecMonitor(venv, str(path))
    wrapped = VecMonitor(venv)
    wrapped.t_start = t_start
    wrapped.results_writer = ResultsWriter(str(path), override_existing=False)
    return wrapped


def progress_bar(total: int) -> Any:
    """A progress bar over ``total`` env steps that never counts past its total."""
    from stable_baselines3.common.callbacks import BaseCallback

    class ProgressBar(BaseCallback):
        def _on_training_start(self) -> None:
            import warnings

            from tqdm import TqdmExperimentalWarning
            from tqdm.rich import tqdm

            warnings.filterwarnings("ignore", category=TqdmExperimentalWarning)

            self.pbar = tqdm(total=total)

        def _on_step(self) -> bool:
            self.pbar.update(min(self.training_env.num_envs, total - self.pbar.n))
            return True

        def _on_training_end(self) -> None:
            self.pbar.refresh()
            self.pbar.close()

    return ProgressBar()
