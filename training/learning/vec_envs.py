"""The training envs of ``swimenv-train``: which SB3 VecEnv runs the swimmers, and a model
started from another run's policy.

* the surrogate runs as the native batched :class:`swimenv.sb3.SwimmerVecEnv` (no Python
  loop over envs);
* the BEM (``env_kwargs backend: bem``) runs one swimmer per process: SB3's
  ``SubprocVecEnv`` with the ``forkserver`` start method (``vec_env="subproc"``, the
  default: a forked child of a process that already ran numba's OpenMP pool would hang,
  see :func:`swimenv.envs.pitching_swimmer.forked_openmp_problem`), a ``DummyVecEnv`` in
  this process (``"dummy"``), or dask actors (``"dask"``, :class:`swimenv.dask_vec.DaskVecEnv`,
  on a ``LocalCluster`` or the scheduler at ``scheduler``) to go past one machine;
* any other env id goes through SB3's ``make_vec_env``.

The evaluation env of a BEM run (:func:`make_eval_env`) runs in this process, one swimmer
playing the evaluation episodes in turn: it is used between rollouts, while the training
processes wait, so it needs no processes of its own (and must not count against
:data:`BEM_PROCESSES_PER_CORE`).

:func:`init_model` builds the model of a fine-tuning run (``--init-from RUN_DIR``): the
policy weights and the VecNormalize statistics of RUN_DIR, on the new envs, with the new
run's algorithm hyperparameters (learning rate, rollout length, ...).
:func:`check_init_from` checks, before any folder or env is made, that RUN_DIR can start
this run: the same algorithm, normalisation on both or neither, the same ``net_arch``
(read from the model zip's JSON part, without unpickling anything).
"""

from __future__ import annotations

import functools
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import swimenv
from agents.learned import ALGOS as _ALGO_NAMES
from agents.learned import find_model, load_vec_normalize, warn_untrusted

__all__ = ["VEC_ENVS", "check_init_from", "init_model", "is_bem", "make_env", "make_eval_env"]

#: More BEM processes than this per core only queue (each runs one numba thread flat out),
#: and the surrogate's n_envs (64 in ppo.yml) as BEM processes would swamp the machine.
BEM_PROCESSES_PER_CORE = 2
#: How BEM swimmers are vectorised (``--vec-env``); "auto" is "subproc" for the BEM.
VEC_ENVS = ("auto", "subproc", "dummy", "dask")


def _single(env_id: str, max_episode_steps: int | None, env_kwargs: dict[str, Any]):
    """One Monitor-free gym env (a module-level function: picklable for forkserver)."""
    import gymnasium as gym

    return gym.make(env_id, max_episode_steps=max_episode_steps, **env_kwargs)


def make_env(
    env_id: str,
    n_envs: int,
    env_kwargs: dict[str, Any],
    seed: int | None = None,
    vec_env: str = "auto",
    scheduler: str | None = None,
):
    """SB3 VecEnv of ``n_envs`` swimmers (module docstring); ``env_kwargs`` may hold
    ``max_episode_steps`` (truncation, default the registered 200)."""
    if vec_env not in VEC_ENVS:
        raise ValueError(f"vec_env must be one of {VEC_ENVS}, got {vec_env!r}")
    kwargs = dict(env_kwargs)
    horizon = kwargs.pop("max_episode_steps", swimenv.MAX_EPISODE_STEPS)
    bem = is_bem(env_id, kwargs)
    if env_id == swimenv.ENV_ID and not bem:
        if vec_env not in ("auto",):
            raise ValueError(f"vec_env={vec_env!r} is for BEM swimmers; the surrogate is batched")
        from swimenv.sb3 import SwimmerVecEnv

        venv = SwimmerVecEnv(num_envs=n_envs, max_episode_steps=horizon, **kwargs)
        venv.seed(seed)
        return venv
    if bem and vec_env == "dask":
        from swimenv.dask_vec import DaskVecEnv

        venv = DaskVecEnv(n_envs, scheduler=scheduler, max_episode_steps=horizon, **kwargs)
        venv.seed(seed)
        return venv
    if bem:
        from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

        limit = BEM_PROCESSES_PER_CORE * (os.cpu_count() or 1)
        if vec_env != "dummy" and n_envs > limit:
            raise ValueError(
                f"n_envs={n_envs} BEM swimmers would be {n_envs} processes on "
                f"{os.cpu_count()} cores: use --conf-file training/hyperparams/ppo_bem.yml "
                "(n_envs 2), --hyperparams n_envs:N, or --vec-env dask for a cluster"
            )

        fns = [functools.partial(_single, env_id, horizon, kwargs) for _ in range(n_envs)]
        if vec_env == "dummy" or n_envs == 1:
            venv = DummyVecEnv(fns)
        else:
            venv = SubprocVecEnv(fns, start_method="forkserver")
        venv.seed(seed)
        return venv
    from stable_baselines3.common.env_util import make_vec_env

    return make_vec_env(env_id, n_envs=n_envs, seed=seed, env_kwargs=env_kwargs)


