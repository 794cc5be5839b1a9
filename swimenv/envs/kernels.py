"""Compiled per-step maths of the swimming task (numba), shared by the single and vector env.

Two ways through a step:

* the generic path (any backend): :func:`gait_kernel` maps actions to gaits, the backend
  runs the cycle, :func:`outputs_kernel` turns its :class:`~solver.cycle_result.CycleBatch`
  values into observation, reward and info;
* the fused path (a backend with a compiled cycle, i.e. the surrogate):
  :func:`fused_step` does action -> gait -> cycle -> observation, reward and info in one
  call, which is what makes a single env step cheaper than CartPole's.

Both paths evaluate the same inlined row functions, so they give the same numbers.

The task's constants travel in one float64 vector (:func:`task_params` builds it, the
``P_*`` indices name its slots); the fused path appends the surrogate's packed model after
it (``SurrogateModel.packed``). The cruise tables travel as one (3, n) array: A*, St, C_P at cruise.
The info array has one column per ``INFO_KEYS`` entry plus a last column holding the reward.
"""

from __future__ import annotations

import time
from typing import Any

import numba as nb
import numpy as np

import solver.laws.scaling
import solver.nondim
import solver.surrogate.integrator
import solver.surrogate.model
import solver.surrogate.wake_memory
from solver.compile_notice import compile_group
from solver.laws.gait_laws import family_pack
from solver.nondim import body_drag_nb, thrust_scale_nb
from solver.numba_cache import depend_on
from solver.surrogate.model import PARALLEL_MIN_BATCH, one_cycle_packed
from solver.surrogate.wake_memory import one_cycle_memory

__all__ = [
    "ACTION_DTYPES",
    "INFO_COLUMNS",
    "KernelChooser",
    "N_OBS",
    "N_TASK_PARAMS",
    "OBS_NAMES",
    "REWARD_COLUMN",
    "entry_points",
    "fused_kernel",
    "gait_kernel",
    "outputs_kernel",
    "task_params",
]

