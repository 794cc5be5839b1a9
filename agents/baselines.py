"""Baseline agents with Stable-Baselines3's ``predict(obs)`` interface.

Evaluation code treats learned policies and these baselines alike:
``action, state = agent.predict(obs, deterministic=True)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache
from typing import Any

import numpy as np

from solver import validate
from solver.laws.cruise import Gait, optimal_gait
from swimenv.envs.task import SwimmerConfig, SwimmerTask

__all__ = ["FixedGaitAgent", "RandomAgent", "ScalingOptimalAgent", "gait_to_action"]


def gait_to_action(
    config: SwimmerConfig,
    frequency: float,
    amplitude: float,
    shape: Sequence[float] | None = None,
) -> np.ndarray:
    """The normalised action in [-1, 1]^width that selects the gait (f [Hz], A*, *shape)
    in ``config``.

    ``shape`` (the family's shape parameters, :attr:`~solver.gait.GaitFamily.param_names`
    after f and A*) defaults to the family's sinusoid (:attr:`~solver.gait.GaitFamily.sine_shape`),
    so that a sinusoid baseline plays the same stroke in every family. f and A* outside
    the box are clipped onto it; a shape outside the env's shape box (``shape_range``) is a
    ValueError naming the box, also when it is the default and the box excludes the sinusoid.
    """
    (f_lo, f_hi), (a_lo, a_hi) = config.frequency_range, config.amplitude_range
    nf = 2.0 * (frequency - f_lo) / (f_hi - f_lo) - 1.0 if f_hi > f_lo else 0.0
    na = 2.0 * (amplitude - a_lo) / (a_hi - a_lo) - 1.0 if a_hi > a_lo else 0.0
    fam = config.family
    try:
        values = fam.sine_shape if shape is None else tuple(shape)
    except TypeError:
        raise ValueError(f"shape must be a sequence {fam.param_names[2:]}, got {shape!r}") from None
    if len(values) != len(fam.shape):
        raise ValueError(
            f"the {fam.name} gait takes shape parameters {fam.param_names[2:]}, got {values!r}"
        )
    low, high = fam.box((f_lo, f_hi), (a_lo, a_hi))
    for name, v, lo, hi in zip(fam.param_names[2:], values, low[2:], high[2:], strict=True):
        if not (validate.is_real(v) and lo <= v <= hi):
            raise ValueError(
                f"{name} = {v!r} is outside this env's {fam.name} shape box [{lo:g}, {hi:g}]"
                + (" (the box excludes the sinusoid; pass shape)" if shape is None else "")
            )
    norm = fam.to_action([f_lo, a_lo, *values], (f_lo, f_hi), (a_lo, a_hi))[2:]
    return np.clip(np.array([nf, na, *norm], dtype=np.float32), -1.0, 1.0)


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

    def _act(self, obs: np.ndarray) -> np.ndarray:  # (n_obs,) -> (width,)
        raise NotImplementedError

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """Action(s) for one observation (n_obs,) or a batch (n, n_obs); state is unused."""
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
    """Always the same gait (f [Hz], A*, *shape), whatever the observation.

    ``shape``: the env's gait family's shape parameters (none for the sinusoid; default
    the family's sinusoid); ValueError outside the env's box.
    """

    def __init__(
        self,
        env_or_config: Any,
        frequency: float,
        amplitude: float,
        shape: Sequence[float] | None = None,
    ) -> None:
        super().__init__(env_or_config)
        (f_lo, f_hi), (a_lo, a_hi) = self.config.frequency_range, self.config.amplitude_range
        if not (f_lo <= frequency <= f_hi and a_lo <= amplitude <= a_hi):
            raise ValueError(
                f"gait ({frequency}, {amplitude}) outside the env's bounds "
                f"{self.config.frequency_range} x {self.config.amplitude_range}"
            )
        self.frequency, self.amplitude = float(frequency), float(amplitude)
        self._action = gait_to_action(self.config, frequency, amplitude, shape)
        family = self.config.family
        params = family.to_params(
            self._action, *(self.config.frequency_range, self.config.amplitude_range)
        )
        #: The shape parameters played (after float32 rounding of the action).
        self.shape = tuple(params[2:].tolist())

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
        self._sync()  # one draw per component: the sine family's stream as before
        return self.rng.uniform(-1.0, 1.0, self.config.family.width).astype(np.float32)
