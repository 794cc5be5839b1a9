"""Run folders of ``swimenv train``: ``runs/<algo>/<env>_<n>/``, their config and summary.

A new run gets the next free ``<env>_<n>`` (created atomically, so two trainings never
share one) and its resolved configuration as ``config.yml``; ``--resume`` reads that
file back. The newest checkpoint, the final model files and ``train.json`` (timesteps,
wall and CPU time) are found and written here.

A run folder handed over by someone else is input, not code: ``--resume`` accepts from its
``config.yml`` only the project's own env ids (:func:`check_env_id`: Gymnasium would import
the module an id names before a colon), refuses a folder holding a symbolic link anywhere
(:func:`refuse_symlinks`: a ``monitor.csv`` or ``checkpoints/`` pointing elsewhere would be
appended to or overwritten), and every file written here goes through
:func:`check_inside`, which resolves the destination and refuses one outside the folder.
"""

from __future__ import annotations

import os
import re
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

import swimenv
from training.common.io import atomic_path, atomic_write_json, atomic_write_text, read_json
from training.learning.hyperparameters import load_hyperparams, split_hyperparams
from training.learning.vec_envs import VEC_ENVS

__all__ = [
    "PROJECT_ENV_PREFIX",
    "RunFolder",
    "check_env_id",
    "check_inside",
    "check_settings",
    "discard_run",
    "refuse_symlinks",
    "latest_checkpoint",
    "new_run",
    "checkpoints",
    "next_run_dir",
    "project_env_ids",
    "read_config",
    "resolve_entry",
    "resume_run",
    "save_model_files",
    "update_settings",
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

    @property
    def settings(self) -> dict[str, Any]:
        """The CLI settings stored in ``config.yml`` (``eval_freq``, ``save_freq``, ...;
        empty for a run folder written before they were stored)."""
        return dict(self.config.get("settings") or {})


#: The namespace of the project's registered env ids: the only ids a run folder may name.
PROJECT_ENV_PREFIX = "swimenv/"


def project_env_ids() -> list[str]:
    """The env ids the project registers with Gymnasium (``swimenv/...``), sorted."""
    import gymnasium

    return sorted(k for k in gymnasium.registry if k.startswith(PROJECT_ENV_PREFIX))


def check_env_id(env_id: Any, source: str | Path) -> str:
    """``env_id`` if it is one of the project's registered ids, else ValueError naming
    ``source`` (the file it came from) and the accepted ids. Checked before Gymnasium sees
    the id: ``gym.make("module:Env-v0")`` imports ``module``, so an id from a file someone
    else wrote would choose code to run."""
    known = project_env_ids()
    if not isinstance(env_id, str) or env_id not in known:
        raise ValueError(
            f"{source}: env_id {env_id!r} is not one of the project's registered env ids "
            f"{known}: a run folder may name only those"
        )
    return env_id


def refuse_symlinks(run_dir: str | Path) -> None:
    """ValueError naming the first symbolic link found inside ``run_dir`` (at any depth:
    ``monitor.csv``, ``tb/``, ``checkpoints/``, model files, ``config.yml``, ...). A resumed
    run appends to and replaces its folder's files, and a link would carry those writes
    (or reads of pickles) to wherever it points; the folder itself may be reached through
    a link of the user's own."""
    root = Path(run_dir)
    for parent, dirs, files in os.walk(root, followlinks=False):
        for name in sorted(dirs) + sorted(files):
            entry = Path(parent) / name
            if entry.is_symlink():
                raise ValueError(
                    f"{entry}: a symbolic link inside the run folder (to "
                    f"{os.readlink(entry)!r}): refused; a run folder must hold its own "
                    "files (copy the target in, or start a new run)"
                )


def check_inside(run_dir: str | Path, path: str | Path) -> Path:
    """``path`` if writing it stays inside ``run_dir``: neither it nor a folder between
    it and ``run_dir`` is a symbolic link, and its resolved location lies under the
    resolved ``run_dir``; else ValueError naming the entry. Every writer of a run folder
    calls this before it writes."""
    root, path = Path(run_dir), Path(path)
    try:
        relative = path.relative_to(root)
    except ValueError:
        relative = None
    if relative is not None:  # no link anywhere between the folder and the file
        entry = root
        for part in relative.parts:
            entry = entry / part
            if entry.is_symlink():
                raise ValueError(f"{entry}: a symbolic link inside the run folder: refused")
    real_root = root.resolve()
    if not path.resolve().is_relative_to(real_root):
        raise ValueError(f"{path}: outside the run folder {root}: refused")
    return path


def discard_run(run: RunFolder) -> None:
    """Remove the folder of a new run whose setup failed before it trained (an empty
    numbered folder would otherwise be left behind by every failing attempt). A resumed
    run's folder is never removed."""
    if not run.resumed and run.run_dir.is_dir() and not run.run_dir.is_symlink():
        shutil.rmtree(run.run_dir, ignore_errors=True)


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
    settings: dict[str, Any] | None = None,
) -> RunFolder:
    """A new run folder with its ``config.yml``: the YAML entry of ``algo`` for ``env_id``
    updated by ``hyperparams``, ``env_kwargs`` (key by key) and ``n_timesteps``, and the
    run's other settings (``settings``: evaluation and checkpoint frequencies, threads,
    ...), which ``--resume`` reuses."""
    algo = algo.lower()
    entry = resolve_entry(algo, env_id, env_kwargs, hyperparams, n_timesteps, conf_file)
    run_dir = next_run_dir(Path(runs_root), algo, env_id)
    config = {"algo": algo, "env_id": env_id, "seed": int(seed), "hyperparams": entry}
    if settings:
        config["settings"] = dict(settings)
    atomic_write_text(
        check_inside(run_dir, run_dir / "config.yml"), yaml.safe_dump(config, sort_keys=False)
    )
    return RunFolder(run_dir, algo, env_id, int(seed), entry, config)


