"""Unsteady BEM speed benchmark -> bem_speed.json (figures, not tests; see --out).

Parts (select with --parts, default all):

* ``ptera``: side by side with PteraSoftware (optional benchmark dependency, ``pip install
  pterasoftware``): the same AR 2 rectangular wing pitching about its leading edge, 20
  spanwise x 40 chordwise panels (per side for us: our closed thick body has 2x40x20 + caps;
  PteraSoftware is a thin ring-vortex lattice), 50 steps per cycle, 4 cycles, free wake.
* ``cruise``: a paper-resolution self-propelled run to cruise (AR 2, A* 0.4, Li 0.1, 1 Hz,
  50 steps per cycle): wall time, cycles, time per step.
* ``wake``: time per step against wake length, with and without lumping (coarse preset).
* ``kernels``: Biot-Savart and wake-potential throughput against the DGEMM rate measured
  in the same run.
* ``env``: the environment's figure, its default BEM numerics (the extrapolated ``rl``
  preset: two levels, 15 + 20 steps per env cycle), self-propelled, after 10 cycles (the
  wake at its lumped size): cycles per second with 1 and 2 numba
  threads (under oversubscription one thread is faster: a parallel region then waits for
  a descheduled worker).
* ``env_processes``: the registered env through ``gym.make_vec(..., backend="bem",
  vectorization_mode="async")`` with 1 and 2 worker processes (one env each, numba on one
  thread per worker), the same gait and start as ``env``: total env cycles per second
  across the envs (median over batched steps after a warm-up), at ``--processes-resolution``
  and ``--processes-steps-per-cycle`` (default rl, its own 20).

Run: ``python benchmarks/bench_bem_speed.py [--parts kernels,env,env_processes,wake,cruise,ptera]
[--threads 1]``.
The machine has 2 shared cores: timings are medians of repeats where cheap.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
from outputs import add_out_argument

from solver.bem import Swimmer

CHORD, AR, AMP, FREQ, LI = 0.1, 2.0, 0.4, 1.0, 0.1


def _ptera(n_steps: int, steps: int, speed: float) -> dict:
    """PteraSoftware free-wake run of ``n_steps`` steps of the pitching AR 2 wing.

    ``steps`` per cycle; returns the wall time of ``solver.run`` and the version.
    """
    import importlib.metadata as md

    import pterasoftware as ps

    theta0 = float(np.rad2deg(np.arcsin(AMP / 2)))
    span = AR * CHORD
    xs = [
        ps.geometry.wing_cross_section.WingCrossSection(
            airfoil=ps.geometry.airfoil.Airfoil(name="naca0012"),
            num_spanwise_panels=20 if i == 0 else None,
            chord=CHORD,
            Lp_Wcsp_Lpp=(0.0, span if i else 0.0, 0.0),
            spanwise_spacing="uniform" if i == 0 else None,
        )
        for i in range(2)
    ]
    wing = ps.geometry.wing.Wing(
        wing_cross_sections=xs, num_chordwise_panels=40, chordwise_spacing="cosine"
    )
    plane = ps.geometry.airplane.Airplane(wings=[wing], c_ref=CHORD, b_ref=span)
    xs_mov = [ps.movements.wing_cross_section_movement.WingCrossSectionMovement(x) for x in xs]
    wmov = ps.movements.wing_movement.WingMovement(
        base_wing=wing,
        wing_cross_section_movements=xs_mov,
        ampAngles_Gs_to_Wn_ixyz=(0.0, theta0, 0.0),
        periodAngles_Gs_to_Wn_ixyz=(0.0, 1.0 / FREQ, 0.0),
    )
    amov = ps.movements.airplane_movement.AirplaneMovement(plane, [wmov])
    op = ps.operating_point.OperatingPoint(rho=1000.0, vCg__E=speed, alpha=0.0)
    opm = ps.movements.operating_point_movement.OperatingPointMovement(op)
    mov = ps.movements.movement.Movement(
        [amov], opm, delta_time=1.0 / (FREQ * steps), num_steps=n_steps
    )
    prob = ps.problems.UnsteadyProblem(movement=mov)
    solver = ps.unsteady_ring_vortex_lattice_method.UnsteadyRingVortexLatticeMethodSolver(prob)
    t0 = time.perf_counter()
    solver.run(prescribed_wake=False, calculate_streamlines=False, show_progress=False)
    return {"version": md.version("pterasoftware"), "wall_s": time.perf_counter() - t0}


def part_ptera(n_cycles: int = 4, steps: int = 50, ptera_steps: tuple = (200,)) -> dict:
    """Both codes, same wing and time step, free wake (no lumping on our side).

    Ours runs the full ``n_cycles``. PteraSoftware runs ``ptera_steps`` steps (default the
    full run: the ratio is then measured) after a short warm-up (its numba compilation excluded
    as ours is); its time for the full run is extrapolated (a) linearly in the number of
    steps from the longest partial run, a lower bound since its cost per step grows with
    the wake, and (b) by a quadratic fit t = a n + b n^2 through the partial runs (cost per
    step linear in wake length). The ratio is reported for both.
    """
    from solver.panel.geometry import Resolution

    speed = FREQ * CHORD / 1.0  # k = 1
    res = Resolution(40, 20, 4)
    kw = dict(resolution=res, steps_per_cycle=steps, mode="fixed_velocity", speed=speed,
              free_wake_cycles=None)  # fmt: skip
    import numba

    w = Swimmer(AR, 0.0, **kw)
    w.run_cycle(FREQ, AMP)  # numba warm-up is part of neither timing: rebuild
    n_total = n_cycles * steps
    threads = sorted({1, numba.config.NUMBA_NUM_THREADS})
    out = {"cycles": n_cycles, "steps_per_cycle": steps, "total_steps": n_total, "ours": {}}
    for nt in threads:  # ours on one thread and on all cores
        numba.set_num_threads(nt)
        t0 = time.perf_counter()
        sw = Swimmer(AR, 0.0, **kw)
        per_cycle = []
        for _ in range(n_cycles):
            t1 = time.perf_counter()
            st = sw.run_cycle(FREQ, AMP)
            per_cycle.append(time.perf_counter() - t1)
        out["ours"][f"threads_{nt}"] = {"wall_s": time.perf_counter() - t0,
                                        "cycle_wall_s": per_cycle, "C_T": st.C_T}  # fmt: skip
        print(f"  ours, {nt} thread(s): {out['ours'][f'threads_{nt}']['wall_s']:.1f} s", flush=True)
    out.update(ours_panels=sw.mesh.n_panels, ours_wake_panels=sw.wake.n_panels)
    ours = min(v["wall_s"] for v in out["ours"].values())
    out["ours_wall_s"] = ours
    try:
        _ptera(3, steps, speed)  # warm-up (numba compilation)
        runs = []
        for n in ptera_steps:
            p = _ptera(int(n), steps, speed)
            runs.append((int(n), p["wall_s"]))
            print("  ptera", n, "steps", f"{p['wall_s']:.1f} s", flush=True)
        out.update(ptera_version=p["version"], ptera_runs_steps_wall_s=runs)
        full = [t for n, t in runs if n == n_total]
        if full:  # measured, no extrapolation
            note = ("both codes ran the full run in this process, one after the other. "
                    "PteraSoftware is a thin ring-vortex lattice (20 x 40 panels); ours the "
                    "closed thick body (2 x 40 x 20 + caps).")  # fmt: skip
            out.update(ptera_wall_s=full[0], ratio=full[0] / ours, note=note,
                       ratio_per_threads={k: full[0] / v["wall_s"]
                                          for k, v in out["ours"].items()})  # fmt: skip
        else:
            n_arr = np.array([r[0] for r in runs], float)
            t_arr = np.array([r[1] for r in runs])
            lin = t_arr[-1] * n_total / n_arr[-1]
            coef = np.linalg.lstsq(np.column_stack([n_arr, n_arr**2]), t_arr, rcond=None)[0]
            quad = float(coef[0] * n_total + coef[1] * n_total**2)
            out.update(ptera_wall_s_linear_extrapolation=lin, ptera_wall_s_quadratic_fit=quad,
                       ratio_linear=lin / ours, ratio_quadratic=quad / ours,
                       note="PteraSoftware ran only the listed step counts; its full-run "
                            "time is extrapolated (linear: lower bound; quadratic: cost per "
                            "step linear in wake length). PteraSoftware is a thin ring-vortex "
                            "lattice (20 x 40 panels); ours the closed thick body (2 x 40 x "
                            "20 + caps).")  # fmt: skip
    except Exception as e:  # optional dependency: report why it did not run
        out["ptera_error"] = f"{type(e).__name__}: {e}"
    return out


def part_cruise(steps: int = 50) -> dict:
    """Paper-resolution self-propelled run to cruise."""
    from solver.laws.cruise import start_speed

    sw = Swimmer(AR, LI, resolution="paper", steps_per_cycle=steps,
                 initial_speed=start_speed(AR, AMP, LI, FREQ, CHORD))  # fmt: skip
    t0 = time.perf_counter()
    r = sw.run_to_cruise(FREQ, AMP, tol=1e-5, max_cycles=40, progress=False)
    wall = time.perf_counter() - t0
    n = r.cycles * steps
    from solver.laws.cruise import cruise

    law = cruise(AR, AMP, LI)  # the paper's NUMERICAL coefficients
    st = r.stats
    return {"wall_s": wall, "cycles": r.cycles, "converged": r.converged,
            "time_per_step_s": wall / n, "speed": st.speed, "C_T_net": st.C_T_net,
            "power": st.power, "C_T": st.C_T, "C_P": st.C_P, "k": st.k,
            "panels": sw.mesh.n_panels,
            "resolution": repr(sw.mesh.info["resolution"]), "kutta": sw.kutta_condition,
            "surrogate_numerical": {"speed": law.speed(FREQ, CHORD), "C_P": law.C_P,
                                    "k": law.k}}  # fmt: skip


def part_env(resolution: str = "rl", warm: int = 10, repeats: int = 5) -> dict:
    """The env's default BEM numerics (``rl``), self-propelled: cycles per second (median)."""
    import numba

    from solver.bem import make_swimmer

    out = {"resolution": resolution}
    from solver.laws.cruise import start_speed

    sw = make_swimmer(AR, LI, resolution=resolution,
                      initial_speed=start_speed(AR, AMP, LI, FREQ, CHORD))  # fmt: skip
    steps = sw.steps_per_cycle
    n_levels = len(getattr(sw, "levels", [sw]))
    for _ in range(warm):
        sw.run_cycle(FREQ, AMP)
    base = numba.get_num_threads()
    for nt in sorted({1, numba.config.NUMBA_NUM_THREADS}):
        numba.set_num_threads(nt)
        t = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            sw.run_cycle(FREQ, AMP)
            t.append(time.perf_counter() - t0)
        med = float(np.median(t))
        out[f"threads_{nt}"] = {"cycles_per_s": 1.0 / med, "ms_per_step": 1e3 * med / steps,
                                "cycle_wall_s": t}  # fmt: skip
    numba.set_num_threads(base)
    levels = getattr(sw, "levels", [sw])
    out["levels"] = n_levels
    out["wake_panels"] = sum(lv.wake.n_panels for lv in levels)
    out["body_panels"] = sum(lv.mesh.n_panels for lv in levels)
    return out


