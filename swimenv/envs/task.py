"""The swimming task shared by the single and the vector env: configuration and batched maths.

:class:`SwimmerConfig` validates every constructor keyword once; :class:`SwimmerTask`
turns actions into gaits, cycle results into observations, rewards and info, and holds the
scaling-law cruise tables used for the per-step predictions and the observation bounds.
Everything is batched over a leading env axis, so the single env is the batch of one; the
compiled per-step maths is in ``swimenv/envs/kernels.py``.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from solver.cycle_result import CycleBatch
from solver.gait import Gait
from solver.laws.cruise import cruise_reduced_frequency, speed_range
from solver.laws.scaling import ScalingCoefficients, power_coefficient, thrust_coefficient
from solver.nondim import body_drag, planform_area, power_scale, thrust_scale
from swimenv.envs import kernels
from swimenv.envs.config import BACKENDS, SwimmerConfig

__all__ = [
    "BACKENDS",
    "FAILURE_KEY",
    "RESET_INFO_KEYS",
    "INFO_KEYS",
    "N_OBS",
    "OBS_INDEX",
    "OBS_NAMES",
    "SwimmerConfig",
    "SwimmerTask",
    "as_actions",
    "info_dict",
]

#: numpy dtype kinds of real numbers (signed, unsigned, floating): what an action may hold.
_REAL_KINDS = frozenset("iuf")


def as_actions(action: Any, shape: tuple[int, ...]) -> np.ndarray:
    """``action`` as a contiguous float64 array of exactly ``shape``, else a ValueError.

    Accepts any array-like of real numbers (list, tuple, numpy array of any real dtype and
    layout) whose shape is ``shape``; refuses scalars and other shapes (no broadcasting),
    complex numbers (the imaginary part would be dropped), bools, strings, dicts and other
    objects, with a message naming the expected shape and the value given. Finiteness is
    checked by the step kernels (NaN/inf: ValueError there).
    """
    if isinstance(action, dict | str | bytes):
        raise ValueError(
            f"action must be an array of shape {shape} of real numbers, got {action!r}"
        )
    try:
        arr = np.asarray(action)
    except (TypeError, ValueError):
        raise ValueError(
            f"action must be an array of shape {shape} of real numbers, got {action!r}"
        ) from None
    if arr.dtype.kind not in _REAL_KINDS:
        raise ValueError(
            f"action must hold real numbers (shape {shape}), got dtype {arr.dtype}: {action!r}"
        )
    if arr.shape != shape:
        raise ValueError(f"action must have shape {shape}, got shape {arr.shape}: {action!r}")
    return np.ascontiguousarray(arr, dtype=np.float64)


#: Names of the observation components every family has, in order (the columns the
#: kernels write); a family's shape parameters follow them (:attr:`SwimmerTask.obs_names`).
OBS_NAMES = kernels.OBS_NAMES
#: Width of the sine family's observation vector (the columns every family starts with).
N_OBS = len(OBS_NAMES)
#: Column of each of those components.
OBS_INDEX = {name: j for j, name in enumerate(OBS_NAMES)}
#: Keys of the per-step ``info`` (SI units), in the column order of the info array.
INFO_KEYS = kernels.INFO_COLUMNS
#: The info key that is not a number: None on every step that did not fail (and at
#: reset), else the reason the episode terminated (str).
FAILURE_KEY = "failure"
#: Info keys that are known before any cycle has run; at reset every other key is NaN.
RESET_INFO_KEYS = ("speed", "speed_end", "speed_min", "speed_max", "target_speed")

#: Fraction of the reachable cruise-speed interval used for default targets: away from
#: both ends so that every target has a family of gaits to choose from.
DEFAULT_TARGET_FRACTION = (0.15, 0.75)
#: Number of amplitudes in the cruise prediction tables. St and C_P at cruise vary slowly
#: with A* (k ~ 1/A* does not), so linear interpolation of St(A*), C_P(A*) on 257 nodes
#: over 0.2-0.6 is good to 5e-7 (1.4e-5 if k were tabulated).
N_CRUISE_TABLE = 257
#: Observation bounds are this factor beyond the extremes the scaling laws reach inside the
#: action box at the speeds the swimmer can have (the surrogate stays inside them; the BEM's
#: cycle means differ from the laws by tens of percent at most; both are clipped to them).
OBS_MARGIN = 2.0
#: Nodes per axis (f, A*, U) of the grid on which the observation bounds are evaluated.
N_BOUNDS_GRID = (9, 9, 33)
#: Lowest speed of that grid, as a fraction of its highest (the laws' U -> 0 limit is
#: finite, but k = f c / U is not defined at U = 0).
BOUNDS_U_MIN_FRACTION = 1e-6


@lru_cache(maxsize=64)
def _cruise_tables(
    aspect_ratio: float, lighthill: float, coeffs: ScalingCoefficients, a_lo: float, a_hi: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A* grid, cruise St(A*) and cruise C_P(A*) over the action's amplitude range."""
    amps = np.linspace(a_lo, a_hi, N_CRUISE_TABLE) if a_hi > a_lo else np.array([a_lo, a_lo])
    ks = np.asarray(cruise_reduced_frequency(aspect_ratio, amps, lighthill, coeffs))
    cps = np.asarray(power_coefficient(ks, ks * amps, aspect_ratio, coeffs))
    return amps, ks * amps, cps


