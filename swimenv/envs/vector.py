"""Native vector twin of :class:`~swimenv.envs.pitching_swimmer.PitchingSwimmerEnv`.

All ``num_envs`` swimmers are one numpy batch handed to the backend's compiled kernel:
there is no Python loop over envs. Autoreset follows Gymnasium's modes: NEXT_STEP
(default; the step after an episode ends resets that sub-env, its action ignored, reward
0) or SAME_STEP (the sub-env is reset
inside the step that ends it; the last observation and info go to ``info["final_obs"]`` and
``info["final_info"]``), which is what Stable-Baselines3 expects.

Each step is one compiled kernel call for the whole batch (action -> gait -> cycle ->
observation, reward, info), for every gait family (the sinusoid's kernel, or
:mod:`swimenv.envs.family_kernels` for the others); from ``PARALLEL_MIN_BATCH`` sub-envs on,
the serial or the multi-threaded kernel, whichever is measured faster (``kernels.KernelChooser``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.error import ResetNeeded
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from swimenv.envs import kernels
from swimenv.envs.config import make_config
from swimenv.envs.pitching_swimmer import action_space, make_backend, observation_space
from swimenv.envs.task import FAILURE_KEY, INFO_KEYS, SwimmerTask, as_actions

__all__ = ["PitchingSwimmerVectorEnv"]


class PitchingSwimmerVectorEnv(VectorEnv):
    """``num_envs`` independent pitching swimmers stepped as one batch.

    Accepts every keyword of :class:`PitchingSwimmerEnv` (surrogate backend only) plus
    ``num_envs``, ``max_episode_steps`` (truncation, 200 when made by ``gym.make_vec``) and
    ``autoreset_mode`` (``AutoresetMode`` or its string value, default NEXT_STEP).
    ``info`` holds one array per quantity, with Gymnasium's ``_name`` masks: the single
    env's keys on every step and at reset, ``info["failure"]`` an object array (None for
    the sub-envs that did not fail, else the reason).
    """

    metadata = {
        "render_modes": [],
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        max_episode_steps: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **kwargs: Any,
    ) -> None:
        if not (isinstance(num_envs, int | np.integer) and num_envs >= 1):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if max_episode_steps is not None and not (
            isinstance(max_episode_steps, int | np.integer) and max_episode_steps >= 1
        ):
            raise ValueError(
                f"max_episode_steps must be a positive integer, got {max_episode_steps!r}"
            )
        if kwargs.get("render_mode") is not None:
            raise ValueError("the native vector env does not render; use gym.make for frames")
        kwargs.pop("render_mode", None)
        try:
            mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise ValueError(
                f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {autoreset_mode!r}"
            ) from None
        if mode not in (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP):
            raise ValueError(f"autoreset_mode must be NEXT_STEP or SAME_STEP, got {mode}")
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        self.config = make_config(kwargs)
        if self.config.backend != "surrogate":
            raise ValueError(
                f"the native vector env batches the surrogate only (backend={self.config.backend!r}"
                "): use gym.make_vec(..., vectorization_mode='async') for BEM swimmers (one "
                "process per env, the fast one on several cores), or vectorization_mode='sync' "
                "to step them one after the other in this process"
            )
        self.num_envs = int(num_envs)
        self.max_episode_steps = max_episode_steps
        self.task = SwimmerTask(self.config)
        self.backend = make_backend(self.config, self.num_envs)
        self.single_action_space = action_space(self.config.family.width)
        self.single_observation_space = observation_space(self.task)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.render_mode = None
        self._target = np.zeros(self.num_envs)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._switches = np.zeros((self.num_envs, self.config.target_changes), dtype=np.int64)
        self._needs_reset = np.zeros(self.num_envs, dtype=bool)
        self._ready = False  # set by reset: step before reset is a ResetNeeded
        self._rngs: list[np.random.Generator] | None = None  # per-sub-env (list seeds)
        self._obs = self.task.obs_buffer(self.num_envs)
        self._all = np.ones(self.num_envs, dtype=bool)
        self._no_failure = np.full(self.num_envs, None, dtype=object)
        compiled = self.backend.compiled_cycle()
        self._kernel = kernels.KernelChooser(self.num_envs, self.config.family.name)
        self._kernel_model = kernels.model_args(self.task, compiled, self._target)

    def _start(self, mask: np.ndarray) -> None:
        n = int(mask.sum())
        if self._rngs is None:
            target, speed = self.task.sample_start(self.np_random, n)
            self._target[mask] = target
            self._switches[mask] = self.task.sample_switches(self.np_random, n)
        else:  # sub-env i draws from its own generator, as a single env seeded alike
            target, speed = np.empty(n), np.empty(n)
            for j, i in enumerate(np.nonzero(mask)[0]):
                (target[j],), (speed[j],) = self.task.sample_start(self._rngs[i], 1)
                self._switches[i] = self.task.sample_switches(self._rngs[i], 1)[0]
            self._target[mask] = target
        full = np.zeros(self.num_envs)
        full[mask] = speed
        self.backend.reset(full, mask)
        self._steps[mask] = 0
        zeros = np.zeros(n)
        self._obs[mask] = self.task.observation(
            speed, target, zeros, zeros, self.task.gait_buffer(n)
        )

    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Reset every sub-env. An int ``seed`` seeds the one batch generator; a list of
        ``num_envs`` seeds gives sub-env i its own generator seeded with ``seed[i]``, so it
        draws the episodes of a single env reset with that seed (Stable-Baselines3 seeds
        sub-env i with seed + i); None continues the current generator(s)."""
        if isinstance(seed, list | tuple):
            if len(seed) != self.num_envs or not all(
                isinstance(s, int | np.integer) and not isinstance(s, bool) and s >= 0 for s in seed
            ):
                raise ValueError(
                    f"seed must be an int or a list of {self.num_envs} non-negative ints, "
                    f"got {seed!r}"
                )
            self._rngs = [seeding.np_random(int(s))[0] for s in seed]
            seed = int(seed[0])
        elif seed is not None:
            self._rngs = None  # one generator drives the whole batch
        super().reset(seed=seed)
        self._start(self._all)
        self._ready = True
        self._needs_reset[:] = False
        values = self.task.reset_info(self.backend.speed, self._target)
        info: dict[str, np.ndarray] = {key: values[:, j] for j, key in enumerate(INFO_KEYS)}
        info.update(self.task.shape_info(None, self.num_envs))  # the family's shape: NaN
        info[FAILURE_KEY] = self._no_failure.copy()
        for key in (*self.task.info_keys, FAILURE_KEY):
            info["_" + key] = self._all
        return self._obs.copy(), info

    def step(self, actions: np.ndarray):
        """Advance every sub-env by one pitching cycle (NEXT_STEP autoreset).

        ``actions``: real numbers of shape (num_envs, width) (ValueError otherwise, and for
        NaN/inf); :class:`gymnasium.error.ResetNeeded` before the first reset.
        """
        if not self._ready:
            raise ResetNeeded("call reset() before step()")
        n = self.num_envs
        actions = as_actions(actions, (n, *self.single_action_space.shape))
        obs = self.task.obs_buffer(n)
        values = self.task.info_buffer(n)
        bad = self._kernel(actions.reshape(-1), *self._kernel_model, obs, values)
        if bad < 0:
            raise ValueError(f"action must be finite, got {actions!r}")
        reward = values[:, -1].copy()
        info: dict[str, np.ndarray] = {key: values[:, j] for j, key in enumerate(INFO_KEYS)}
        shape = self.task.shape_info(actions)  # the single env's shape entries
        info.update(shape)
        terminated = np.zeros(n, dtype=bool)
        if bad:
            outcome = self.backend.outcome()
            failed = np.array([f is not None for f in outcome.failure])
            terminated |= failed
            reward[failed] = -self.config.speed_weight
            obs[failed] = np.nan_to_num(obs[failed], nan=0.0, posinf=0.0, neginf=0.0)
            info[FAILURE_KEY] = np.array(outcome.failure, dtype=object)
            for column in shape.values():  # NaN where the cycle failed, as the single env
                column[failed] = np.nan
        else:
            info[FAILURE_KEY] = self._no_failure.copy()
        self._steps += 1
        if self._rngs is None:
            self.task.switch_targets(self.np_random, self._steps, self._switches, self._target, obs)
        else:
            due = (self._switches == self._steps[:, None]).any(axis=1)
            for i in np.nonzero(due)[0]:
                s = slice(i, i + 1)
                self.task.switch_targets(
                    self._rngs[i], self._steps[s], self._switches[s], self._target[s], obs[s]
                )
        if self.max_episode_steps is not None:
            truncated = self._steps >= self.max_episode_steps
        else:
            truncated = np.zeros(n, dtype=bool)
        valid = self._all
        if self.metadata["autoreset_mode"] is AutoresetMode.SAME_STEP:
            for key in (*self.task.info_keys, FAILURE_KEY):
                info["_" + key] = valid
            done = terminated | truncated
            if done.any():
                info["final_obs"] = obs.copy()
                info["_final_obs"] = done
                info["final_info"] = dict(info)
                info["_final_info"] = done
                self._start(done)
                obs[done] = self._obs[done]
            self._obs = obs
            return obs.copy(), reward, terminated, truncated, info
        # NEXT_STEP: sub-envs that ended last step are reset now; their action was ignored
        if self._needs_reset.any():
            mask = self._needs_reset
            self._start(mask)
            obs[mask] = self._obs[mask]
            reward[mask] = 0.0
            terminated[mask] = False
            truncated[mask] = False
            valid = ~mask
        self._needs_reset = terminated | truncated
        self._obs = obs
        for key in (*self.task.info_keys, FAILURE_KEY):
            info["_" + key] = valid
        return obs.copy(), reward, terminated, truncated, info

    def close_extras(self, **kwargs: Any) -> None:
        """Nothing to release: the batch owns no processes or windows."""
