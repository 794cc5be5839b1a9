"""Self-propelled rigid pitching wing: hold a target speed at the least power."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded

from solver import validate
from solver.surrogate.model import SurrogateModel
from swimenv.backends.base import Backend
from swimenv.backends.bem import BEMBackend
from swimenv.backends.surrogate import SurrogateBackend
from swimenv.envs import kernels
from swimenv.envs.config import make_config
from swimenv.envs.forking import forked_openmp_problem
from swimenv.envs.spaces import ActionBox, action_space, observation_space
from swimenv.envs.task import OBS_NAMES, SwimmerConfig, SwimmerTask, as_actions, info_dict

__all__ = [
    "ActionBox",
    "PitchingSwimmerEnv",
    "action_space",
    "forked_openmp_problem",
    "make_backend",
    "observation_space",
]

#: Action dtypes the compiled step takes as they are (others are copied to float64 first).
_F32, _F64 = kernels.ACTION_DTYPES


def make_backend(config: SwimmerConfig, n_envs: int = 1) -> Backend:
    """The physics backend named by ``config.backend`` for a batch of ``n_envs``."""
    if config.backend == "bem":
        return BEMBackend(
            n_envs,
            aspect_ratio=config.aspect_ratio,
            lighthill=config.lighthill,
            mass_ratio=config.mass_ratio,
            chord=config.chord,
            density=config.density,
            resolution=config.resolution,
            steps_per_cycle=config.steps_per_cycle,
            bem_threads=config.bem_threads,
            drag_model=config.drag_model,
            viscosity=config.viscosity,
            rod_diameter=config.rod_diameter,
            rod_length=config.rod_length,
            transition=config.transition,
            n_crit=config.n_crit,
            turbulent_closure=config.turbulent_closure,
            laminar_separation=config.laminar_separation,
        )
    if config.backend == "surrogate":
        model = SurrogateModel(
            config.aspect_ratio,
            config.lighthill,
            mass_ratio=config.mass_ratio,
            chord=config.chord,
            density=config.density,
            coeffs=config.coeffs,
            n_sub=config.n_substeps,
        )
        memory = None
        if config.dynamics == "wake_lag":
            from solver.surrogate.wake_memory import load_wake_memory

            memory = load_wake_memory(config.aspect_ratio)  # ValueError outside its data
        return SurrogateBackend(model, n_envs, memory=memory)
    raise ValueError(f"unknown backend {config.backend!r}")  # unreachable: config validates


class PitchingSwimmerEnv(gym.Env):
    """
    ## Description

    A rigid rectangular wing with a NACA 0012 section pitches about its leading edge,
    theta(t) = theta0 sin(2 pi f t) with theta0 = asin(A*/2) (or another stroke of the
    same f and A*: ``gait`` picks a family of :mod:`solver.gait`), and swims freely in x against
    a virtual body whose drag is D = 1/2 rho Li S_p U^2 (Ayancik et al. 2019). The agent
    chooses the gait of each pitching cycle and must hold a target speed with the least
    power. The physics comes from a *backend*: ``"surrogate"`` integrates
    M dU/dt = T(U) - D(U) with the cycle-averaged thrust of the 3D scaling laws
    (M = m* rho S_p c), so speed has inertia and relaxes to the scaling-law cruise.
    Thrust is cycle-averaged: the force oscillation within a cycle is not modelled.
    ``"bem"`` runs the unsteady 3D boundary element method (``solver.bem.Swimmer``: source
    and doublet panels, Kutta condition, free wake, unsteady Bernoulli pressure) with the
    x degree of freedom free; its simulation persists across steps (wake and speed carry
    over) and each step is one whole period of the new gait. ``info`` always carries the
    scaling-law prediction for the gait, so with the BEM every step checks the laws.

    ## Action Space

    ``Box(-1, 1, (width,), float32)``, width = 2 + the ``gait`` family's shape parameters
    (``GaitFamily.width``; 2 for the sinusoid); values outside are clipped, NaN/inf raise
    ValueError. ``step`` takes real numbers of exactly this shape (any real dtype, list or
    tuple): other shapes, scalars, complex, bool, str or dict actions raise ValueError (no
    broadcasting); ``step`` before ``reset`` raises :class:`gymnasium.error.ResetNeeded`.

    | Num | Action    | Maps linearly to                          | Default range |
    |-----|-----------|-------------------------------------------|---------------|
    | 0   | frequency | f in ``frequency_range`` [Hz]             | 0.5 - 2.5 Hz  |
    | 1   | amplitude | A* = A/c in ``amplitude_range``           | 0.2 - 0.6     |
    | 2   | shape     | ``gait="shaped"``: S of tanh(S sin)/tanh S| 0 - 4         |
    | 2-3 | b3, b5    | ``gait="fourier"``: 3rd, 5th harmonic     | -0.5 - 0.5    |
    | 2   | duty      | ``gait="intermittent"``: burst fraction   | 0.25 - 1      |

    The shape rows exist with their family only; ``shape_range`` sets their box. The shape
    parameters of each step are in ``info`` under their names (NaN at reset).

    One env step is one full cycle (duration 1/f) of the chosen gait. Every family's cycle
    starts and ends at theta = 0 (rising), so the pitch angle is continuous across steps
    whatever the gaits. The rate is not blended: each cycle plays its gait's own analytic
    rate from its first instant, so the rate is continuous from cycle to cycle of one gait
    and jumps at a change of gait (as between sinusoids of different f, A*) and at the
    intermittent burst's ends (2 pi theta0 f/duty inside the burst's ends, 0 while
    coasting; theta and the pitch acceleration are 0 on both sides).

    ## Observation Space

    ``Box(4 + width,)`` float32 with finite bounds (``Box(6,)`` for the sinusoid, whose
    observation is the first six entries of every family's). U_s is the fastest cruise
    speed reachable inside the action box, D_s = 1/2 rho Li S_p U_s^2 and P_s = D_s U_s.
    U_max is the largest of U_s and the largest initial speed; the power and thrust bounds are twice
    (``OBS_MARGIN``) the extremes of the scaling laws over the action box for speeds in
    (0, U_max], widened to include 0. The surrogate's observations lie inside these bounds
    (its speed relaxes toward cruise); every observation is clipped to them, which only
    a BEM outlier could reach. ``env.unwrapped.task.decode_observation(obs)`` turns an
    observation back into SI values by name.

    | Num | Observation  | Meaning                                     | Bounds (defaults)      |
    |-----|--------------|---------------------------------------------|------------------------|
    | 0   | speed        | U / U_s at the end of the last cycle        | [0, 2 U_max/U_s] (2.31)|
    | 1   | target_speed | U_target / U_s                              | [0, 1]                 |
    | 2   | power        | last cycle's mean power / P_s               | laws ([0, 8.86])       |
    | 3   | thrust       | last cycle's mean thrust / D_s              | laws ([-0.43, 2.55])   |
    | 4   | frequency    | last gait's frequency, normalised as action | [-1, 1]                |
    | 5   | amplitude    | last gait's A*, normalised as action        | [-1, 1]                |
    | 6.. | shape names  | last gait's shape parameters (action 2..),  | [-1, 1]                |
    |     |              | normalised as action; none for the sinusoid |                        |

    ``env.unwrapped.obs_names`` names the columns (``shape``; ``b3``, ``b5``; ``duty``).

    ## Rewards

    r = -speed_weight |U_mean/U_target - 1| - power_weight P_mean / (1/2 rho Li S_p U_target^3).
    At the target speed the second term is power_weight / eta (eta = T U / P), so among
    gaits that cruise at the target the reward is highest for the most efficient one: the
    scaling-law optimal gait (``solver.laws.cruise.optimal_gait``). The speed term is an L1 kink
    whose slope (speed_weight = 10) exceeds the power term's slope along the least-power
    curve (about 3 power_weight / eta, since P ~ U^3 / eta) for any eta > 0.03, so the
    steady-state optimum sits exactly on the target rather than trading speed for power.

    ## Starting State

    U_target ~ Uniform(``target_speed_range``) (default: 15-75 % of the reachable cruise
    speeds), or ``target_speed``; U_0 = ``initial_speed`` or U_target * Uniform(0.5, 1.5)
    (``initial_speed_ratio``). The first observation has zero power and thrust and the
    centre gait (zeros: the centre of every parameter's box). The BEM backend starts a
    fresh simulation (no wake) moving at U_0, which must be positive (an impulsive start
    from rest is not modelled).

    Tracking variant: with ``target_changes = m > 0`` the target is re-drawn from the same
    distribution after m distinct random cycles of the episode (uniform in
    1 .. ``target_horizon`` - 1, drawn at reset from ``np_random``). The new target is in
    the observation returned by the step after which it changes and sets the reward from
    the next cycle on; ``info["target_speed"]`` is the target of the cycle just run. With a
    fixed ``target_speed`` the target cannot change, so use a range.

    ## Episode End

    * Termination: only on a solver failure (non-finite state; for the BEM also wake
      through the body, a reversed speed U <= 0 or a runaway speed); ``info["failure"]``
      then says why (a str).
    * Truncation: ``max_episode_steps`` (200 cycles when made with ``gym.make``).

    ## Info

    The same keys on every step and at reset (floats, SI units, except ``failure``):

    | Key                  | Meaning                                                   |
    |----------------------|-----------------------------------------------------------|
    | speed                | mean speed of the cycle [m/s]                             |
    | speed_end            | speed at the end of the cycle (the observed one)          |
    | speed_min, speed_max | extremes of the speed within the cycle                    |
    | target_speed         | target of the cycle just run                              |
    | power, thrust, drag  | cycle means [W], [N], [N]                                 |
    | efficiency           | thrust * speed / power                                    |
    | frequency, amplitude | the gait: f [Hz] and A*                                   |
    | k, St, C_T, C_P      | f c / U, k A*, T/(rho S_p f^2 A^2), P/(rho S_p f^2 A^2 U) |
    | predicted_speed      | scaling-law cruise speed of the same gait [m/s]           |
    | predicted_power      | scaling-law cruise power of the same gait [W]             |
    | predicted_efficiency | scaling-law cruise efficiency of the same gait            |
    | failure              | None, or why the episode terminated (str)                 |

    At reset no cycle has run: ``speed``, ``speed_end``, ``speed_min`` and ``speed_max``
    are U_0, ``target_speed`` the target, ``failure`` None and every other key NaN.

    ## Arguments

    | Keyword              | Default        | Meaning (validated range)                          |
    |----------------------|----------------|----------------------------------------------------|
    | backend              | "surrogate"    | physics: "surrogate" or "bem"                      |
    | aspect_ratio         | 2.0            | AR = s/c, [1, 1000]                                |
    | lighthill            | 0.1            | Li = C_D S_w / S_p, (0, 2]                         |
    | mass_ratio           | 1.0            | m* = m / (rho S_p c), (0, 1e4]; BEM: [0.1, 1e4]    |
    | chord                | 0.1            | c [m], (0, 100]                                    |
    | density              | 1000.0         | rho [kg/m^3], (0, 1e5]                             |
    | coefficients         | "numerical"    | scaling-law set: name, JSON path, or object        |
    | dynamics             | "quasi_steady" | surrogate: "quasi_steady" laws, or "wake_lag": the |
    |                      |                | BEM's transient after gait changes (AR 1-10 data)  |
    | frequency_range      | (0.5, 2.5)     | f bounds [Hz], 0 < low <= high                     |
    | amplitude_range      | (0.2, 0.6)     | A* bounds, 0 < low <= high <= 2 (BEM: <= 1.9)      |
    | target_speed         | None           | fixed target [m/s] (reachable)                     |
    | target_speed_range   | None           | target sampled per episode [m/s] (reachable)       |
    | initial_speed        | None           | fixed U_0 [m/s], >= 0                              |
    | initial_speed_ratio  | (0.5, 1.5)     | U_0 / U_target range when initial_speed is None    |
    | speed_weight         | 10.0           | reward weight of the speed error, >= 0             |
    | power_weight         | 0.1            | reward weight of the power, >= 0                   |
    | n_substeps           | 4              | surrogate steps per cycle, more where stiff (even) |
    | target_changes       | 0              | tracking: target re-drawn this many times per      |
    |                      |                | episode, [0, target_horizon)                       |
    | target_horizon       | 200            | the switch cycles are distinct, uniform in         |
    |                      |                | 1 .. target_horizon - 1 (integer in [2, 10^4])     |
    | resolution           | "rl"           | BEM numerics: "rl" (two extrapolated levels, see   |
    |                      |                | solver.panel.extrapolated), mesh "coarse",         |
    |                      |                | "paper" or a Resolution                            |
    | steps_per_cycle      | None           | BEM time steps per cycle, >= 8: None is the        |
    |                      |                | resolution's own (rl 20, only; coarse 30; paper 50)|
    | bem_threads          | 1              | numba threads of the BEM kernels (keep 1 on busy   |
    |                      |                | cores; use async vector envs for parallelism)      |
    | drag_model           | "virtual_body" | BEM drag: "virtual_body" (Li), "skin_friction" (the|
    |                      |                | wing's boundary layer) or "both"                   |
    | viscosity            | 1.0e-6         | nu [m^2/s] of the boundary layer and the rod       |
    | rod_diameter,        | None           | an actuating rod's d and immersed L [m] (together):|
    | rod_length           |                | adds 1/2 rho C_d(Re_d) d L U^2                     |
    | transition, n_crit   | "e_n", 9.0     | the wing's boundary layer: "e_n", "michel", "none" |
    | turbulent_closure    | "green"        | "green" (lag-entrainment) or "head"                |
    | laminar_separation   | "stop"         | "stop" (no friction behind it) or "bubble"         |
    | gait                 | "sine"         | stroke family (``solver.gait``): "sine", "shaped", |
    |                      |                | "fourier", "intermittent" (both backends; the      |
    |                      |                | wake_lag dynamics: "sine" only)                    |
    | shape_range          | None           | {name: (low, high)}: action box of shape parameters|
    |                      |                | inside their limits (S [0, 20], b3/b5 [-0.5, 0.5], |
    |                      |                | duty (0, 1]; the surrogate: inside the default box |
    |                      |                | its laws were fitted on); None: the default box    |

    The BEM rows (resolution .. laminar_separation) apply to ``backend="bem"`` only (the defaults
    shown are the BEM's; passing one with the surrogate is a ValueError). Numbers must be
    real numbers (not ``"1.5"`` or ``True``); an unknown keyword is a ValueError that
    lists the valid ones.
    The BEM limits: m* < 0.1 makes the explicit speed update unstable (the added mass
    reverses the swimmer in its first cycle) and A* -> 2 is a 90 deg pitch
    (``swimenv.envs.config.BEM_MASS_RATIO_MIN``, ``BEM_AMPLITUDE_MAX``).
    | render_mode          | None           | "rgb_array" or "human"                             |

    ## Version History

    * v0: surrogate backend on the 3D scaling laws of Ayancik et al. (2019); BEM backend.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, render_mode: str | None = None, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.config = make_config(kwargs)
        self.task = SwimmerTask(self.config)
        self.backend = make_backend(self.config, 1)
        self._ready = False  # set by reset: step before reset is a ResetNeeded
        self.render_mode = render_mode
        self._shape = (self.task.width,)  # the action's: (2,) for the sinusoid
        self._shaped = self.task.width > 2  # shape columns follow the kernels' observation
        self.action_space = action_space(self.task.width)
        self.observation_space = observation_space(self.task)
        self.obs_names = self.task.obs_names
        self._target = np.zeros(1)
        self._steps = np.zeros(1, dtype=np.int64)  # cycles done (array for switch_targets)
        self._switches = np.zeros((1, 0), dtype=np.int64)
        self._tracking = self.config.target_changes > 0
        # per-step buffers (the single env is a batch of one)
        self._action = np.zeros((1, *self._shape))
        self._gait_info = dict.fromkeys(self.config.family.param_names[2:], float("nan"))
        self._freq, self._amp, self._gait = np.zeros(1), np.zeros(1), self.task.gait_buffer(1)
        self._obs = self.task.obs_buffer(1)
        self._info = self.task.info_buffer(1)
        self._obs_row, self._info_row = self._obs[0], self._info[0]
        compiled = self.backend.compiled_cycle()
        if compiled is None:
            self._kernel = None
        else:  # one compiled call per step: action -> gait -> cycle -> outputs
            self._kernel = kernels.fused_kernel(1, self.config.family.name)
            model = kernels.model_args(self.task, compiled, self._target)
            self._kernel_args = args = (*model, self._obs, self._info)
            self._trace = compiled.batch.speed_trace  # the kernel writes the cycle here
            entry = kernels.entry_points(self._kernel, args)
            self._entry32, self._entry64 = entry[_F32], entry[_F64]
        self._renderer = None
        self._history: list[dict[str, Any]] = []

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: sample target and initial speed (see *Starting State*)."""
        if self.config.backend == "bem" and (problem := forked_openmp_problem()):
            raise RuntimeError(problem)
        super().reset(seed=seed)
        self._target[:], speed = self.task.sample_start(self.np_random, 1)
        self._switches = self.task.sample_switches(self.np_random, 1)
        self._steps[:] = 0
        self.backend.reset(speed)
        self._ready = True
        zero = np.zeros(1)
        obs = self.task.observation(speed, self._target, zero, zero, self.task.gait_buffer(1))
        self._obs[:] = obs  # the last observation, which set_target_speed edits
        self._history = []
        self._gait_info = dict.fromkeys(self._gait_info, float("nan"))
        info = info_dict(self.task.reset_info(speed, self._target)[0].tolist())
        info.update(self._extra_info())
        if self.render_mode == "human":
            self.render()
        return obs[0], info

    def step(self, action):
        """Run one pitching cycle at the gait ``action`` selects.

        ``action``: real numbers of the action space's shape (ValueError otherwise,
        and for NaN/inf); :class:`gymnasium.error.ResetNeeded` before the first reset.
        """
        if not self._ready:
            raise ResetNeeded("call reset() before step()")
        if self._kernel is None:
            return self._step_generic(action)
        # the compiled entry points take exactly an aligned contiguous (width,) float32/64 array
        if type(action) is np.ndarray and action.shape == self._shape and action.flags.aligned:
            dt = action.dtype
            if dt is _F32 and action.strides == (4,):
                kernel = self._entry32
            elif dt is _F64 and action.strides == (8,):
                kernel = self._entry64
            else:
                kernel = None
        else:
            kernel = None
        if kernel is None:
            self._action[0] = as_actions(action, self._shape)  # real numbers of that shape only
            action, kernel = self._action[0], self._entry64
        bad = kernel(action, *self._kernel_args)
        if bad < 0:
            raise ValueError(f"action must be finite, got {action!r}")
        if self._shaped:  # the family's kernel observes the shape; info gets it here
            shape = self.task.shape_row(action)
            self._gait_info = dict(zip(self._gait_info, shape, strict=True))
        if self._tracking:
            self._steps += 1
            self.task.switch_targets(
                self.np_random, self._steps, self._switches, self._target, self._obs
            )
        if bad:
            return self._failed(self.backend.outcome().failure[0])
        values = self._info_row.tolist()  # the info columns, then the reward
        info = info_dict(values)
        if self._shaped:
            info.update(self._gait_info)
        if self.render_mode is not None:
            self._record(info, self._trace)
        return self._obs_row.copy(), values[-1], False, False, info

    def set_target_speed(self, speed: float) -> np.ndarray:
        """Change the target speed [m/s] from the next cycle on, for a schedule of your own
        (``target_changes`` draws random ones); returns the last observation with the new
        target in it, to act on. ValueError unless ``speed`` is a positive real number;
        :class:`gymnasium.error.ResetNeeded` before the first reset."""
        if not self._ready:
            raise ResetNeeded("call reset() before set_target_speed()")
        self._target[:] = validate.positive("target speed", speed)
        zero = np.zeros(1)
        row = self.task.observation(zero, self._target, zero, zero, self.task.gait_buffer(1))[0]
        j = OBS_NAMES.index("target_speed")
        self._obs_row[j] = row[j]
        return self._obs_row.copy()

    def _step_generic(self, action):
        """A step through the backend's ``run_cycle`` (backends without a compiled cycle)."""
        self._action[0] = as_actions(action, self._shape)
        if not np.all(np.isfinite(self._action)):
            raise ValueError(f"action must be finite, got {action!r}")
        self.task.gait_into(self._action, self._freq, self._amp, self._gait)
        gaits = self.task.gaits_of(self._action)  # None for the sinusoid (its own path)
        if gaits is not None:
            self._gait_info = dict(zip(self._gait_info, gaits[0].shape, strict=True))
        outcome = self.backend.run_cycle(self._freq, self._amp, gaits)
        self.task.outputs_into(
            outcome.cycle, self._freq, self._amp, self._gait, self._target, self._obs, self._info
        )
        self._steps += 1
        self.task.switch_targets(
            self.np_random, self._steps, self._switches, self._target, self._obs
        )
        if not outcome.ok:
            return self._failed(outcome.failure[0])
        info = info_dict(self._info_row.tolist())
        info.update(self._extra_info())
        if self.render_mode is not None:
            self._record(info, outcome.cycle.speed_trace)
        return self._obs_row.copy(), float(self._info_row[-1]), False, False, info

    def _extra_info(self) -> dict[str, float]:
        """The gait's shape parameters and the BEM drag model's entries, if any."""
        extra = getattr(self.backend, "extra_info", None)
        return {**self._gait_info, **(extra() if extra is not None else {})}

    def _failed(self, failure: str):
        info = info_dict(self._info_row.tolist(), failure)
        info.update(dict.fromkeys(self._extra_info(), float("nan")))
        obs = np.nan_to_num(self._obs_row, nan=0.0, posinf=0.0, neginf=0.0)
        # a failure scores as a 100 % speed error
        return obs, -self.config.speed_weight, True, False, info

    def _record(self, info: dict[str, Any], trace: np.ndarray) -> None:
        self._history.append({**info, "trace": trace[0].copy()})
        if self.render_mode == "human":
            self.render()

    def render(self):
        """An RGB frame (rgb_array) or a window (human): side view and traces."""
        if self.render_mode is None:
            gym.logger.warn("render() called without render_mode; pass render_mode to gym.make")
            return None
        from swimenv.render import SwimmerRenderer

        if self._renderer is None:
            self._renderer = SwimmerRenderer(
                self.config, human=self.render_mode == "human", backend=self.backend
            )
        return self._renderer.draw(self._history, float(self._target[0]))

    def close(self) -> None:
        """Release the renderer's figure."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
