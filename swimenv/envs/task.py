"""The swimming task shared by the single and the vector env: configuration and batched maths.

:class:`SwimmerConfig` validates every constructor keyword once; :class:`SwimmerTask`
turns actions into gaits, cycle results into observations, rewards and info, and holds the
scaling-law cruise tables used for the per-step predictions. Everything is numpy-batched
over a leading env axis, so the single env is the batch of one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numba as nb
import numpy as np

from solver.cruise import cruise_reduced_frequency, speed_range
from solver.scaling import ScalingCoefficients, get_coefficients, power_coefficient
from solver.surrogate import CycleBatch

__all__ = ["INFO_KEYS", "OBS_NAMES", "SwimmerConfig", "SwimmerTask"]

#: Names of the observation components, in order.
OBS_NAMES = ("speed", "target_speed", "power", "thrust", "frequency", "amplitude")
#: Keys of the per-step ``info`` (SI units), in the column order of the info array.
INFO_KEYS = (
    "speed",
    "speed_end",
    "speed_min",
    "speed_max",
    "target_speed",
    "power",
    "thrust",
    "drag",
    "efficiency",
    "frequency",
    "amplitude",
    "k",
    "St",
    "C_T",
    "C_P",
    "predicted_speed",
    "predicted_power",
    "predicted_efficiency",
)

BACKENDS = ("surrogate", "bem")
#: Fraction of the reachable cruise-speed interval used for default targets: away from
#: both ends so that every target has a family of gaits to choose from.
DEFAULT_TARGET_FRACTION = (0.15, 0.75)
#: Number of amplitudes in the cruise prediction tables. St and C_P at cruise vary slowly
#: with A* (k ~ 1/A* does not), so linear interpolation of St(A*), C_P(A*) on 257 nodes
#: over 0.2-0.6 is good to 5e-7 (1.4e-5 if k were tabulated).
N_CRUISE_TABLE = 257


def _positive(name: str, value: Any, lo: float = 0.0, hi: float = math.inf, closed: bool = False):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    ok = (lo <= v <= hi) if closed else (lo < v <= hi)
    if not (math.isfinite(v) and ok):
        bracket = "[" if closed else "("
        raise ValueError(f"{name} must lie in {bracket}{lo}, {hi}], got {value!r}")
    return v


def _interval(name: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a pair (low, high), got {value!r}") from None
    if not (math.isfinite(a) and math.isfinite(b) and lo < a <= b <= hi):
        raise ValueError(f"{name} must satisfy {lo} < low <= high <= {hi}, got {value!r}")
    return a, b


@dataclass(frozen=True)
class SwimmerConfig:
    """Validated keywords of ``swimenv/PitchingSwimmer-v0`` (see the env docstring)."""

    backend: str = "surrogate"
    aspect_ratio: float = 2.0
    lighthill: float = 0.1
    mass_ratio: float = 1.0
    chord: float = 0.1
    density: float = 1000.0
    coefficients: str | ScalingCoefficients = "numerical"
    frequency_range: tuple[float, float] = (0.5, 2.5)
    amplitude_range: tuple[float, float] = (0.2, 0.6)
    target_speed: float | None = None
    target_speed_range: tuple[float, float] | None = None
    initial_speed: float | None = None
    initial_speed_ratio: tuple[float, float] = (0.5, 1.5)
    speed_weight: float = 10.0
    power_weight: float = 0.1
    n_substeps: int = 4
    target_changes: int = 0
    target_horizon: int = 200
    resolution: Any = "coarse"
    steps_per_cycle: int = 30
    bem_threads: int = 1
    coeffs: ScalingCoefficients = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {self.backend!r}")
        fix = object.__setattr__
        fix(self, "aspect_ratio", _positive("aspect_ratio", self.aspect_ratio, 1.0, 1000.0, True))
        fix(self, "lighthill", _positive("lighthill", self.lighthill, 0.0, 2.0))
        fix(self, "mass_ratio", _positive("mass_ratio", self.mass_ratio, 0.0, 1e4))
        fix(self, "chord", _positive("chord", self.chord, 0.0, 100.0))
        fix(self, "density", _positive("density", self.density, 0.0, 1e5))
        try:
            coeffs = get_coefficients(self.coefficients)
        except ValueError as exc:
            raise ValueError(f"coefficients: {exc}") from None
        fix(self, "coeffs", coeffs)
        fix(self, "frequency_range", _interval("frequency_range", self.frequency_range, 0.0, 1e3))
        fix(self, "amplitude_range", _interval("amplitude_range", self.amplitude_range, 0.0, 2.0))
        if self.target_speed is not None and self.target_speed_range is not None:
            raise ValueError("give target_speed or target_speed_range, not both")
        if self.target_speed is not None:
            fix(self, "target_speed", _positive("target_speed", self.target_speed, 0.0, 1e3))
        if self.target_speed_range is not None:
            fix(
                self,
                "target_speed_range",
                _interval("target_speed_range", self.target_speed_range, 0.0, 1e3),
            )
        if self.initial_speed is not None:
            fix(
                self,
                "initial_speed",
                _positive("initial_speed", self.initial_speed, 0.0, 1e3, True),
            )
        fix(
            self,
            "initial_speed_ratio",
            _interval("initial_speed_ratio", self.initial_speed_ratio, -1e-300, 10.0),
        )
        fix(self, "speed_weight", _positive("speed_weight", self.speed_weight, 0.0, 1e6, True))
        fix(self, "power_weight", _positive("power_weight", self.power_weight, 0.0, 1e6, True))
        if not (isinstance(self.n_substeps, int | np.integer) and 2 <= self.n_substeps <= 1024):
            raise ValueError(
                f"n_substeps must be an even integer in [2, 1024], got {self.n_substeps!r}"
            )
        if self.n_substeps % 2:
            raise ValueError(f"n_substeps must be even (Simpson means), got {self.n_substeps!r}")
        if not (isinstance(self.target_horizon, int | np.integer) and self.target_horizon >= 2):
            raise ValueError(
                f"target_horizon must be an integer >= 2 (cycles), got {self.target_horizon!r}"
            )
        if not (
            isinstance(self.target_changes, int | np.integer)
            and 0 <= self.target_changes < self.target_horizon
        ):
            raise ValueError(
                "target_changes must be an integer in [0, target_horizon), "
                f"got {self.target_changes!r}"
            )
        fix(self, "target_changes", int(self.target_changes))
        fix(self, "target_horizon", int(self.target_horizon))
        if self.backend == "bem":
            self._validate_bem()

    def _validate_bem(self) -> None:
        from solver.panel.geometry import resolve_resolution

        try:
            resolve_resolution(self.resolution)
        except ValueError as exc:
            raise ValueError(f"resolution: {exc}") from None
        if not (isinstance(self.steps_per_cycle, int | np.integer) and self.steps_per_cycle >= 8):
            raise ValueError(
                f"steps_per_cycle must be an integer >= 8 for the BEM, got {self.steps_per_cycle!r}"
            )
        bt = self.bem_threads
        if not (isinstance(bt, int | np.integer) and not isinstance(bt, bool) and bt >= 1):
            raise ValueError(f"bem_threads must be an integer >= 1, got {bt!r}")
        if self.initial_speed is not None and self.initial_speed <= 0:
            raise ValueError("initial_speed must be > 0 with backend='bem' (no start from rest)")
        if self.initial_speed is None and self.initial_speed_ratio[0] <= 0:
            raise ValueError("initial_speed_ratio must be > 0 with backend='bem'")


@lru_cache(maxsize=64)
def _cruise_tables(
    aspect_ratio: float, lighthill: float, coeffs: ScalingCoefficients, a_lo: float, a_hi: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A* grid, cruise St(A*) and cruise C_P(A*) over the action's amplitude range."""
    amps = np.linspace(a_lo, a_hi, N_CRUISE_TABLE) if a_hi > a_lo else np.array([a_lo, a_lo])
    ks = np.asarray(cruise_reduced_frequency(aspect_ratio, amps, lighthill, coeffs))
    cps = np.asarray(power_coefficient(ks, ks * amps, aspect_ratio, coeffs))
    return amps, ks * amps, cps


