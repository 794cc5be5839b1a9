"""The unsteady self-propelled panel method: :class:`Swimmer`, one time step at a time.

A rigid NACA 00xx rectangular wing pitches about its leading edge and swims in -x. The
body-frame matrices are built and LU-factored once (:class:`solver.panel.body.BodySystem`);
the attached Kutta panel is fixed in the body frame (length ``te_factor U dt`` along the
chord line), so its coupling is a rank-``n_span`` Woodbury update reused every step and
rebuilt only when U dt drifts by more than a factor 2. Each :meth:`Swimmer.step` runs four
phases:

**solve** (sources from the kinematic onset, wake potential at the collocation points,
doublets by one product with the precomputed inverse), **loads** (unsteady Bernoulli at
fixed body points with BDF2 d mu/dt, forces, pitching power), **roll-up** (velocity of the
free wake vertices, Krasny core) and **advance** (speed and position, shedding and far-wake
lumping of :mod:`solver.panel.wake`). Whole cycles: :mod:`solver.panel.cycles`; file
output: step callbacks (:mod:`solver.panel.io`) reading the public :meth:`Swimmer.state`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from solver import validate
from solver.compile_notice import compile_group
from solver.nondim import NU_WATER, mass_from_ratio
from solver.panel import cycles
from solver.panel.body import BodySystem, default_kutta, kutta_operator, matvec
from solver.panel.friction import strip_loops
from solver.panel.geometry import naca00_half_thickness, wing_mesh
from solver.panel.io import VTKOutput
from solver.panel.kinematics import PitchSchedule, bdf2_derivative, rotation_z
from solver.panel.near_wake import attached_columns, strip_coupling
from solver.panel.numerics import Numerics
from solver.panel.state import SwimmerState
from solver.panel.velocity import body_velocity
from solver.panel.viscous import ViscousModel, viscous_loads
from solver.panel.wake import Wake, doublet_potential, vortex_velocity

__all__ = ["KUTTA_CYCLE_TOL", "RUNAWAY_FACTOR", "SimulationError", "StepCallback", "Swimmer"]

#: Rebuild the Kutta coupling when U dt drifts outside this factor of the panel's design.
_KUTTA_DRIFT = 2.0
#: At the start of every cycle the Kutta panel is resized to te_factor U dt when it is off
#: by more than this fraction. Without it the panel kept the length of the first cycle, so
#: the state a gait settles to depended on the gaits played before it (found in the BEM
#: transfer study: the same gait cruised 2.9 % faster after a cycle at another frequency;
#: tests/test_bem_unsteady.py::test_cruise_does_not_depend_on_the_gaits_played_before).
#: A rebuild costs one rank-n_span Woodbury update, a few ms per cycle.
KUTTA_CYCLE_TOL = 0.01
#: Runaway detector: speed above this many times max(cycle-start speed, peak TE speed).
RUNAWAY_FACTOR = 10.0
#: Swimming modes: the paper's self-propelled dynamics, or a held speed (the experiments).
MODES = ("self_propelled", "fixed_velocity")

#: A step callback: called as ``fn(swimmer, record)`` after every :meth:`Swimmer.step`.
StepCallback = Callable[["Swimmer", dict], None]


class SimulationError(RuntimeError):
    """The unsteady BEM hit a failure (non-finite values, wake through the body, reversed
    or runaway speed).

    ``cause`` names the failure and ``step`` the time-step index where it was detected.
    """

    def __init__(self, cause: str, step: int) -> None:
        super().__init__(f"{cause} at step {step}")
        self.cause = cause
        self.step = step


class _Pose(NamedTuple):
    """Body pose at one time: pitch, pitch rate, rotation (body -> inertial), leading edge."""

    theta: float
    rate: float
    rot: np.ndarray
    xle: np.ndarray


class _Loads(NamedTuple):
    """Output of the loads phase: forces [N], power [W], pressure and surface velocity."""

    thrust: float
    lift: float
    power: float
    drag: float
    dp: np.ndarray
    q: np.ndarray
    extra: dict  # the drag model's step entries (friction, rod, separation)


class Swimmer(VTKOutput):
    """Unsteady 3D BEM of a rigid NACA 00xx rectangular wing pitching about its leading edge.

    Problem: ``aspect_ratio`` AR, ``lighthill`` Li (virtual-body drag
    D = 1/2 rho Li S_p U^2), ``mass_ratio`` m* (M = m* rho S_p c), ``chord`` c [m],
    ``density`` rho [kg/m^3], ``thickness`` t/c. ``mode="self_propelled"`` integrates
    U^{n+1} = U^n + F_x^n dt/M, x^{n+1} = x^n + (U^{n+1} + U^n) dt/2 with F_x = thrust -
    drag, from ``initial_speed`` (needed before the first cycle, e.g.
    ``solver.laws.cruise.start_speed``); ``mode="fixed_velocity"`` holds U = ``speed``. The
    swimmer moves in -x; thrust is the pressure force on -x; power is the rate of work of
    the pressure on the fluid by the pitching motion, sum_k (p_k - p_inf) A_k n_k .
    (omega x r_k). ``drag_model`` "virtual_body" (that D, default), "skin_friction" (the
    wing's boundary layer, kinematic ``viscosity``) or "both", plus a rod of
    ``rod_diameter`` x ``rod_length`` when given, the boundary layer's ``transition``,
    ``n_crit``, ``turbulent_closure`` and ``laminar_separation`` (:mod:`solver.panel.viscous`).

    Numerics: a :class:`Numerics` (``numerics=``) and/or its fields as keywords
    (``Swimmer(2.0, 0.1, resolution="coarse", steps_per_cycle=30)``); keywords override
    the fields of ``numerics``. No default mesh: without ``numerics``, ``resolution`` is
    required (a mesh preset runs its table steps unless ``steps_per_cycle`` is given; the
    default pair ``rl`` is :func:`solver.bem.make_swimmer`'s). Drive it with :meth:`step`
    after :meth:`set_schedule`, or by whole periods with :meth:`run_cycle` /
    :meth:`run_to_cruise`. :meth:`state` is the public read-only view;
    :meth:`add_step_callback` hooks per-step output (VTK).
    """

    def __init__(
        self,
        aspect_ratio: float,
        lighthill: float,
        mass_ratio: float = 1.0,
        chord: float = 0.1,
        *,
        mode: str = "self_propelled",
        speed: float | None = None,
        initial_speed: float | None = None,
        density: float = 1000.0,
        thickness: float = 0.12,
        drag_model: str = "virtual_body",
        viscosity: float = NU_WATER,
        rod_diameter: float | None = None,
        rod_length: float | None = None,
        transition: str = "e_n",
        n_crit: float = 9.0,
        turbulent_closure: str = "green",
        laminar_separation: str = "stop",
        numerics: Numerics | None = None,
        **numerics_kwargs: Any,
    ) -> None:
        self.mode = validate.one_of("mode", mode, MODES)
        self.aspect_ratio = validate.positive("aspect_ratio", aspect_ratio)
        self.lighthill = validate.non_negative("lighthill", lighthill)
        self.mass_ratio = validate.positive("mass_ratio", mass_ratio)
        self.chord = validate.positive("chord", chord)
        self.density = validate.positive("density", density)
        if mode == "fixed_velocity" and speed is None:
            raise ValueError("fixed_velocity mode needs a positive speed")
        speed = validate.optional(validate.positive, "speed", speed)
        initial_speed = validate.optional(validate.positive, "initial_speed", initial_speed)
        self.viscous = ViscousModel(drag_model, viscosity, rod_diameter, rod_length, transition,
                                    n_crit, turbulent_closure, laminar_separation)  # fmt: skip
        kw = numerics_kwargs  # without numerics=, the keywords alone (a preset's table steps)
        self.numerics = Numerics(**kw) if numerics is None else dataclasses.replace(numerics, **kw)
        self.wake_params = self.numerics.wake_params(self.chord)
        with compile_group("the panel method's kernels", 30):  # compiled at first use
            self._build_body(validate.in_range("thickness", thickness, 0.0, 1.0, hi_closed=False))
        self._reset_motion(speed if mode == "fixed_velocity" else initial_speed)
        self._step_callbacks: list[StepCallback] = []
        self._vtk_callback: StepCallback | None = None

    # -- set-up -------------------------------------------------------------------------
    def _build_body(self, thickness: float) -> None:
        """Mesh, factored body system, Kutta operator and the body-frame source basis."""
        num = self.numerics
        self.mesh = wing_mesh(self.aspect_ratio, num.resolution, self.chord, thickness)
        self.system = BodySystem.from_mesh(self.mesh, far_factor=num.far_factor)
        self.kutta_condition = default_kutta(self.mesh) if num.kutta is None else num.kutta
        self._kutta_et = kutta_operator(self.mesh, self.kutta_condition)
        self.span = self.mesh.info["span"]
        self.s_p = self.span * self.chord
        self.mass = mass_from_ratio(self.mass_ratio, self.density, self.s_p, self.chord)
        self._te_b = self.mesh.vertices[self.mesh.te_vertices]
        res = self.mesh.info["resolution"]
        self.strip_loops = strip_loops(res.n_chord, res.n_span)  # for the boundary layer
        cen = self.mesh.centroids
        # omega x r per unit pitch rate (omega along +z)
        self._omega_cross_r = np.column_stack([-cen[:, 1], cen[:, 0], np.zeros(cen.shape[0])])
        nrm = self.mesh.normals
        # sigma = -n . V_onset = B (-U rot[0], omega)
        self._sigma_basis = np.column_stack([nrm, np.einsum("pk,pk->p", nrm, self._omega_cross_r)])
        self._ainv = None
        self._src_solution = None

    def _reset_motion(self, speed: float | None) -> None:
        """Time, position, speed, wake and the last solution at rest at t = 0."""
        n_panels = self.mesh.n_panels
        self.U = speed
        self.x = self.t = 0.0
        self.step_index = self.cycle_index = 0
        self.dt: float | None = None
        self.schedule: PitchSchedule | None = None
        self._kutta = self._te_len = None  # attached-panel coupling, built at the first step
        self._hist: list = []  # (t, mu) of the last two steps, for d mu / dt
        self._cycle_ref_speed = np.inf  # runaway reference, set by start_cycle
        self.wake: Wake | None = None
        self.mu, self.sigma, self.cp = (np.zeros(n_panels) for _ in range(3))
        self.velocity = np.zeros((n_panels, 3))
        self.theta = 0.0

    @property
    def steps_per_cycle(self) -> int:
        """Time steps per pitching period (``numerics.steps_per_cycle``)."""
        return int(self.numerics.steps_per_cycle)

    def set_schedule(self, schedule: PitchSchedule, dt: float) -> None:
        """Use pitch ``schedule`` (a :class:`solver.panel.kinematics.PitchSchedule`) with step dt.

        For arbitrary schedules driven by :meth:`step`; :meth:`run_cycle` sets its own.
        """
        self.dt = validate.positive("dt", dt)
        self.schedule = schedule

    def start_cycle(self, schedule: PitchSchedule, dt: float, reference_speed: float) -> None:
        """Set the schedule of a new period and resize the Kutta panel to its U dt.

        The attached panel is rebuilt when its length is off ``te_factor U dt`` by more than
        :data:`KUTTA_CYCLE_TOL` (so a gait's cruise does not depend on the gaits before it);
        ``reference_speed`` [m/s] is the runaway detector's scale for this period.
        """
        self.set_schedule(schedule, dt)
        if self._te_len is not None:
            design = self.numerics.te_factor * self.U * self.dt
            if abs(design / self._te_len - 1.0) > KUTTA_CYCLE_TOL:
                self._kutta = None  # rebuilt by _ensure_kutta at the first step
        self._cycle_ref_speed = float(reference_speed)

    def _ensure_kutta(self) -> None:
        """(Re)build the Woodbury Kutta coupling when U dt left the design range."""
        target = self.numerics.te_factor * self.U * self.dt
        if self._kutta is not None and 1 / _KUTTA_DRIFT < target / self._te_len < _KUTTA_DRIFT:
            return
        self._te_len = target
        w = attached_columns(self.system, target, self.wake_params)
        # dense (D + W E^T)^-1: one gemv per step (BodySystem.kutta_inverse)
        self._kutta, self._ainv = self.system.kutta_inverse(w, self._kutta_et)
        self._src_solution = self._ainv @ (self.system.smat @ self._sigma_basis)

    def _body_rows(self, theta: float, x: float) -> tuple[np.ndarray, np.ndarray]:
        """Trailing-edge and Kutta far-edge vertex rows in the inertial frame."""
        rot = rotation_z(theta)
        xle = np.array([-x, 0.0, 0.0])
        te = xle + self._te_b @ rot.T
        far = te + self._te_len * rot[:, 0]
        return te, far

    # -- one time step ------------------------------------------------------------------
    def step(self) -> dict:
        """Advance one time step; returns the step record (t, theta, U, thrust, drag, power...).

        Solves the body at the current time, computes pressures and forces, rolls up and
        sheds the wake, then integrates the swimming speed; then calls the step callbacks.
        Raises :class:`SimulationError` on non-finite values, wake vertices inside the body
        or a runaway speed.
        """
        with compile_group("the panel method's kernels", 30):  # (one notice for all)
            return self._step()

    def _step(self) -> dict:
        if self.schedule is None or self.dt is None:
            raise RuntimeError("no pitch schedule: call run_cycle or set_schedule first")
        if self.U is None:
            raise RuntimeError(
                "no speed: pass initial_speed= (e.g. solver.laws.cruise.start_speed)"
            )
        self._ensure_kutta()
        n = self.step_index
        pose = self._pose(self.t, self.x)
        self._place_wake(pose)
        von, sigma, mu = self._solve(pose, n)
        loads = self._loads(pose, von, mu, n)
        self.mu, self.sigma, self.theta = mu, sigma, pose.theta
        self.cp = loads.dp / (0.5 * self.density * self.U * self.U)
        self.velocity = loads.q @ pose.rot.T  # relative to the body, inertial components
        v = self._rollup(pose, sigma, mu, n)
        rec = self._advance(pose, loads, v, n)
        for fn in list(self._step_callbacks):
            fn(self, rec)
        return rec

    def _pose(self, t: float, x: float) -> _Pose:
        """Pitch, pitch rate, rotation and leading-edge position at time ``t``."""
        th = float(self.schedule.theta(t))
        om = float(self.schedule.rate(t))
        return _Pose(th, om, rotation_z(th), np.array([-x, 0.0, 0.0]))

    def _place_wake(self, pose: _Pose) -> None:
        """Create the wake at the first step, else move its body rows to the current pose."""
        rows = self._body_rows(pose.theta, self.x)
        if self.wake is None:
            self.wake = Wake(*rows, self.wake_params)
        else:
            self.wake.set_body_rows(*rows)

    def _solve(self, pose: _Pose, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Solve phase: kinematic onset (np, 3), sources and doublets; sets the Kutta mu."""
        mesh, wake, U, rot = self.mesh, self.wake, self.U, pose.rot
        # kinematic onset (fluid relative to the panel, body components)
        von = (U * rot[0])[None, :] - pose.rate * self._omega_cross_r
        # sigma = B c with B = [n_x, n_y, n_z, n.(omega x r)] (body frame, fixed), so the
        # source part of the solution is the precomputed (D + W E^T)^-1 S B times c
        coef = np.array([-U * rot[0, 0], -U * rot[0, 1], -U * rot[0, 2], pose.rate])
        sigma = self._sigma_basis @ coef
        if wake.linear:  # the attached strip ends on a material row: coupled every step
            self._kutta, self._ainv, self._src_solution = strip_coupling(self, pose)
        mu = -matvec(self._src_solution, coef)
        if wake.n_rows > 1:
            cen_i = pose.xle + mesh.centroids @ rot.T
            far = self.numerics.wake_far_factor
            wpot = doublet_potential(cen_i, *wake.shed_quads(), far)
            mu -= matvec(self._ainv, wpot)
        if not np.all(np.isfinite(mu)):
            raise SimulationError("non-finite doublet strengths", n)
        wake.mu[0] = matvec(self._kutta_et, mu)
        return von, sigma, mu

    def _loads(self, pose: _Pose, von: np.ndarray, mu: np.ndarray, n: int) -> _Loads:
        """Loads phase: unsteady Bernoulli pressure, forces, pitching power and body drag."""
        mesh, U = self.mesh, self.U
        # unsteady Bernoulli at fixed body points: p - p_inf = rho (|V_on|^2/2 - |Q|^2/2
        # - d mu/dt), Q the total velocity relative to the body (tangential)
        q = von - np.einsum("pk,pk->p", von, mesh.normals)[:, None] * mesh.normals
        q += mesh.surface_gradient(mu)
        dmu = self._dmu_dt(self.t, mu)
        dp = self.density * (
            0.5 * np.einsum("pk,pk->p", von, von) - 0.5 * np.einsum("pk,pk->p", q, q) - dmu
        )
        fa = dp * mesh.areas
        force_b = -(fa @ mesh.normals)  # on the body
        force = pose.rot @ force_b
        thrust = -float(force[0])
        lift = float(force[1])
        power = pose.rate * float(fa @ np.einsum("pk,pk->p", mesh.normals, self._omega_cross_r))
        drag, viscous_power, extra = viscous_loads(self, pose, q, U)
        power += viscous_power
        if not (np.isfinite(thrust) and np.isfinite(power) and np.isfinite(drag)):
            raise SimulationError("non-finite forces", n)
        return _Loads(thrust, lift, power, drag, dp, q, extra)

    def _rollup(self, pose: _Pose, sigma: np.ndarray, mu: np.ndarray, n: int) -> np.ndarray:
        """Roll-up phase: velocity (n_free * (n_span + 1), 3) of the free wake vertex rows.

        The free rows (the Kutta far edge first) move with the local perturbation velocity
        (fluid at rest at infinity in the inertial frame).
        """
        wake, wp = self.wake, self.wake_params
        nf = wake.n_free_vertex_rows()
        pts = wake.grid[1 : 1 + nf].reshape(-1, 3)
        pb = (pts - pose.xle) @ pose.rot  # body-frame coordinates
        self._check_wake_inside(pb, n)
        # body sources and doublets in one pass; beyond wake_far_factor panel diameters
        # a point source + point dipole per panel (the ring's far field)
        far = self.numerics.wake_far_factor
        v_b = body_velocity(pb, self.system.panels, sigma, mu, far, wp.core)
        a, b, g, _ = wake.segments()
        v = v_b @ pose.rot.T + vortex_velocity(pts, a, b, g, wp.core, wp.single)
        if not np.all(np.isfinite(v)):
            raise SimulationError("non-finite wake velocity", n)
        return v

    def _advance(self, pose: _Pose, loads: _Loads, v: np.ndarray, n: int) -> dict:
        """Advance phase: body dynamics (paper eqs. 4.1-4.2), then shedding at the new pose."""
        t, dt, U = self.t, self.dt, self.U
        if self.mode == "self_propelled":
            u_new = U + (loads.thrust - loads.drag) / self.mass * dt
        else:
            u_new = U
        x_new = self.x + 0.5 * (u_new + U) * dt
        t_new = t + dt
        te, far = self._body_rows(float(self.schedule.theta(t_new)), x_new)
        nf = v.shape[0] // te.shape[0]
        self.wake.shed((v * dt).reshape(nf, te.shape[0], 3), te, far)
        rec = {
            "step": n,
            "t": t,
            "theta": pose.theta,
            "speed": U,
            "x": self.x,
            "thrust": loads.thrust,
            "drag": loads.drag,
            "power": loads.power,
            "lift": loads.lift,
            **loads.extra,
        }
        self.U, self.x, self.t = u_new, x_new, t_new
        self.step_index += 1
        self._check_speed(n)
        return rec

    def _dmu_dt(self, t: float, mu: np.ndarray) -> np.ndarray:
        """d mu/dt at fixed body points (BDF2, :func:`bdf2_derivative`); keeps two steps."""
        d = bdf2_derivative(self._hist, t, mu)
        self._hist = [*self._hist[-1:], (t, mu)]
        return d

    def _check_wake_inside(self, pb: np.ndarray, n: int) -> None:
        """SimulationError if a wake vertex (body frame ``pb``) lies inside the wing."""
        c = self.chord
        box = (pb[:, 0] > 0) & (pb[:, 0] < c) & (np.abs(pb[:, 2]) < 0.5 * self.span)
        if np.any(box):
            xb = pb[box, 0] / c
            yt = c * naca00_half_thickness(xb, self.mesh.info["thickness"])
            if np.any(np.abs(pb[box, 1]) < yt):
                raise SimulationError("wake panels crossed the body", n)

    def _check_speed(self, n: int) -> None:
        """SimulationError on a non-finite, reversed (U <= 0) or runaway swimming speed.

        The three are told apart: a speed that reaches zero or turns negative (the swimmer
        stalls or is pushed backwards; the panel method's wake model assumes forward
        motion) is "swimming speed reversed", one above ``RUNAWAY_FACTOR`` times the
        cycle's reference speed is "runaway".
        """
        u = self.U
        if not np.isfinite(u):
            raise SimulationError("non-finite swimming speed", n)
        if u <= 0:
            raise SimulationError(f"swimming speed reversed (U = {u:.6g} m/s <= 0)", n)
        ref = max(self._cycle_ref_speed, 1e-300)  # guard against a zero reference
        if u > RUNAWAY_FACTOR * ref:
            raise SimulationError(f"runaway swimming speed U = {u:.6g} m/s", n)

    def shift_speed(self, du: float) -> None:
        """Jump U by ``du`` [m/s] between cycles without an added-mass impulse.

        The mu history used by d mu/dt is shifted by the linear response of the body to the
        onset change at each stored time, so the next steps see no spurious d mu/dt.
        """
        new_hist = []
        for t, m in self._hist:
            rot = rotation_z(float(self.schedule.theta(t)))
            dsig = -du * (self.mesh.normals @ rot[0])
            new_hist.append((t, m + self.system.solve(-(self.system.smat @ dsig), self._kutta)))
        self._hist = new_hist
        self.U += du

    # -- cycles (solver.panel.cycles) ---------------------------------------------------
    def run_cycle(self, *args: Any, **kwargs: Any) -> cycles.CycleStats:
        """One pitching period at gait (f, A*[, schedule]) or of ``gait=`` (a
        :class:`solver.gait.Gait`): the arguments of :func:`solver.panel.cycles.run_cycle`."""
        return cycles.run_cycle(self, *args, **kwargs)

    def run_to_cruise(
        self,
        frequency: float,
        amplitude: float,
        tol: float = cycles.CRUISE_TOL,
        max_cycles: int = cycles.CRUISE_MAX_CYCLES,
        accelerate: bool = True,
        progress: bool = True,
    ) -> cycles.CruiseResult:
        """Cycles until |C_T,net| <= ``tol``: see :func:`solver.panel.cycles.run_to_cruise`."""
        return cycles.run_to_cruise(
            self, frequency, amplitude, tol, max_cycles, accelerate, progress
        )

    # -- state, callbacks and output ----------------------------------------------------
    def state(self) -> SwimmerState:
        """Read-only snapshot of the current state (see :class:`SwimmerState` for shapes)."""
        th = float(self.schedule.theta(self.t)) if self.schedule is not None else 0.0
        body = np.array([-self.x, 0.0, 0.0]) + self.mesh.vertices @ rotation_z(th).T
        ns = self._te_b.shape[0]  # n_span + 1 trailing-edge vertices
        no_wake = self.wake is None
        return SwimmerState.capture(
            t=float(self.t),
            step_index=int(self.step_index),
            theta=th,
            x=float(self.x),
            U=None if self.U is None else float(self.U),
            body_vertices=body,
            panels=self.mesh.panels,
            mu=self.mu,
            sigma=self.sigma,
            cp=self.cp,
            velocity=self.velocity,
            wake_vertices=np.zeros((0, ns, 3)) if no_wake else self.wake.grid,
            wake_mu=np.zeros((0, ns - 1)) if no_wake else self.wake.mu,
        )

    def add_step_callback(self, fn: StepCallback) -> None:
        """Call ``fn(swimmer, record)`` after every :meth:`step` (in the order added)."""
        self._step_callbacks.append(fn)

    def remove_step_callback(self, fn: StepCallback) -> None:
        """Stop calling ``fn`` (ValueError if it was not added)."""
        self._step_callbacks.remove(fn)

    def circulation(self) -> tuple[np.ndarray, np.ndarray]:
        """Bound (mu_upper - mu_lower at the TE) and shed wake circulation per strip.

        Kelvin's theorem for the whole flow: their sum vanishes for every strip.
        """
        bound = self._kutta_et @ self.mu
        if self.wake is None:
            return bound, np.zeros_like(bound)
        return bound, self.wake.circulation()