def resolve_entry(
    algo: str,
    env_id: str,
    env_kwargs: dict[str, Any] | None,
    hyperparams: dict[str, Any] | None,
    n_timesteps: int | None,
    conf_file: str | Path | None,
) -> dict[str, Any]:
    """The hyperparameter entry of a new run: the YAML entry of ``algo`` for ``env_id``
    updated by ``hyperparams``, ``env_kwargs`` (key by key) and ``n_timesteps``, checked
    (a bad entry is a ValueError before any folder is made)."""
    entry = load_hyperparams(algo.lower(), env_id, conf_file)
    entry.update(hyperparams or {})
    entry["env_kwargs"] = {**(entry.get("env_kwargs") or {}), **(env_kwargs or {})}
    if n_timesteps is not None:
        entry["n_timesteps"] = int(n_timesteps)
    split_hyperparams(entry, algo=algo)  # keys of this algorithm only, values in range
    return entry


def read_config(run_dir: str | Path) -> dict[str, Any]:
    """The ``config.yml`` of ``run_dir``, checked: a YAML mapping with ``algo`` and
    ``env_id`` (names), ``seed`` (an integer), ``hyperparams`` (a mapping) and optional
    ``settings`` (a mapping). A missing file is FileNotFoundError, anything else wrong a
    ValueError naming the file and the entry."""
    path = Path(run_dir) / "config.yml"
    if not path.is_file():
        raise FileNotFoundError(f"no config.yml in {Path(run_dir)} (not a run folder)")
    try:
        config = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        raise ValueError(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from None
    if not isinstance(config, dict):
        raise ValueError(f"{path}: not a mapping of run settings")
    for key, kind, what in (
        ("algo", str, "a name"),
        ("env_id", str, "a name"),
        ("seed", int, "an integer"),
        ("hyperparams", dict, "a mapping"),
    ):
        if key not in config:
            raise ValueError(f"{path}: no {key!r} entry")
        if not isinstance(config[key], kind) or isinstance(config[key], bool):
            raise ValueError(f"{path}: {key!r} must be {what}, got {config[key]!r}")
    if not isinstance(config.get("settings") or {}, dict):
        raise ValueError(f"{path}: 'settings' must be a mapping")
    check_env_id(config["env_id"], path)
    if not 0 <= config["seed"] < 2**32:
        raise ValueError(f"{path}: 'seed' must lie in [0, 2**32), got {config['seed']}")
    config["settings"] = check_settings(config.get("settings") or {}, path)
    return config


#: The stored settings a run folder may hold: (kind, lowest, highest) of each number.
_SETTING_RANGES = {
    "eval_freq": (0, 10**10),
    "save_freq": (0, 10**10),
    "n_eval_episodes": (1, 10_000),
    "torch_threads": (1, None),
    "verbose": (0, 2),
}


def check_settings(settings: dict[str, Any], source: str | Path) -> dict[str, Any]:
    """The stored settings of a ``config.yml`` (``source``), checked as the command line
    checks them: frequencies, episode count and verbosity integers in range, ``torch_threads``
    at least 1 (``swimenv-train --resume`` lowers more than this machine's cores to them:
    the run may come from a larger machine), ``progress_bar`` a boolean, ``vec_env`` a known
    choice, ``scheduler`` an address string or None. ValueError naming the file and entry."""
    out = dict(settings)
    for key, (lo, hi) in _SETTING_RANGES.items():
        if key not in out:
            continue
        value = out[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < lo or (
                hi is not None and value > hi):  # fmt: skip
            where = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
            raise ValueError(f"{source}: setting {key!r} must be an integer in {where}, "
                             f"got {value!r}")  # fmt: skip
    if "progress_bar" in out and not isinstance(out["progress_bar"], bool):
        raise ValueError(f"{source}: setting 'progress_bar' must be true or false")
    if "vec_env" in out and out["vec_env"] not in VEC_ENVS:
        raise ValueError(f"{source}: setting 'vec_env' must be one of {VEC_ENVS}, "
                         f"got {out['vec_env']!r}")  # fmt: skip
    if out.get("scheduler") is not None and not isinstance(out["scheduler"], str):
        raise ValueError(f"{source}: setting 'scheduler' must be an address or null")
    return out


def resume_run(run_dir: str | Path, n_timesteps: int | None = None) -> RunFolder:
    """The run folder ``run_dir`` as its ``config.yml`` describes it (``n_timesteps``, if
    given, replaces the budget in memory; the file keeps the original). A folder holding a
    symbolic link, or whose config names an env id not the project's, is a ValueError."""
    run_dir = Path(run_dir)
    if run_dir.is_dir():
        refuse_symlinks(run_dir)
    config = read_config(run_dir)
    entry = config["hyperparams"]
    if n_timesteps is not None:
        entry["n_timesteps"] = int(n_timesteps)
    return RunFolder(run_dir, config["algo"], config["env_id"], config["seed"], entry, config, True)


def update_settings(run: RunFolder, settings: dict[str, Any]) -> None:
    """Store ``settings`` in the run's ``config.yml`` (atomically), so that a later
    ``--resume`` reuses them; the rest of the file is kept."""
    run.config["settings"] = {**run.settings, **settings}
    text = yaml.safe_dump(run.config, sort_keys=False)
    atomic_write_text(check_inside(run.run_dir, run.run_dir / "config.yml"), text)


def checkpoints(run_dir: str | Path) -> list[tuple[Path, Path | None, int]]:
    """(model zip, VecNormalize pickle or None, timesteps) of every checkpoint of a run,
    newest first (whether its files are whole is for the loader to find out)."""
    folder = Path(run_dir) / "checkpoints"
    found = []
    for p in folder.glob("rl_model_*_steps.zip"):
        m = re.fullmatch(r"rl_model_(\d+)_steps\.zip", p.name)
        if m:
            steps = int(m.group(1))
            norm = folder / f"rl_model_vecnormalize_{steps}_steps.pkl"
            found.append((p, norm if norm.is_file() else None, steps))
    return sorted(found, key=lambda c: -c[2])


def latest_checkpoint(run_dir: str | Path) -> tuple[Path, Path | None, int] | None:
    """(model zip, VecNormalize pickle or None, timesteps) of a run's newest checkpoint."""
    found = checkpoints(run_dir)
    return found[0] if found else None


def save_model_files(model: Any, run_dir: Path, normalized: bool) -> tuple[Path, Path | None]:
    """Write ``model.zip`` (and ``vecnormalize.pkl`` when ``normalized``) atomically;
    returns their paths (the second None without normalisation)."""
    model_path = check_inside(run_dir, run_dir / "model.zip")
    with atomic_path(model_path) as tmp:
        model.save(tmp)
    norm_path = None
    if normalized:
        norm_path = check_inside(run_dir, run_dir / "vecnormalize.pkl")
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
    """Write ``train.json`` (atomically) and return it: the gait family, timesteps, wall
    time (summed over the sessions of a resumed run), this session's wall and CPU time, the
    checkpoint it resumed from, the torch threads and the CPU count."""
    path = check_inside(run.run_dir, run.run_dir / "train.json")
    previous = read_json(path) if path.is_file() else None  # None too when torn/foreign
    previous = previous if isinstance(previous, dict) else {}
    if not isinstance(previous.get("wall_time_s", 0.0), int | float):
        previous = {}
    summary = {
        "algo": run.algo,
        "env_id": run.env_id,
        # the gait family the policy plays (its action's width): the sinusoid unless named
        "gait": (run.entry.get("env_kwargs") or {}).get("gait", "sine"),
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