#: Observation components, in the column order :func:`_outputs_row` writes them.
OBS_NAMES = ("speed", "target_speed", "power", "thrust", "frequency", "amplitude")
N_OBS = len(OBS_NAMES)
#: Info quantities, in the column order :func:`_outputs_row` writes them (``row[j]`` is
#: ``INFO_COLUMNS[j]``); the info buffer has one more column, the reward.
INFO_COLUMNS = (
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
REWARD_COLUMN = len(INFO_COLUMNS)
# slots of the task parameter vector
P_F_LO, P_F_HI, P_A_LO, P_A_HI = 0, 1, 2, 3
P_RHO, P_SP, P_CHORD, P_LI = 4, 5, 6, 7
P_US, P_DS, P_PS, P_WU, P_WP = 8, 9, 10, 11, 12
P_OBS_LO = 13
P_OBS_HI = P_OBS_LO + N_OBS
N_TASK_PARAMS = P_OBS_HI + N_OBS


def task_params(
    frequency_range: tuple[float, float],
    amplitude_range: tuple[float, float],
    physics: tuple[float, float, float, float],
    scales: tuple[float, float, float],
    weights: tuple[float, float],
    obs_low: np.ndarray,
    obs_high: np.ndarray,
) -> np.ndarray:
    """The task's constants as the kernels take them (slots ``P_*``).

    ``physics`` is (rho, S_p, c, Li), ``scales`` the observation scales (U_s, D_s, P_s),
    ``weights`` (speed_weight, power_weight); ``obs_low``/``obs_high`` are the observation
    space's bounds, which the kernels clip to.
    """
    out = np.empty(N_TASK_PARAMS)
    out[P_F_LO], out[P_F_HI] = frequency_range
    out[P_A_LO], out[P_A_HI] = amplitude_range
    out[P_RHO], out[P_SP], out[P_CHORD], out[P_LI] = physics
    out[P_US], out[P_DS], out[P_PS] = scales
    out[P_WU], out[P_WP] = weights
    out[P_OBS_LO:P_OBS_HI] = np.asarray(obs_low, dtype=np.float32)
    out[P_OBS_HI:N_TASK_PARAMS] = np.asarray(obs_high, dtype=np.float32)
    return out


@nb.njit(cache=True, inline="always")
def _finite_actions(actions):
    for j in range(actions.size):
        if not np.isfinite(actions[j]):
            return False
    return True


@nb.njit(cache=True, inline="always")
def _gait(kp, v0, v1):
    """Clipped action (g0, g1) and the gait (f [Hz], A*) it selects."""
    g0 = min(max(v0, -1.0), 1.0)
    g1 = min(max(v1, -1.0), 1.0)
    f = kp[P_F_LO] + 0.5 * (g0 + 1.0) * (kp[P_F_HI] - kp[P_F_LO])
    a = kp[P_A_LO] + 0.5 * (g1 + 1.0) * (kp[P_A_HI] - kp[P_A_LO])
    return g0, g1, f, a


@nb.njit(cache=True)
def gait_kernel(
    actions: np.ndarray,
    kp: np.ndarray,
    frequency: np.ndarray,
    amplitude: np.ndarray,
    gait: np.ndarray,
) -> bool:
    """Actions (n, 2) -> gaits; ``gait`` gets the clipped actions. False on NaN/inf."""
    ok = True
    for i in range(actions.shape[0]):
        v0, v1 = actions[i, 0], actions[i, 1]
        if not (np.isfinite(v0) and np.isfinite(v1)):
            ok = False
            v0 = v0 if np.isfinite(v0) else 0.0
            v1 = v1 if np.isfinite(v1) else 0.0
        g0, g1, f, a = _gait(kp, v0, v1)
        gait[i, 0], gait[i, 1] = g0, g1
        frequency[i], amplitude[i] = f, a
    return ok


@nb.njit(cache=True, inline="always")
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


@nb.njit(cache=True, inline="always")
def _clip(v, lo, hi):
    # NaN passes through (a failed cycle is reported, not hidden)
    if v < lo:
        return lo
    if v > hi:
        return hi
    return v


@nb.njit(cache=True, inline="always")
def _outputs_row(i, cyc, f, a, g0, g1, ut, kp, ttab, obs, info):
    """Observation, info and reward (info's last column) of row ``i`` of cycle values."""
    rho, s_p, chord, li = kp[P_RHO], kp[P_SP], kp[P_CHORD], kp[P_LI]
    u_s, d_s, p_s = kp[P_US], kp[P_DS], kp[P_PS]
    u_end, u, u_min, u_max = cyc[i, 0], cyc[i, 1], cyc[i, 2], cyc[i, 3]
    thrust, drag, power = cyc[i, 4], cyc[i, 5], cyc[i, 6]
    lo, hi = P_OBS_LO, P_OBS_HI
    obs[i, 0] = _clip(u_end / u_s, kp[lo], kp[hi])
    obs[i, 1] = _clip(ut / u_s, kp[lo + 1], kp[hi + 1])
    obs[i, 2] = _clip(power / p_s, kp[lo + 2], kp[hi + 2])
    obs[i, 3] = _clip(thrust / d_s, kp[lo + 3], kp[hi + 3])
    obs[i, 4] = g0
    obs[i, 5] = g1
    useful = body_drag_nb(rho, li, s_p, ut) * ut
    added_mass = thrust_scale_nb(rho, s_p, f, a * chord)
    k = f * chord / u if u > 0.0 else np.inf
    k_c = _table(a, ttab[0], ttab[1]) / a
    u_c = f * chord / k_c
    p_c = added_mass * u_c * _table(a, ttab[0], ttab[2])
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
    row[17] = body_drag_nb(rho, li, s_p, u_c) * u_c / p_c
    row[REWARD_COLUMN] = -kp[P_WU] * abs(u / ut - 1.0) - kp[P_WP] * power / useful


@nb.njit(cache=True)
def outputs_kernel(
    cyc: np.ndarray,
    freq: np.ndarray,
    amp: np.ndarray,
    gait: np.ndarray,
    target: np.ndarray,
    kp: np.ndarray,
    ttab: np.ndarray,
    obs: np.ndarray,
    info: np.ndarray,
) -> None:
    """Observation, info and reward rows of a cycle batch's values (generic path)."""
    for i in range(cyc.shape[0]):
        _outputs_row(
            i, cyc, freq[i], amp[i], gait[i, 0], gait[i, 1], target[i], kp, ttab, obs, info
        )


@nb.njit(cache=True, inline="always")
def _finish_row(i, speed, target, kp, ttab, gaits, values, obs, info):
    """Outputs of row ``i`` after its cycle; 1 if the cycle is not finite (speed then
    kept), else 0 (speed advanced)."""
    g = gaits[i]
    _outputs_row(i, values, g[2], g[3], g[0], g[1], target[i], kp, ttab, obs, info)
    finite = True
    for j in range(values.shape[1]):
        finite = finite and np.isfinite(values[i, j])
    if finite:
        speed[i] = values[i, 0]
    return 0 if finite else 1


@nb.njit(cache=True)
def _finish_rows(speed, target, kp, ttab, gaits, values, obs, info):
    """:func:`_finish_row` of every row; the number of rows whose cycle is not finite.

    A compiled call rather than inlined code: the serial and threaded kernels and each
    action dtype share this one compiled copy, which saves its compile per kernel (the
    call costs once per batch)."""
    bad = 0
    for i in range(speed.size):
        bad += _finish_row(i, speed, target, kp, ttab, gaits, values, obs, info)
    return bad


@nb.njit(cache=True, inline="always")
def _gaits(actions, kp, n):
    """(n, 4): clipped actions g0, g1 and the gait f, A* of every row."""
    gaits = np.empty((n, 4))
    for i in range(n):
        g0, g1, f, a = _gait(kp, actions[2 * i], actions[2 * i + 1])
        gaits[i, 0], gaits[i, 1], gaits[i, 2], gaits[i, 3] = g0, g1, f, a
    return gaits


@nb.njit(cache=True, inline="always")
def _cycle(i, speed, gaits, model, tabs, mem, wake, values, trace):
    """Row ``i``'s cycle: quasi-steady (``mem`` empty) or with wake memory."""
    if mem.size == 0:
        one_cycle_packed(i, speed[i], gaits[i, 2], gaits[i, 3], model, tabs, values, trace)
    else:
        one_cycle_memory(
            i, speed[i], gaits[i, 2], gaits[i, 3], model, tabs, mem, wake, values, trace
        )


@nb.njit(cache=True)
def _fused_serial(
    actions, speed, target, kp, ttab, tabs, mem, wake, pack, values, trace, obs, info
):
    if not _finite_actions(actions):
        return -1
    n = speed.size
    gaits = _gaits(actions, kp, n)
    model = kp[N_TASK_PARAMS:]
    for i in range(n):
        _cycle(i, speed, gaits, model, tabs, mem, wake, values, trace)
    return _finish_rows(speed, target, kp, ttab, gaits, values, obs, info)


@nb.njit(cache=True, parallel=True)
def _fused_parallel(
    actions, speed, target, kp, ttab, tabs, mem, wake, pack, values, trace, obs, info
):
    # only the cycles run threaded: gaits and outputs are the serial kernel's code, so the
    # two kernels agree bit for bit (the vector env switches between them with the load)
    if not _finite_actions(actions):
        return -1
    n = speed.size
    gaits = _gaits(actions, kp, n)
    model = kp[N_TASK_PARAMS:]
    for i in nb.prange(n):
        # the threaded loop's index is unsigned: as int64 it reuses the serial kernel's
        # compiled cycle instead of compiling a second specialisation of it
        _cycle(np.int64(i), speed, gaits, model, tabs, mem, wake, values, trace)
    # the outputs inlined, not _finish_rows: measured 14 % faster here (the serial kernel
    # is as fast either way), the same code and bits
    bad = 0
    for i in range(n):
        bad += _finish_row(i, speed, target, kp, ttab, gaits, values, obs, info)
    return bad


def fused_kernel(n_envs: int, family: str = "sine") -> Any:
    """The compiled whole-step kernel for a batch of ``n_envs`` swimmers of gait
    ``family`` (threaded from ``PARALLEL_MIN_BATCH`` swimmers on, like the surrogate's own
    batch kernel); the sine family's is today's kernel, the others' are in
    :mod:`swimenv.envs.family_kernels`.

    Call it as ``kernel(actions, speed, target, kp, ttab, tabs, mem, wake, pack, values,
    trace, obs, info)``:
    ``actions`` is the flat (width n,) action vector (any float dtype, unclipped), ``speed`` the
    backend's speeds (updated in place where the cycle is finite), ``target`` the targets,
    ``kp`` the task parameters followed by the surrogate's packed model, ``ttab``
    the cruise tables, ``tabs`` the surrogate's (2, n) phi2 and gamma tables, ``mem`` and
    ``wake`` its wake-memory coefficients (empty: quasi-steady) and state, ``pack`` the
    gait family (:func:`solver.laws.gait_laws.family_pack`; the sine kernel ignores it);
    ``values`` and
    ``trace`` receive the cycle (CycleBatch buffers), ``obs`` and ``info`` the outputs. It
    returns -1 (nothing done) if an action is NaN/inf, else the number of swimmers whose
    cycle is not finite.
    """
    if family == "sine":
        return _fused_parallel if n_envs >= PARALLEL_MIN_BATCH else _fused_serial
    from swimenv.envs import family_kernels  # (it builds on this module)

    if n_envs >= PARALLEL_MIN_BATCH:
        return family_kernels.family_parallel
    return family_kernels.family_serial


def model_args(task: Any, compiled: Any, target: np.ndarray) -> tuple:
    """The fused kernel's arguments after ``actions`` and before ``obs, info``:
    ``(speed, target, kp, ttab, tabs, mem, wake, pack, values, trace)`` of ``task`` (a
    SwimmerTask), the surrogate backend's ``compiled`` cycle and the env's ``target``
    buffer. ValueError for a gait family with the wake memory (fitted on sinusoids only)
    or a shape box outside the one the surrogate's gait laws cover."""
    family = task.config.family
    if family.name != "sine" and compiled.memory.size:
        raise ValueError(
            f"dynamics='wake_lag' (the wake memory) is fitted on sinusoids only; the "
            f"{family.name} gait runs on the surrogate with dynamics='quasi_steady'"
        )
    pack = family_pack(family)
    return (
        compiled.speed,
        target,
        np.concatenate([task.params, compiled.model]),
        task.tables,
        compiled.tabs,
        compiled.memory,
        compiled.wake,
        pack,
        compiled.batch.values,
        compiled.batch.speed_trace,
    )


#: Action dtypes with a precompiled entry point (:func:`entry_points`).
ACTION_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))


