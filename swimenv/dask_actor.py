"""The dask actor of :class:`swimenv.dask_vec.DaskVecEnv`: one swimmer env on a worker.

Its class is made inside a function so that dask pickles it by value (see
:func:`_sub_env_class`): a worker then imports neither Stable-Baselines3 nor torch.
"""

from __future__ import annotations

import pickle
from typing import Any

import numpy as np

import swimenv

__all__ = ["SubEnv"]


def _sub_env_class() -> type:
    """The actor class, made inside a function so that dask pickles it by value.

    By reference, every worker would import the module that defines it (once
    ``swimenv.dask_vec``, and with it Stable-Baselines3 and torch: ~2 s and ~240 MB per
    worker) for a class that needs neither. Its methods use modules only (numpy,
    pickle, or imported inside them) for the same reason: a function of a module would
    be pickled by reference.
    """

    class SubEnv:
        """One swimmer env on a dask worker; every call returns ``(ok, value)`` so that
        the client tells the env's own errors (``ok`` False) from a lost worker."""

        def __init__(
            self, env_kwargs: dict[str, Any], max_episode_steps: int | None, warm_up: bool
        ) -> None:
            import dataclasses

            import gymnasium as gym

            # the spec's own limit replaced, so that None means no limit (as in SB3 adapters)
            spec = dataclasses.replace(
                gym.spec(swimenv.ENV_ID), max_episode_steps=max_episode_steps
            )
            if warm_up:  # a throwaway env's reset and cycle load every kernel (_start)
                env = gym.make(spec, **env_kwargs)
                env.reset(seed=0)
                env.step(np.zeros(env.action_space.shape, env.action_space.dtype))
                env.close()
            self.env = gym.make(spec, **env_kwargs)

        def _run(self, function, *args):
            try:
                return True, function(*args)
            except Exception as exc:  # handed to the client, which raises it
                import traceback

                text = traceback.format_exc()
                try:
                    pickle.dumps(exc)
                except Exception:
                    exc = RuntimeError(f"{type(exc).__name__}: {exc}")
                return False, (exc, text)

        def describe(self):
            import numba

            env = self.env
            return (
                True,
                dict(
                    observation_space=env.observation_space,
                    action_space=env.action_space,
                    failure_reward=-float(env.unwrapped.config.speed_weight),  # as the env's
                    numba_threads=numba.config.NUMBA_NUM_THREADS,
                    shape_names=env.unwrapped.config.family.param_names[2:],
                ),
            )

        def reset(self, seed: int | None, options: dict | None):
            return self._run(lambda: self.env.reset(seed=seed, options=options))

        def step(self, action: np.ndarray):
            def run():
                obs, reward, terminated, truncated, info = self.env.step(action)
                done = bool(terminated or truncated)
                reset_info = None
                if done:  # SB3's same-step autoreset
                    info["terminal_observation"] = obs
                    info["TimeLimit.truncated"] = bool(truncated and not terminated)
                    obs, reset_info = self.env.reset()
                return obs, float(reward), done, info, reset_info

            return self._run(run)

        def get_attr(self, name: str):
            return self._run(self.env.get_wrapper_attr, name)

        def set_attr(self, name: str, value: Any):
            return self._run(self.env.set_wrapper_attr, name, value)

        def env_method(self, name: str, args: tuple, kwargs: dict):
            return self._run(lambda: self.env.get_wrapper_attr(name)(*args, **kwargs))

        def wrapper_names(self):
            def run():
                import gymnasium as gym

                names, env = set(), self.env
                while isinstance(env, gym.Wrapper):
                    names.update((c.__module__, c.__qualname__) for c in type(env).__mro__)
                    env = env.env
                return names

            return self._run(run)

        def close(self):
            return self._run(self.env.close)

    # pickle tries a class by reference first and imports the module named here to
    # look for it (distributed does, for the type of every task result): naming the
    # package, which the sub-env imports anyway, keeps this module off the workers
    SubEnv.__module__ = "swimenv"
    return SubEnv


#: The actor class (made once, pickled by value with every actor's creation).
SubEnv = _sub_env_class()
