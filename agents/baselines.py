"""Baseline agents with Stable-Baselines3's ``predict(obs)`` interface.

Evaluation code treats learned policies and these baselines alike:
``action, state = agent.predict(obs, deterministic=True)``.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from solver.laws.cruise import Gait, optimal_gait
from swimenv.envs.task import SwimmerConfig, SwimmerTask

__all__ = ["FixedGaitAgent", "RandomAgent", "ScalingOptimalAgent", "gait_to_action"]


def gait_to_action(config: SwimmerConfig, frequency: float, amplitude: float) -> np.ndarray:
    """The normalised action in [-1, 1]^width that selects the sinusoid (f [Hz], A*) in
    ``config`` (with a ``gait`` family, its shape components select the family's sinusoid)."""
    (f_lo, f_hi), (a_lo, a_hi) = config.frequency_range, config.amplitude_range
    nf = 2.0 * (frequency - f_lo) / (f_hi - f_lo) - 1.0 if f_hi > f_lo else 0.0
    na = 2.0 * (amplitude - a_lo) / (a_hi - a_lo) - 1.0 if a_hi > a_lo else 0.0
    fam = config.family
    shape = fam.to_action([f_lo, a_lo, *fam.sine_shape], (f_lo, f_hi), (a_lo, a_hi))[2:]
    return np.clip(np.array([nf, na, *shape], dtype=np.float32), -1.0, 1.0)


def _config_of(env_or_config: Any) -> SwimmerConfig:
    if isinstance(env_or_config, SwimmerConfig):
        return env_or_config
    unwrapped = getattr(env_or_config, "unwrapped", env_or_config)
    config = getattr(unwrapped, "config", None)
    if not isinstance(config, SwimmerConfig):
        raise ValueError("expected a swimenv env (or its SwimmerConfig)")
    return config


class _Agent:
    """Shared plumbing: batched and single observations, SB3's (action, state) return."""

    def __init__(self, env_or_config: Any) -> None:
        self.config = _config_of(env_or_config)

    def _act(self, obs: np.ndarray) -> np.ndarray:  # (N_OBS,) -> (2,)
        raise NotImplementedError

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Action(s) for one observation (N_OBS,) or a batch (n, N_OBS); state is unused."""
        obs = np.asarray(observation, dtype=np.float64)
        if obs.ndim == 1:
            return self._act(obs), None
        return np.stack([self._act(row) for row in obs]), None


class ScalingOptimalAgent(_Agent):
    """Physics baseline: the least-power cruise gait of the scaling laws for the target.

    Reads the target speed from the observation (decoded by the env task's
    :meth:`~swimenv.envs.task.SwimmerTask.decode_observation`) and plays
    :func:`solver.laws.cruise.optimal_gait` for it (same aspect ratio, Lighthill number,
    coefficient set and action bounds as the env); gaits are cached per target.
    """

    def __init__(self, env_or_config: Any) -> None:
        super().__init__(env_or_config)
        self.task = SwimmerTask(self.config)

    def gait(self, target_speed: float) -> Gait:
        """The scaling-law optimal gait for ``target_speed`` [m/s]."""
        cfg = self.config
        return _optimal(
            round(float(target_speed), 12),
            cfg.aspect_ratio,
            cfg.lighthill,
            cfg.chord,
            (cfg.frequency_range, cfg.amplitude_range),
            cfg.coeffs,
            cfg.density,
        )

    def _act(self, obs: np.ndarray) -> np.ndarray:
        target = float(self.task.decode_observation(obs)["target_speed"])
        g = self.gait(target)
        return gait_to_action(self.config, g.frequency, g.amplitude)


@lru_cache(maxsize=4096)
def _optimal(target, aspect_ratio, lighthill, chord, bounds, coeffs, density) -> Gait:
    return optimal_gait(target, aspect_ratio, lighthill, chord, bounds, coeffs, density)


class FixedGaitAgent(_Agent):
    """Always the same gait (f [Hz], A*), whatever the observation."""

    def __init__(self, env_or_config: Any, frequency: float, amplitude: float) -> None:
        super().__init__(env_or_config)
        (f_lo, f_hi), (a_lo, a_hi) = self.config.frequency_range, self.config.amplitude_range
        if not (f_lo <= frequency <= f_hi and a_lo <= amplitude <= a_hi):
            raise ValueError(
                f"gait ({frequency}, {amplitude}) outside the env's bounds "
                f"{self.config.frequency_range} x {self.config.amplitude_range}"
            )
        self.frequency, self.amplitude = float(frequency), float(amplitude)
        self._action = gait_to_action(self.config, frequency, amplitude)

    def _act(self, obs: np.ndarray) -> np.ndarray:
        return self._action.copy()


class RandomAgent(_Agent):
    """Uniformly random gaits in the action box, reproducible from the env's seed.

    The generator restarts whenever the env it follows is reset with a seed, from the pair
    (``seed``, the env's seed): three episodes after ``env.reset(seed=1)`` play the same
    actions and give the same return, and ``seed`` picks another stream for the same env
    seed. It follows the env it was made with (when given an env, not a config) and any env
    handed to :meth:`on_reset`, which the project's episode runner calls after each reset.
    An env reset without a seed continues the stream (a new episode, new actions).
    """

    def __init__(self, env_or_config: Any, seed: int | None = None) -> None:
        super().__init__(env_or_config)
        if seed is not None and (isinstance(seed, bool) or int(seed) != seed or seed < 0):
            raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
        self.seed = None if seed is None else int(seed)
        self.rng = np.random.default_rng(seed)
        self._env: Any = None
        self._generator: Any = None
        if not isinstance(env_or_config, SwimmerConfig):
            self.on_reset(env_or_config)

    def on_reset(self, env: Any) -> None:
        """Follow ``env``: from now on a seeded reset of it restarts this agent's stream."""
        self._env = getattr(env, "unwrapped", env)
        self._sync()

    def _sync(self) -> None:
        # A seeded reset gives the env a new Generator object (gymnasium.Env.reset): that is
        # the moment to restart, from the env's seed; reading the private attribute avoids
        # the property's side effect of seeding an env that was never reset.
        generator = getattr(self._env, "_np_random", None)
        if generator is None or generator is self._generator:
            return
        self._generator = generator
        env_seed = getattr(self._env, "_np_random_seed", None)
        if isinstance(env_seed, int) and env_seed >= 0:
            self.rng = np.random.default_rng([self.seed or 0, env_seed])

    def _act(self, obs: np.ndarray) -> np.ndarray:
        self._sync()
        return self.rng.uniform(-1.0, 1.0, 2).astype(np.float32)
