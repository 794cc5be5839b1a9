"""Stable-Baselines3 ``VecEnv`` over the native batched swimmer (no Python loop over envs).

SB3 resets a finished sub-env inside the step that ends it and passes its last observation
as ``infos[i]["terminal_observation"]``; the native vector env in SAME_STEP autoreset mode
does exactly that, so this adapter only reshapes the info dict of arrays into SB3's list of
dicts.

    from swimenv.sb3 import SwimmerVecEnv
    venv = SwimmerVecEnv(num_envs=8, aspect_ratio=2.0, lighthill=0.1)
    model = PPO("MlpPolicy", venv)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvIndices

from swimenv import MAX_EPISODE_STEPS
from swimenv.envs.task import FAILURE_KEY, as_actions
from swimenv.envs.vector import PitchingSwimmerVectorEnv

__all__ = ["SwimmerVecEnv"]


class SwimmerVecEnv(VecEnv):
    """SB3 vectorised env of ``num_envs`` pitching swimmers (surrogate backend).

    Keywords are those of ``swimenv/PitchingSwimmer-v0``; ``max_episode_steps`` truncates
    episodes (reported with ``infos[i]["TimeLimit.truncated"]``). ``infos[i]`` carries the
    physical quantities of the step (the env's info keys) as floats, and ``failure``
    (None, or why the sub-env's episode terminated), as the single env's info does.
    """

    def __init__(
        self, num_envs: int = 8, max_episode_steps: int | None = MAX_EPISODE_STEPS, **kwargs: Any
    ) -> None:
        self.venv = PitchingSwimmerVectorEnv(
            num_envs=num_envs,
            max_episode_steps=max_episode_steps,
            autoreset_mode=AutoresetMode.SAME_STEP,
            **kwargs,
        )
        super().__init__(
            num_envs, self.venv.single_observation_space, self.venv.single_action_space
        )
        self._actions: np.ndarray | None = None

    def reset(self) -> np.ndarray:
        """Reset every sub-env; after :meth:`seed` (seed s) sub-env i is seeded with s + i,
        as in SB3's own VecEnvs: its episodes are those of a single env reset with s + i."""
        seeded = bool(self._seeds) and all(s is not None for s in self._seeds)
        obs, _ = self.venv.reset(seed=[int(s) for s in self._seeds] if seeded else None)
        self._reset_seeds()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Store the batch of actions (real numbers, shape (num_envs, width)) for :meth:`step_wait`.

        ValueError for another shape or non-real values; the step raises
        :class:`gymnasium.error.ResetNeeded` before the first :meth:`reset`.
        """
        self._actions = as_actions(actions, (self.num_envs, *self.action_space.shape))

    def step_wait(self):
        """One cycle for every sub-env; finished ones are reset in the same step."""
        obs, reward, terminated, truncated, info = self.venv.step(self._actions)
        dones = terminated | truncated
        keys = self.venv.task.info_keys  # INFO_KEYS, then the gait family's shape
        columns = np.column_stack([info[key] for key in keys]).tolist()
        infos: list[dict[str, Any]] = [
            {**dict(zip(keys, row, strict=True)), FAILURE_KEY: failure}
            for row, failure in zip(columns, info[FAILURE_KEY], strict=True)
        ]
        for i in np.nonzero(dones)[0]:
            infos[i]["terminal_observation"] = info["final_obs"][i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, reward.astype(np.float32), dones, infos

    def close(self) -> None:
        """Close the native vector env."""
        self.venv.close()

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Attribute of the shared task config (identical for every sub-env)."""
        value = getattr(self.venv.config, attr_name, None)
        if value is None:
            value = getattr(self.venv, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sub-envs share one configuration: attributes cannot be set per env."""
        raise AttributeError(f"SwimmerVecEnv: cannot set {attr_name!r}; build a new env instead")

    def env_method(self, method_name: str, *args, indices: VecEnvIndices = None, **kwargs):
        """Call a method of the native vector env once per requested index."""
        method = getattr(self.venv, method_name)
        return [method(*args, **kwargs) for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """No gymnasium wrappers are applied to the batched env."""
        return [False for _ in self._get_indices(indices)]

    def _get_indices(self, indices: VecEnvIndices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