def is_bem(env_id: str, env_kwargs: dict[str, Any]) -> bool:
    """Whether ``env_id`` with ``env_kwargs`` is the swimmer on the BEM backend."""
    return env_id == swimenv.ENV_ID and env_kwargs.get("backend", "surrogate") == "bem"


def make_eval_env(
    env_id: str,
    n_eval_episodes: int,
    env_kwargs: dict[str, Any],
    seed: int | None = None,
    vec_env: str = "auto",
    scheduler: str | None = None,
):
    """The evaluation VecEnv of a training run: ``min(n_eval_episodes, 8)`` envs as
    :func:`make_env` makes them, except BEM swimmers off dask, which run as one swimmer in
    this process (a ``DummyVecEnv``) playing the episodes in turn: evaluation happens
    between rollouts, so processes of its own would only add to the process count."""
    n_eval = max(1, min(int(n_eval_episodes), 8))
    if is_bem(env_id, env_kwargs) and vec_env != "dask":
        return make_env(env_id, 1, env_kwargs, seed, vec_env="dummy")
    return make_env(env_id, n_eval, env_kwargs, seed, vec_env=vec_env, scheduler=scheduler)


#: SB3's network of each algorithm when ``policy_kwargs`` names no ``net_arch``.
_DEFAULT_NET_ARCH = {"ppo": [64, 64], "sac": [256, 256], "td3": [400, 300]}
#: The policy class's module in an SB3 zip's ``data`` JSON, per algorithm.
_POLICY_MODULES = {
    "stable_baselines3.common.policies": "ppo",
    "stable_baselines3.sac.policies": "sac",
    "stable_baselines3.td3.policies": "td3",
}


def _net_arch(algo: str, policy_kwargs: Any) -> dict[str, list[int]]:
    """``net_arch`` as SB3 builds it for ``algo``: a list is shared by the actor and the
    critic; absent is the algorithm's default."""
    arch = (policy_kwargs or {}).get("net_arch") if isinstance(policy_kwargs, dict) else None
    if arch is None:
        arch = _DEFAULT_NET_ARCH.get(algo, [64, 64])
    critic = "vf" if algo == "ppo" else "qf"
    if isinstance(arch, list | tuple):
        return {"pi": list(arch), critic: list(arch)}
    if isinstance(arch, dict):
        return {k: list(v) for k, v in arch.items()}
    return {"net_arch": arch}


def _zip_data(zip_path: Path) -> dict[str, Any]:
    """The JSON part (``data``) of an SB3 model zip, read without unpickling anything;
    ValueError naming the file when it is not such a zip."""
    try:
        with zipfile.ZipFile(zip_path) as archive:
            data = json.loads(archive.read("data"))
    except (zipfile.BadZipFile, KeyError, OSError, ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"--init-from {zip_path}: not an SB3 model zip ({exc})") from None
    if not isinstance(data, dict):
        raise ValueError(f"--init-from {zip_path}: not an SB3 model zip (no data mapping)")
    return data