def part_env_processes(
    resolution: str = "rl",
    steps_per_cycle: int | None = None,
    processes: tuple[int, ...] = (1, 2),
    warm: int = 10,
    repeats: int = 5,
) -> dict:
    """Env cycles per second of ``gym.make_vec(..., vectorization_mode="async")`` BEM envs.

    One env per worker process, each stepping the cruise gait (f 1 Hz, A* 0.4 through the
    env's action mapping) from the law's cruise speed, as ``part_env``; a batched step
    steps every env once. ``cycles_per_s`` = envs / median batched-step time after ``warm``
    steps. The workers start from a forkserver: this process may already have run the
    BEM's GNU OpenMP threads (another part), after which a forked worker could not.
    """
    import os

    import gymnasium as gym

    import swimenv
    from agents.baselines import gait_to_action
    from solver.laws.cruise import start_speed
    from swimenv.envs.config import make_config

    u0 = start_speed(AR, AMP, LI, FREQ, CHORD)
    kw = dict(backend="bem", aspect_ratio=AR, lighthill=LI, chord=CHORD, resolution=resolution,
              steps_per_cycle=steps_per_cycle, target_speed=u0, initial_speed=u0,
              bem_threads=1)  # fmt: skip
    out = {"resolution": str(resolution), "steps_per_cycle": steps_per_cycle,
           "warm_steps": warm, "repeats": repeats, "start_method": "forkserver",
           "load_average_at_start": os.getloadavg()}  # fmt: skip
    for n in processes:
        t0 = time.perf_counter()
        venv = gym.make_vec(swimenv.ENV_ID, num_envs=n, vectorization_mode="async",
                            vector_kwargs={"context": "forkserver"}, **kw)  # fmt: skip
        actions = np.tile(gait_to_action(make_config(dict(kw)), FREQ, AMP), (n, 1))
        try:
            venv.reset(seed=0)
            start_s = time.perf_counter() - t0  # worker start-up, imports, reset
            t1 = time.perf_counter()
            venv.step(actions)
            first_s = time.perf_counter() - t1  # includes loading the cached kernels
            for _ in range(warm - 1):
                venv.step(actions)
            t = []
            for _ in range(repeats):
                t1 = time.perf_counter()
                _, _, terminated, _, info = venv.step(actions)
                t.append(time.perf_counter() - t1)
            if terminated.any():
                raise RuntimeError(f"a BEM env failed: {info['failure']}")
        finally:
            venv.close()
        med = float(np.median(t))
        out[f"processes_{n}"] = {"cycles_per_s": n / med, "step_wall_s": t,
                                 "first_step_s": first_s, "start_s": start_s}  # fmt: skip
        print(f"  {n} process(es): {n / med:.2f} cycles/s", flush=True)
    out["load_average_after"] = os.getloadavg()
    return out


