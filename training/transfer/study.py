"""The BEM cruise experiment of ``swimenv transfer``: cruise runs, the invariance check and
the per-amplitude table of BEM against scaling law, with the on-disk cache.

Every BEM cruise is cached as its own JSON file (``<out>/cache/cruise_<hash>.json``, the
hash of its inputs), so a rerun skips the finished ones. Law errors follow the reports'
one convention (:mod:`training.common.metrics`): simulated (BEM) over predicted (law),
minus one.
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from solver.laws.cruise import cruise, start_speed
from training.common.cases import cruise_record_problems, read_cache_record
from training.common.io import atomic_write_json, jsonable
from training.common.metrics import law_error

__all__ = ["bem_cruise", "cache_key", "cruise_table", "invariance_check", "law_cruise"]


def cache_key(prefix: str, **fields: Any) -> str:
    """File stem of a cache record: ``<prefix>_<first 16 hex digits of the SHA-1 of the
    sorted JSON of fields>`` (stable across runs and machines)."""
    text = json.dumps(jsonable(fields), sort_keys=True)
    return f"{prefix}_{hashlib.sha1(text.encode()).hexdigest()[:16]}"


def bem_cruise(
    amplitude: float,
    frequency: float,
    swimmer_kwargs: dict[str, Any],
    tol: float = 1e-4,
    max_cycles: int = 40,
    cache_dir: str | Path | None = None,
    progress: bool = True,
    settle_cycles: int = 15,
) -> dict[str, Any]:
    """One self-propelled BEM run to cruise at (f, A*), cached as its own JSON file.

    ``swimmer_kwargs`` go to :func:`solver.bem.make_swimmer` (aspect_ratio, lighthill,
    mass_ratio, chord, density, resolution, steps_per_cycle). The record holds the last
    cycle's statistics (speed, power, thrust, drag, efficiency, C_T_net, ...), the derived
    ``k`` = f c / U and ``power_constant`` = P / U^3, ``converged``, ``cycles`` and the wall
    time. With ``settle_cycles`` > 0 the swimmer, once at cruise, swims that many more free
    cycles and is brought to cruise again (the reported state; the drift from the first
    cruise is in ``first_cruise``). With ``cache_dir`` a record already on disk for the same
    inputs is returned as is when it is a valid cruise record
    (:func:`training.common.cases.read_cache_record`; an invalid one is recomputed with a
    warning).
    """
    from solver.bem import SimulationError, make_swimmer

    inputs = {
        "amplitude": float(amplitude),
        "frequency": float(frequency),
        "tol": float(tol),
        "max_cycles": int(max_cycles),
        "settle_cycles": int(settle_cycles),
        **swimmer_kwargs,
    }
    path = None
    if cache_dir is not None:
        path = Path(cache_dir) / f"{cache_key('cruise', **inputs)}.json"
        cached = read_cache_record(path, jsonable(inputs), cruise_record_problems)
        if cached is not None:
            return {**cached, "cached": True}
    start = time.perf_counter()
    rec: dict[str, Any] = {
        "inputs": inputs,
        "amplitude": float(amplitude),
        "frequency": float(frequency),
    }
    try:
        u0 = start_speed(
            swimmer_kwargs["aspect_ratio"],
            amplitude,
            swimmer_kwargs["lighthill"],
            frequency,
            swimmer_kwargs.get("chord", 0.1),
        )  # the speed the panel method would start from (the law's cruise, NUMERICAL)
        swimmer = make_swimmer(mode="self_propelled", initial_speed=u0, **swimmer_kwargs)
        res = swimmer.run_to_cruise(
            frequency, amplitude, tol=tol, max_cycles=max_cycles, progress=progress
        )
        cycles = int(res.cycles)
        if res.converged and settle_cycles > 0:
            # the first cruise comes within a few (Newton-accelerated) cycles, while the
            # starting vortex is still a few chords behind: swim on freely, then cruise again
            first = res.stats
            for _ in range(settle_cycles):
                swimmer.run_cycle(frequency, amplitude)
            res = swimmer.run_to_cruise(
                frequency, amplitude, tol=tol, max_cycles=max_cycles, progress=progress
            )
            cycles += settle_cycles + int(res.cycles)
            rec["first_cruise"] = {
                "cycles": int(cycles - settle_cycles - res.cycles),
                "speed": float(first.speed),
                "power": float(first.power),
                "speed_drift": float(res.stats.speed / first.speed - 1.0),
                "power_constant_drift": float(
                    (res.stats.power / res.stats.speed**3) / (first.power / first.speed**3) - 1.0
                ),
            }
        st = res.stats
        rec.update(
            status="ok",
            converged=bool(res.converged),
            cycles=cycles,
            stats=st.to_dict(),
            speed=float(st.speed),
            power=float(st.power),
            thrust=float(st.thrust),
            drag=float(st.drag),
            efficiency=float(st.efficiency),
            C_T_net=float(st.C_T_net),
            k=float(frequency) * float(swimmer_kwargs.get("chord", 0.1)) / float(st.speed),
            power_constant=float(st.power) / float(st.speed) ** 3,
        )
    except SimulationError as exc:
        rec.update(status="failed", converged=False, error=str(exc))
    rec["wall_time_s"] = time.perf_counter() - start
    if path is not None:
        atomic_write_json(path, rec)
    return {**rec, "cached": False}


def invariance_check(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """Compare two cruise records of one A* at two frequencies (time-scale invariance).

    Returns the frequency ratio, the speed ratio, ``speed_ratio_error`` =
    (U_b/U_a)/(f_b/f_a) - 1, ``power_ratio_error`` = (P_b/P_a)/(f_b/f_a)^3 - 1 and the
    difference of k and efficiency; all vanish (to rounding) when the invariance holds.
    """
    fr = b["frequency"] / a["frequency"]
    ur = b["speed"] / a["speed"]
    pr = b["power"] / a["power"]
    return {
        "amplitude": a["amplitude"],
        "frequencies": [a["frequency"], b["frequency"]],
        "speeds": [a["speed"], b["speed"]],
        "powers": [a["power"], b["power"]],
        "cycles": [a.get("cycles"), b.get("cycles")],
        "frequency_ratio": fr,
        "speed_ratio": ur,
        "speed_ratio_error": ur / fr - 1.0,
        "power_ratio_error": pr / fr**3 - 1.0,
        "k_difference": b["k"] - a["k"],
        "efficiency_difference": b["efficiency"] - a["efficiency"],
    }


def law_cruise(config, amplitude: float) -> dict[str, float]:
    """The scaling law's cruise at amplitude A* for the env config ``config``: its reduced
    frequency ``k``, ``efficiency`` and ``power_constant`` P/U^3 [W s^3/m^3]."""
    c = cruise(config.aspect_ratio, amplitude, config.lighthill, config.coeffs)
    s_p = config.aspect_ratio * config.chord**2
    # P = rho S_p f^2 A^2 U C_P with f = k U / c: P / U^3 = rho S_p k^2 A*^2 C_P
    p_hat = config.density * s_p * (c.k * amplitude) ** 2 * c.C_P
    return {"k": float(c.k), "efficiency": float(c.efficiency), "power_constant": float(p_hat)}


def cruise_table(records: Sequence[dict[str, Any]], config) -> list[dict[str, Any]]:
    """Per grid amplitude: the BEM's k and efficiency next to the scaling law's.

    ``config`` is the env's :class:`swimenv.envs.task.SwimmerConfig`. Per A*: ``k_bem``,
    ``k_law``, ``eta_bem``, ``eta_law``, the power constants P/U^3 of both, and the law's
    errors (simulated over predicted, minus one): ``law_speed_error`` = U_BEM/U_law - 1
    at the same gait (= k_law/k_BEM - 1), ``law_power_error_same_gait`` = P_BEM/P_law - 1
    at the same gait and ``law_power_error_same_speed`` = P_BEM/P_law - 1 at the same speed.
    """
    rows = []
    for r in records:
        if r.get("status") != "ok":
            continue
        a = r["amplitude"]
        law = law_cruise(config, a)
        # at one gait (f, A*) U = f c / k, so U_BEM / U_law = k_law / k_BEM and
        # P = (P/U^3) U^3
        u_bem, u_law = 1.0 / r["k"], 1.0 / law["k"]  # per unit f c
        p_bem, p_law = r["power_constant"] * u_bem**3, law["power_constant"] * u_law**3
        rows.append(
            {
                "amplitude": a,
                "frequency": r["frequency"],
                "converged": r["converged"],
                "cycles": r["cycles"],
                "C_T_net": r["C_T_net"],
                "resettle_speed_drift": r.get("first_cruise", {}).get("speed_drift"),
                "resettle_power_constant_drift": r.get("first_cruise", {}).get(
                    "power_constant_drift"
                ),
                "k_bem": r["k"],
                "k_law": law["k"],
                "eta_bem": r["efficiency"],
                "eta_law": law["efficiency"],
                "power_constant_bem": r["power_constant"],
                "power_constant_law": law["power_constant"],
                "law_speed_error": law_error(u_bem, u_law),
                "law_power_error_same_gait": law_error(p_bem, p_law),
                "law_power_error_same_speed": law_error(r["power_constant"], law["power_constant"]),
            }
        )
    return sorted(rows, key=lambda row: row["amplitude"])