class SwimmerTask:
    """Batched maths of the task for a validated :class:`SwimmerConfig`."""

    def __init__(self, config: SwimmerConfig) -> None:
        self.config = cfg = config
        self.planform_area = cfg.aspect_ratio * cfg.chord**2
        bounds = (cfg.frequency_range, cfg.amplitude_range)
        try:
            self.amps, self.st_cruise, self.cp_cruise = _cruise_tables(
                cfg.aspect_ratio, cfg.lighthill, cfg.coeffs, *cfg.amplitude_range
            )
            self.reachable = speed_range(
                cfg.aspect_ratio, cfg.lighthill, cfg.chord, bounds, cfg.coeffs
            )
        except ValueError as exc:
            raise ValueError(f"coefficients/amplitude_range give no cruise: {exc}") from None
        lo, hi = self.reachable
        if cfg.target_speed is not None:
            self.target_range = (cfg.target_speed, cfg.target_speed)
            name = "target_speed"
        elif cfg.target_speed_range is not None:
            self.target_range = cfg.target_speed_range
            name = "target_speed_range"
        else:
            a, b = DEFAULT_TARGET_FRACTION
            self.target_range = (lo + a * (hi - lo), lo + b * (hi - lo))
            name = None
        if name and not (lo <= self.target_range[0] and self.target_range[1] <= hi):
            raise ValueError(
                f"{name} {self.target_range} m/s is outside the cruise speeds reachable with "
                f"frequency_range x amplitude_range: [{lo:.4g}, {hi:.4g}] m/s"
            )
        # scales that make the observation O(1)
        self.speed_scale = hi
        self.drag_scale = 0.5 * cfg.density * cfg.lighthill * self.planform_area * hi**2
        self.power_scale = self.drag_scale * hi
        self._bounds = np.array([*cfg.frequency_range, *cfg.amplitude_range])
        self._consts = np.array(
            [
                cfg.density,
                self.planform_area,
                cfg.chord,
                cfg.lighthill,
                self.speed_scale,
                self.drag_scale,
                self.power_scale,
                cfg.speed_weight,
                cfg.power_weight,
            ]
        )

    # ------------------------------------------------------------------ actions and resets
    def gait_into(
        self, actions: np.ndarray, frequency: np.ndarray, amplitude: np.ndarray, gait: np.ndarray
    ) -> None:
        """Map actions (n, 2) in [-1, 1] (clipped) to f [Hz] and A*; ``gait`` gets the
        clipped action. Raises ValueError on NaN or infinite actions."""
        if not _gait_kernel(actions, self._bounds, frequency, amplitude, gait):
            raise ValueError(f"action must be finite, got {actions!r}")

    def sample_start(self, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Target speeds and initial speeds [m/s] for ``n`` new episodes."""
        lo, hi = self.target_range
        target = rng.uniform(lo, hi, n) if hi > lo else np.full(n, lo)
        if self.config.initial_speed is not None:
            speed = np.full(n, self.config.initial_speed)
        else:
            r_lo, r_hi = self.config.initial_speed_ratio
            speed = target * rng.uniform(r_lo, r_hi, n)
        return target, speed

    def sample_switches(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """Cycles (n, target_changes) after which each new episode's target changes.

        Distinct cycle counts drawn uniformly from 1 .. target_horizon - 1, sorted; an
        empty (n, 0) array (and no generator draw) when ``target_changes`` is 0, so
        seeded episodes without tracking are unchanged.
        """
        m = self.config.target_changes
        if m == 0:
            return np.zeros((n, 0), dtype=np.int64)
        keys = rng.random((n, self.config.target_horizon - 1))
        return np.sort(np.argsort(keys, axis=1)[:, :m] + 1, axis=1).astype(np.int64)

    def switch_targets(
        self,
        rng: np.random.Generator,
        steps: np.ndarray,
        switches: np.ndarray,
        target: np.ndarray,
        obs: np.ndarray,
    ) -> np.ndarray:
        """Draw new targets where ``steps`` (cycles done) hits a switch cycle; in place.

        The new target U_t ~ Uniform(target range) holds from the next cycle on: ``target``
        and the observation's target column are updated, the reward of the cycle just run
        used the old one. Returns the boolean mask of the envs that switched.
        """
        if switches.shape[1] == 0:
            return np.zeros(steps.shape[0], dtype=bool)
        mask = (switches == steps[:, None]).any(axis=1)
        n = int(mask.sum())
        if n:
            lo, hi = self.target_range
            target[mask] = rng.uniform(lo, hi, n) if hi > lo else lo
            obs[mask, 1] = target[mask] / self.speed_scale
        return mask

    # --------------------------------------------------------------- observation and reward
    def observation(
        self,
        speed: np.ndarray,
        target: np.ndarray,
        power: np.ndarray,
        thrust: np.ndarray,
        gait: np.ndarray,
    ) -> np.ndarray:
        """Observation rows (n, 6), float32: see :data:`OBS_NAMES`."""
        obs = np.empty((speed.shape[0], 6), dtype=np.float32)
        obs[:, 0] = speed / self.speed_scale
        obs[:, 1] = target / self.speed_scale
        obs[:, 2] = power / self.power_scale
        obs[:, 3] = thrust / self.drag_scale
        obs[:, 4:] = gait
        return obs

    def outputs_into(
        self,
        cycle: CycleBatch,
        frequency: np.ndarray,
        amplitude: np.ndarray,
        gait: np.ndarray,
        target: np.ndarray,
        obs: np.ndarray,
        reward: np.ndarray,
        info: np.ndarray,
    ) -> None:
        """Observation (n, 6), reward (n,) and info (n, len(INFO_KEYS)) of a cycle.

        Reward: -w_U |U_mean/U_t - 1| - w_P P_mean / (1/2 rho Li S_p U_t^3). Info columns
        follow :data:`INFO_KEYS`, including the scaling-law cruise prediction for the gait.
        """
        _outputs_kernel(
            cycle.values,
            frequency,
            amplitude,
            gait,
            target,
            self._consts,
            self.amps,
            self.st_cruise,
            self.cp_cruise,
            obs,
            reward,
            info,
        )


@nb.njit(cache=True)
def _gait_kernel(actions, bounds, frequency, amplitude, gait):
    ok = True
    for i in range(actions.shape[0]):
        for j in range(2):
            v = actions[i, j]
            if not np.isfinite(v):
                ok = False
                v = 0.0
            gait[i, j] = min(max(v, -1.0), 1.0)
        frequency[i] = bounds[0] + 0.5 * (gait[i, 0] + 1.0) * (bounds[1] - bounds[0])
        amplitude[i] = bounds[2] + 0.5 * (gait[i, 1] + 1.0) * (bounds[3] - bounds[2])
    return ok


@nb.njit(cache=True)
def _table(x, grid, values):
    """Linear interpolation on the uniform grid of the cruise tables."""
    n = grid.size
    width = grid[n - 1] - grid[0]
    if width <= 0.0:
        return values[0]
    s = (x - grid[0]) / width * (n - 1)
    if s <= 0.0:
        return values[0]
    i = int(s)
    if i >= n - 1:
        return values[n - 1]
    t = s - i
    return values[i] * (1.0 - t) + values[i + 1] * t


@nb.njit(cache=True)
def _outputs_kernel(cyc, freq, amp, gait, target, consts, amps, st_tab, cp_tab, obs, reward, info):
    rho, s_p, chord, li = consts[0], consts[1], consts[2], consts[3]
    u_s, d_s, p_s, w_u, w_p = consts[4], consts[5], consts[6], consts[7], consts[8]
    for i in range(cyc.shape[0]):
        u_end, u, u_min, u_max = cyc[i, 0], cyc[i, 1], cyc[i, 2], cyc[i, 3]
        thrust, drag, power = cyc[i, 4], cyc[i, 5], cyc[i, 6]
        f, a, ut = freq[i], amp[i], target[i]
        obs[i, 0] = u_end / u_s
        obs[i, 1] = ut / u_s
        obs[i, 2] = power / p_s
        obs[i, 3] = thrust / d_s
        obs[i, 4] = gait[i, 0]
        obs[i, 5] = gait[i, 1]
        useful = 0.5 * rho * li * s_p * ut**3
        reward[i] = -w_u * abs(u / ut - 1.0) - w_p * power / useful
        added_mass = rho * s_p * (f * a * chord) ** 2
        k = f * chord / u if u > 0.0 else np.inf
        k_c = _table(a, amps, st_tab) / a
        u_c = f * chord / k_c
        p_c = added_mass * u_c * _table(a, amps, cp_tab)
        row = info[i]
        row[0] = u
        row[1] = u_end
        row[2] = u_min
        row[3] = u_max
        row[4] = ut
        row[5] = power
        row[6] = thrust
        row[7] = drag
        row[8] = thrust * u / power
        row[9] = f
        row[10] = a
        row[11] = k
        row[12] = k * a
        row[13] = thrust / added_mass
        row[14] = power / (added_mass * u) if u > 0.0 else np.inf
        row[15] = u_c
        row[16] = p_c
        row[17] = 0.5 * rho * li * s_p * u_c**3 / p_c