def part_wake(steps: int = 30, cycles: int = 12) -> dict:
    """Time per step against wake length, coarse preset, lumped and unlumped."""
    out = {}
    for name, kw in (("lumped", {}), ("unlumped", {"free_wake_cycles": None})):
        sw = Swimmer(AR, 0.0, resolution="coarse", steps_per_cycle=steps,
                     mode="fixed_velocity", speed=0.1, **kw)  # fmt: skip
        rows = []
        for _ in range(cycles):
            t0 = time.perf_counter()
            sw.run_cycle(FREQ, AMP)
            rows.append((sw.wake.n_panels, (time.perf_counter() - t0) / steps))
        out[name] = rows
    return out


def part_kernels() -> dict:
    """Biot-Savart and wake-potential throughput vs DGEMM, same run."""
    from solver.panel.wake import doublet_potential, vortex_velocity

    rng = np.random.default_rng(0)
    n = 1500
    a, b = rng.standard_normal((n, n)), rng.standard_normal((n, n))
    a @ b
    t = []
    for _ in range(5):
        t0 = time.perf_counter()
        a @ b
        t.append(time.perf_counter() - t0)
    dgemm = 2 * n**3 / np.median(t) / 1e9
    m, k = 3000, 6000
    pts = rng.uniform(0, 1, (m, 3))
    s, e = rng.uniform(0, 1, (k, 3)), rng.uniform(0, 1, (k, 3))
    g = rng.standard_normal(k)
    res = {"dgemm_gflops": dgemm}
    for single in (False, True):
        vortex_velocity(pts[:10], s, e, g, 0.01, single)
        t = []
        for _ in range(3):
            t0 = time.perf_counter()
            vortex_velocity(pts, s, e, g, 0.01, single)
            t.append(time.perf_counter() - t0)
        # ~60 flops per segment interaction (cross products, 2 sqrt, 2 div)
        rate = m * k / np.median(t)
        res["biot_savart_" + ("f32" if single else "f64") + "_M_per_s"] = rate / 1e6
        res["biot_savart_" + ("f32" if single else "f64") + "_vs_dgemm"] = 60 * rate / (dgemm * 1e9)
    q = rng.uniform(0, 1, (2000, 4, 3))
    q[:, :, 0] += np.arange(4) * 0.01
    mu = rng.standard_normal(2000)
    for name, ff in (("near", np.inf), ("far", 0.0)):
        doublet_potential(pts[:10], q, mu, ff)
        t = []
        for _ in range(3):
            t0 = time.perf_counter()
            doublet_potential(pts, q, mu, ff)
            t.append(time.perf_counter() - t0)
        res[f"wake_potential_{name}_M_per_s"] = m * 2000 / np.median(t) / 1e6
    # fused body source + dipole velocity, far field only (the wake points' usual case)
    from solver.panel.kernels import panel_data
    from solver.panel.velocity import body_velocity

    pd = panel_data(q)
    body_velocity(pts[:10] + 10.0, pd, mu, mu, 3.0, 0.01)
    t = []
    for _ in range(3):
        t0 = time.perf_counter()
        body_velocity(pts + 10.0, pd, mu, mu, 3.0, 0.01)
        t.append(time.perf_counter() - t0)
    res["body_velocity_far_M_per_s"] = m * 2000 / np.median(t) / 1e6
    return res