def entry_points(kernel, args: tuple) -> dict[np.dtype, Any]:
    """``kernel``'s compiled functions for a C-contiguous (2 n,) action of each dtype in
    ``ACTION_DTYPES`` followed by the fixed ``args``, keyed by dtype.

    Calling one skips numba's per-call type dispatch (~0.45 us of a ~2 us single-env
    kernel call): the caller must pass exactly those types (an aligned, C-contiguous 1-D
    action of that dtype and the same kinds of arrays as ``args``).
    """
    fixed = tuple(nb.typeof(a) for a in args)
    with compile_group("the surrogate step kernel", 10):  # both dtypes: one notice
        return {
            dt: kernel.compile((nb.typeof(np.zeros(2, dtype=dt)), *fixed)) for dt in ACTION_DTYPES
        }


#: Every this many steps the kernel not in use is timed once, to follow load changes.
PROBE_EVERY = 32
#: Weight of the newest timing in a kernel's running mean step time.
TIMING_WEIGHT = 0.25


class KernelChooser:
    """Runs the serial or the threaded fused kernel, whichever steps the batch faster.

    On idle cores the threaded kernel is ~2x faster from ``PARALLEL_MIN_BATCH`` swimmers
    on; on a shared machine a parallel region waits for a descheduled worker and was
    measured 4x *slower* than the serial loop (1024 swimmers, 2 busy cores: 0.16 vs
    0.7 M env-steps/s). Both give the same numbers (rows are independent), so the chooser
    times them: a running mean per kernel, the other one re-timed every ``PROBE_EVERY``
    calls. Below ``PARALLEL_MIN_BATCH`` it always runs the serial kernel, untimed.
    """

    def __init__(self, n_envs: int, family: str = "sine") -> None:
        if family == "sine":
            self.kernels = (_fused_serial, _fused_parallel)
        else:
            from swimenv.envs import family_kernels  # (it builds on this module)

            self.kernels = (family_kernels.family_serial, family_kernels.family_parallel)
        self._serial = self.kernels[0]
        self.timed = n_envs >= PARALLEL_MIN_BATCH
        self.mean = [0.0, 0.0]
        self.best = 0
        self.calls = 0

    def __call__(self, *args) -> int:
        """Run one kernel on ``args`` (see :func:`fused_kernel`) and return its result."""
        if not self.timed:
            return self._serial(*args)
        self.calls += 1
        # first calls time both kernels, the serial one first (on a fresh install it
        # compiles the cycle in half the time of the threaded kernel, which then reuses
        # it: the first step comes sooner); later the other one every PROBE_EVERY calls
        which = self.calls - 1 if self.calls <= 2 else self.best
        if self.calls > 2 and self.calls % PROBE_EVERY == 0:
            which = 1 - self.best
        start = time.perf_counter()
        bad = self.kernels[which](*args)
        elapsed = time.perf_counter() - start
        old = self.mean[which]
        self.mean[which] = elapsed if old == 0.0 else old + TIMING_WEIGHT * (elapsed - old)
        if self.calls >= 2:
            self.best = 0 if self.mean[0] <= self.mean[1] else 1
        return bad


# the fused kernels inline the surrogate (and through it the laws): recompile on their change
depend_on(
    globals(),
    solver.surrogate.model,
    solver.surrogate.integrator,
    solver.laws.scaling,
    solver.nondim,
    solver.surrogate.wake_memory,
)