def check_init_from(
    init_from: str | Path, algo: str, normalize: dict[str, Any] | None, policy_kwargs: Any
) -> tuple[Path, Path | None]:
    """(model zip, VecNormalize pickle or None) of run folder (or zip) ``init_from``, once
    it is known to fit the new run: a readable SB3 zip of the same algorithm as ``algo``,
    VecNormalize statistics if and only if this run normalises (``normalize`` not None),
    and the same network (``policy_kwargs``' ``net_arch`` against the zip's). Nothing is
    unpickled. Raises FileNotFoundError for a missing model and ValueError naming both
    sides for a mismatch."""
    try:
        zip_path, norm_path = find_model(init_from)
    except FileNotFoundError as exc:
        raise FileNotFoundError(f"--init-from {init_from}: {exc}") from None
    data = _zip_data(zip_path)
    module = (data.get("policy_class") or {}).get("__module__") if isinstance(
        data.get("policy_class"), dict) else None  # fmt: skip
    theirs = _POLICY_MODULES.get(module)
    if theirs is None:
        raise ValueError(f"--init-from {zip_path}: a policy of {module!r}, not one of the "
                         f"algorithms {sorted(set(_POLICY_MODULES.values()))}")  # fmt: skip
    if theirs != algo:
        raise ValueError(f"--init-from {init_from}: that run is {theirs}, this one {algo}: "
                         f"fine-tune it with --algo {theirs}")  # fmt: skip
    if (normalize is not None) != (norm_path is not None):
        that = "normalised (VecNormalize statistics)" if norm_path else "not normalised"
        this = "normalises" if normalize is not None else "does not normalise"
        raise ValueError(
            f"--init-from {init_from}: that run is {that}, this one {this}: the policy "
            "expects the observations it was trained on; train both with normalize, or neither"
        )
    stored = data.get("policy_kwargs")
    stored = stored if isinstance(stored, dict) and ":serialized:" not in stored else {}
    old, new = _net_arch(algo, stored), _net_arch(algo, policy_kwargs)
    if old != new:
        raise ValueError(f"--init-from {init_from}: that run's network is net_arch={old}, "
                         f"this one's net_arch={new}: give this run the same policy_kwargs "
                         "net_arch (the weights carry the network)")  # fmt: skip
    return zip_path, norm_path


#: Hyperparameters that shape the network: taken from the initial run, never the new one.
_ARCHITECTURE = ("policy", "policy_kwargs")


def init_model(
    cls: Any,
    init_from: str | Path,
    venv: Any,
    normalize: dict[str, Any] | None,
    algo_kwargs: dict[str, Any],
    tensorboard_log: str,
    seed: int,
    verbose: int,
    trust: bool,
) -> tuple[Any, Any]:
    """(model, training env) starting from the policy of run folder ``init_from``.

    The policy and value weights come from its final (or best) model zip, the observation
    and reward statistics from its VecNormalize pickle (restricted unpickler), now wrapping
    ``venv`` and still updating; the algorithm keywords of the new run (``algo_kwargs``
    without the architecture) replace the stored ones. The pickles warn unless ``trust``.
    ``init_from`` is checked first (:func:`check_init_from`: algorithm, normalisation,
    network); a zip that then fails to load is a ValueError naming it.
    """
    algo = next((k for k, v in _ALGO_NAMES.items() if v == cls.__name__), cls.__name__.lower())
    zip_path, norm_path = check_init_from(
        init_from, algo, normalize, algo_kwargs.get("policy_kwargs")
    )
    if not trust:
        warn_untrusted(Path(init_from), stacklevel=4)
    env = venv
    if normalize is not None:
        env = load_vec_normalize(norm_path, venv)
        env.training = True
    changes = {k: v for k, v in algo_kwargs.items() if k not in _ARCHITECTURE}
    try:
        model = cls.load(
            zip_path, env=env, device="cpu", tensorboard_log=tensorboard_log, verbose=verbose,
            seed=seed, **changes,
        )  # fmt: skip
    except Exception as exc:  # a torn or foreign zip, or spaces that differ: say which file
        raise ValueError(
            f"--init-from {zip_path}: cannot start this run from it "
            f"({type(exc).__name__}: {' '.join(str(exc).split())})"
        ) from exc
    model.num_timesteps = 0  # this run's count (the zip holds its run's), as checkpoint 0 says
    return model, env