def build_parser() -> argparse.ArgumentParser:
    """The command line of this benchmark."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default="kernels,env,env_processes,wake,cruise,ptera")
    ap.add_argument("--ptera-cycles", type=int, default=4)
    ap.add_argument("--ptera-steps", default="200",
                    type=lambda v: tuple(int(x) for x in v.split(",")))  # fmt: skip
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default all)")
    ap.add_argument("--processes-resolution", default="rl",
                    help="BEM preset of the env_processes part")  # fmt: skip
    ap.add_argument("--processes-steps-per-cycle", type=int, default=None,
                    help="env_processes: BEM steps per cycle (None: its own)")  # fmt: skip
    ap.add_argument("--processes-warm", type=int, default=10,
                    help="env_processes: warm-up steps before timing")  # fmt: skip
    ap.add_argument("--processes-repeats", type=int, default=5,
                    help="env_processes: timed batched steps (median)")  # fmt: skip
    add_out_argument(ap, "bem_speed.json", what="result file (the parts run are merged into it)")
    return ap


def main(argv: list[str] | None = None) -> None:
    """Run the selected parts and merge them into the ``--out`` JSON."""
    args = build_parser().parse_args(argv)
    out = args.out
    import os

    import numba

    if args.threads:
        numba.set_num_threads(args.threads)
    data = json.loads(out.read_text()) if out.exists() else {}
    data["machine"] = {
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "numba_threads": numba.get_num_threads(),
        "load_average_at_start": os.getloadavg(),
        "note": "2 cores; the load average at the start counts other jobs (1 = one busy core)",
    }
    for part in args.parts.split(","):
        t0 = time.perf_counter()
        if part == "ptera":
            data[part] = part_ptera(args.ptera_cycles, ptera_steps=args.ptera_steps)
        elif part == "env_processes":
            data[part] = part_env_processes(args.processes_resolution,
                                            args.processes_steps_per_cycle,
                                            warm=args.processes_warm,
                                            repeats=args.processes_repeats)  # fmt: skip
        else:
            data[part] = globals()[f"part_{part}"]()
        print(part, json.dumps(data[part])[:800], f"({time.perf_counter() - t0:.0f} s)", flush=True)
        data[part + "_load_average_after"] = os.getloadavg()
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".json.tmp")  # atomic: a reader never sees a partial file
        tmp.write_text(json.dumps(data, indent=1) + "\n")
        os.replace(tmp, out)


if __name__ == "__main__":
    main()