@lru_cache(maxsize=64)
def _law_extremes(
    aspect_ratio: float,
    chord: float,
    density: float,
    coeffs: ScalingCoefficients,
    f_range: tuple[float, float],
    a_range: tuple[float, float],
    u_max: float,
) -> tuple[float, float, float, float]:
    """(P_min, P_max, T_min, T_max) of the scaling laws over the action box, 0 < U <= u_max.

    Evaluated on an ``N_BOUNDS_GRID`` grid of (f, A*, U) including the corners (thrust and
    power are smooth and close to monotone in each variable there); U starts just above 0,
    where both laws have a finite limit.
    """
    n_f, n_a, n_u = N_BOUNDS_GRID
    f = np.linspace(*f_range, n_f)[:, None, None]
    a = np.linspace(*a_range, n_a)[None, :, None]
    u = np.linspace(u_max * BOUNDS_U_MIN_FRACTION, u_max, n_u)[None, None, :]
    s_p = planform_area(aspect_ratio, chord)
    k = f * chord / u
    power = power_scale(density, s_p, f, a * chord, u) * power_coefficient(
        k, k * a, aspect_ratio, coeffs
    )
    thrust = thrust_scale(density, s_p, f, a * chord) * thrust_coefficient(
        k, a, aspect_ratio, coeffs
    )
    return float(power.min()), float(power.max()), float(thrust.min()), float(thrust.max())


