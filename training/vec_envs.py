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

:func:`init_model` builds the model of a fine-tuning run (``--init-from RUN_DIR``): the
policy weights and the VecNormalize statistics of RUN_DIR, on the new envs, with the new
run's algorithm hyperparameters (learning rate, rollout length, ...).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import swimenv

__all__ = ["VEC_ENVS", "init_model", "make_env"]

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
    bem = env_id == swimenv.ENV_ID and kwargs.get("backend", "surrogate") == "bem"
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
    """
    from agents.learned import find_model, load_vec_normalize, warn_untrusted

    zip_path, norm_path = find_model(init_from)
    if not trust:
        warn_untrusted(Path(init_from), stacklevel=4)
    env = venv
    if normalize is not None:
        if norm_path is None:
            raise ValueError(
                f"--init-from {init_from}: the run has no VecNormalize statistics, but this "
                "run normalizes; train both with normalize, or neither"
            )
        env = load_vec_normalize(norm_path, venv)
        env.training = True
    changes = {k: v for k, v in algo_kwargs.items() if k not in _ARCHITECTURE}
    model = cls.load(
        zip_path, env=env, device="cpu", tensorboard_log=tensorboard_log, verbose=verbose,
        seed=seed, **changes,
    )  # fmt: skip
    return model, env