class SwimmerTask:
    """Batched maths of the task for a validated :class:`SwimmerConfig`.

    Observation scales: U_s = the fastest reachable cruise speed, D_s = 1/2 rho Li S_p
    U_s^2, P_s = D_s U_s. Observation bounds (``obs_low``, ``obs_high``): speed in
    [0, OBS_MARGIN max(U_s, largest U_0)] / U_s, target in [0, 1], power and thrust in
    OBS_MARGIN times the range of the scaling laws over the action box at those speeds
    (widened to include 0), gait in [-1, 1]. The surrogate's values lie inside them; the
    observation is clipped to them (which only a BEM outlier would ever reach).

    The observation has ``n_obs`` columns named ``obs_names``: :data:`OBS_NAMES` (the sine
    family's whole observation) followed by the family's shape parameters of the last gait,
    normalised as the action (the clipped action component, in [-1, 1]).
    """

    def __init__(self, config: SwimmerConfig) -> None:
        self.config = cfg = config
        #: Names of the observation's columns: OBS_NAMES, then the family's shape parameters.
        self.obs_names: tuple[str, ...] = (*OBS_NAMES, *cfg.family.param_names[2:])
        #: Width of the observation (N_OBS + the family's shape parameters).
        self.n_obs = len(self.obs_names)
        #: Width of the action and of the gait buffers (2 + the shape parameters).
        self.width = cfg.family.width
        low, high = cfg.family.box(cfg.frequency_range, cfg.amplitude_range)
        self._shape_low, self._shape_span = low[2:], high[2:] - low[2:]
        self._shape_box_row = (self._shape_low.tolist(), self._shape_span.tolist())
        #: Numeric info keys of a step: INFO_KEYS, then the family's shape parameters.
        self.info_keys: tuple[str, ...] = (*INFO_KEYS, *cfg.family.param_names[2:])
        self.planform_area = planform_area(cfg.aspect_ratio, cfg.chord)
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
        self.drag_scale = body_drag(cfg.density, cfg.lighthill, self.planform_area, hi)
        self.power_scale = self.drag_scale * hi
        self.obs_low, self.obs_high = self._observation_bounds()
        self.params = kernels.task_params(
            cfg.frequency_range,
            cfg.amplitude_range,
            (cfg.density, self.planform_area, cfg.chord, cfg.lighthill),
            (self.speed_scale, self.drag_scale, self.power_scale),
            (cfg.speed_weight, cfg.power_weight),
            self.obs_low[:N_OBS],  # the kernels clip the columns they write
            self.obs_high[:N_OBS],
        )
        self.tables = np.ascontiguousarray(np.stack([self.amps, self.st_cruise, self.cp_cruise]))

    def _observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.config
        if cfg.initial_speed is not None:
            u0_max = cfg.initial_speed
        else:
            u0_max = self.target_range[1] * cfg.initial_speed_ratio[1]
        u_max = max(self.speed_scale, u0_max)  # the surrogate relaxes towards cruise
        p_min, p_max, t_min, t_max = _law_extremes(
            cfg.aspect_ratio,
            cfg.chord,
            cfg.density,
            cfg.coeffs,
            cfg.frequency_range,
            cfg.amplitude_range,
            u_max,
        )
        m = OBS_MARGIN
        gait = self.width  # the last gait: frequency, amplitude and shape, as the action
        low = [
            0.0,
            0.0,
            m * min(p_min, 0.0) / self.power_scale,
            m * min(t_min, 0.0) / self.drag_scale,
            *[-1.0] * gait,
        ]
        high = [
            m * u_max / self.speed_scale,
            1.0,
            m * max(p_max, 0.0) / self.power_scale,
            m * max(t_max, 0.0) / self.drag_scale,
            *[1.0] * gait,
        ]
        return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)

    # ------------------------------------------------------------------ actions and resets
    def gait_buffer(self, n: int) -> np.ndarray:
        """A zero (n, width) buffer of clipped actions: the centre gait of the box."""
        return np.zeros((n, self.width))

    def obs_buffer(self, n: int) -> np.ndarray:
        """A zero (n, n_obs) float32 observation buffer."""
        return np.zeros((n, self.n_obs), dtype=np.float32)

    def gait_into(
        self, actions: np.ndarray, frequency: np.ndarray, amplitude: np.ndarray, gait: np.ndarray
    ) -> None:
        """Map actions (n, width) in [-1, 1] (clipped) to f [Hz] and A*; ``gait`` (n, width)
        gets the clipped actions. Raises ValueError on NaN or infinite actions."""
        if not kernels.gait_kernel(actions, self.params, frequency, amplitude, gait):
            raise ValueError(f"action must be finite, got {actions!r}")
        if self.width > 2:  # the kernel maps (f, A*); the shape columns are clipped here
            np.clip(actions[:, 2:], -1.0, 1.0, out=gait[:, 2:])

    def shape_params(self, actions: np.ndarray) -> np.ndarray:
        """Shape parameters (n, width - 2) that finite actions (n, width) select (clipped
        first): the operations of :meth:`solver.gait.GaitFamily.to_params`, so the same
        numbers as :meth:`gaits_of`'s gaits."""
        g = np.minimum(np.maximum(actions[:, 2:], -1.0), 1.0)
        return self._shape_low + 0.5 * (g + 1.0) * self._shape_span

    def shape_row(self, action: Any) -> list[float]:
        """:meth:`shape_params` of one finite action (width,), as a list of floats (in
        Python floats: a few hundred ns where the numpy call costs microseconds)."""
        return [
            lo + 0.5 * (min(max(v, -1.0), 1.0) + 1.0) * span
            for v, lo, span in zip(action[2:].tolist(), *self._shape_box_row, strict=True)
        ]

    def shape_info(self, actions: np.ndarray | None, n: int = 0) -> dict[str, np.ndarray]:
        """The shape parameters' info entries of a batch: one array (n,) per parameter name
        from finite actions (n, width), or NaN for ``n`` envs at reset (``actions`` None);
        empty for the sine family."""
        names = self.info_keys[len(INFO_KEYS) :]
        if not names:
            return {}
        if actions is None:
            return {name: np.full(n, np.nan) for name in names}
        params = self.shape_params(actions)
        return {name: params[:, j] for j, name in enumerate(names)}

    def gaits_of(self, actions: np.ndarray) -> list[Gait] | None:
        """The :class:`solver.gait.Gait` of each action row (n, width) of a family with a
        shape, None for the sinusoid (the backends' own (f, A*) path, bit for bit)."""
        family, cfg = self.config.family, self.config
        if not family.shape:
            return None
        params = family.to_params(actions, cfg.frequency_range, cfg.amplitude_range)
        return [family.gait(*row) for row in params.tolist()]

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
            obs[mask, OBS_INDEX["target_speed"]] = target[mask] / self.speed_scale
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
        """Observation rows (n, n_obs), float32, clipped to the bounds: see :attr:`obs_names`
        (``gait`` (n, width): the clipped actions of the last gait)."""
        obs = np.empty((speed.shape[0], self.n_obs), dtype=np.float32)
        obs[:, OBS_INDEX["speed"]] = speed / self.speed_scale
        obs[:, OBS_INDEX["target_speed"]] = target / self.speed_scale
        obs[:, OBS_INDEX["power"]] = power / self.power_scale
        obs[:, OBS_INDEX["thrust"]] = thrust / self.drag_scale
        obs[:, OBS_INDEX["frequency"] :] = gait  # f, A*, then the shape (width columns)
        np.clip(obs, self.obs_low, self.obs_high, out=obs)
        return obs

    def decode_observation(self, obs: np.ndarray) -> dict[str, np.ndarray]:
        """The physical values behind observation row(s) ``obs`` (..., n_obs), by name.

        ``speed`` and ``target_speed`` [m/s], ``power`` [W], ``thrust`` [N], ``frequency``
        [Hz], ``amplitude`` (A*) and the family's shape parameters of the last gait, as
        float64 (scalars for one row). ValueError unless the last axis has n_obs entries.
        """
        obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim == 0 or obs.shape[-1] != self.n_obs:
            raise ValueError(
                f"an observation has {self.n_obs} entries {self.obs_names}, got shape {obs.shape}"
            )
        col = {name: obs[..., j] for j, name in enumerate(self.obs_names)}
        cfg = self.config
        (f_lo, f_hi), (a_lo, a_hi) = cfg.frequency_range, cfg.amplitude_range
        out = {
            "speed": col["speed"] * self.speed_scale,
            "target_speed": col["target_speed"] * self.speed_scale,
            "power": col["power"] * self.power_scale,
            "thrust": col["thrust"] * self.drag_scale,
            "frequency": f_lo + 0.5 * (col["frequency"] + 1.0) * (f_hi - f_lo),
            "amplitude": a_lo + 0.5 * (col["amplitude"] + 1.0) * (a_hi - a_lo),
        }
        for p in cfg.family.shape:
            lo, hi = p.box
            out[p.name] = lo + 0.5 * (col[p.name] + 1.0) * (hi - lo)
        return out

    @staticmethod
    def info_buffer(n: int) -> np.ndarray:
        """An (n, len(INFO_KEYS) + 1) buffer: the info columns, then the reward."""
        return np.empty((n, len(INFO_KEYS) + 1))

    def reset_info(self, speed: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Info rows (n, len(INFO_KEYS)) at reset: U_0 for the speeds, the target, NaN for
        everything a cycle would give (none has run)."""
        info = np.full((speed.shape[0], len(INFO_KEYS)), np.nan)
        for key in RESET_INFO_KEYS:
            info[:, INFO_KEYS.index(key)] = target if key == "target_speed" else speed
        return info

    def outputs_into(
        self,
        cycle: CycleBatch,
        frequency: np.ndarray,
        amplitude: np.ndarray,
        gait: np.ndarray,
        target: np.ndarray,
        obs: np.ndarray,
        info: np.ndarray,
    ) -> None:
        """Observation (n, n_obs) and info rows (:meth:`info_buffer`) of a cycle.

        Reward (the info buffer's last column): -w_U |U_mean/U_t - 1| - w_P P_mean /
        (1/2 rho Li S_p U_t^3). Info columns follow :data:`INFO_KEYS`, including the
        scaling-law cruise prediction for the gait. ``gait`` (n, width): clipped actions.
        """
        kernels.outputs_kernel(
            cycle.values, frequency, amplitude, gait, target, self.params, self.tables, obs, info
        )
        if self.width > 2:  # the kernel writes the columns every family has
            obs[:, N_OBS:] = gait[:, 2:]


def info_dict(values: list, failure: str | None = None) -> dict:
    """The info dict of one env step from its :data:`INFO_KEYS` values (a list; trailing
    extras, such as the info buffer's reward, are ignored) and the failure (None if none)."""
    info = dict(zip(INFO_KEYS, values))  # noqa: B905 - values may carry the reward last
    info[FAILURE_KEY] = failure
    return info
