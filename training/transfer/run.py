"""``run_transfer``: the whole transfer study as named phases, configured by
:class:`TransferSettings`.

Phases: set up the task (targets, BEM keywords, output folders); pick the policy; the BEM
search (one cruise per amplitude, plus the invariance check); the policy episodes on the
BEM and on the surrogate; per-target analysis against the BEM's best gait and the law's
optimum; the summary, written to ``<out>/transfer.json`` with the figure and tables.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents import ScalingOptimalAgent
from swimenv.envs.task import SwimmerConfig, SwimmerTask
from training.common.io import atomic_write_json
from training.common.metrics import law_error, power_gap
from training.transfer.policy import env_kwargs, load_policy, policy_episode, train_policy
from training.transfer.report import plot_transfer, print_transfer
from training.transfer.search import N_FINE, best_gait, interpolants
from training.transfer.study import bem_cruise, cruise_table, invariance_check

__all__ = ["AMPLITUDES", "TransferSettings", "run_transfer"]

#: Default amplitude grid of the BEM search (the env's default amplitude range, step 0.1).
AMPLITUDES = (0.2, 0.3, 0.4, 0.5, 0.6)


@dataclass
class TransferSettings:
    """Everything ``run_transfer`` does, with the CLI's defaults.

    Targets: ``targets`` [m/s], else ``n_targets`` evenly spaced over the env's default
    target range. BEM search: one cruise per A* in ``amplitudes`` at ``cruise_frequency``
    [Hz] (``|C_T,net| <= tol`` within ``max_cycles``; ``cruise_settle_cycles`` more free
    cycles, then cruise again), plus one run at ``check_frequency`` (None: skip) and
    ``check_amplitude`` (None: the middle of the grid) for the invariance check. Policy:
    ``cycles`` per target from U_0 = U_t, settled means over the last ``settle``. Task:
    ``aspect_ratio``, ``lighthill``, ``coefficients`` (the env's names) on the BEM at
    ``resolution`` and ``steps_per_cycle`` (None: the env's). ``train_timesteps``: the PPO
    budget when training here. Output under ``out_dir``; ``plot``, ``progress`` and
    ``show`` turn the figure, the progress bars and the printed tables on. ``trust``:
    load a given run folder's model pickles without the warning (a run trained here is
    always trusted).
    """

    targets: Sequence[float] | None = None
    n_targets: int = 3
    amplitudes: Sequence[float] = AMPLITUDES
    cruise_frequency: float = 1.5
    check_frequency: float | None = 1.0
    check_amplitude: float | None = None
    cycles: int = 30
    settle: int = 10
    tol: float = 1e-4
    max_cycles: int = 40
    cruise_settle_cycles: int = 15
    resolution: str = "rl"
    steps_per_cycle: int | None = None
    aspect_ratio: float = 2.0
    lighthill: float = 0.1
    coefficients: str = "numerical"
    out_dir: str | Path = "runs/transfer"
    train_timesteps: int | None = None
    seed: int = 0
    plot: bool = True
    progress: bool = True
    show: bool = True
    trust: bool = False


@dataclass
class _Setup:
    """What the phases share: folders, task, targets and the BEM keywords."""

    out: Path
    cache: Path
    base: dict[str, Any]
    config: Any
    targets: list[float]
    steps_per_cycle: int
    amplitudes: list[float]
    check_amplitude: float
    do_check: bool
    swimmer_kwargs: dict[str, Any]
    bem_kwargs: dict[str, Any]


def _setup(s: TransferSettings) -> _Setup:
    from solver.bem import default_steps

    out = Path(s.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    base = {"aspect_ratio": s.aspect_ratio, "lighthill": s.lighthill,
            "coefficients": s.coefficients}  # fmt: skip
    config = SwimmerConfig(**base)
    steps = default_steps(s.resolution, s.steps_per_cycle)  # None: the resolution's own
    targets = s.targets
    if targets is None:
        targets = np.linspace(*SwimmerTask(config).target_range, s.n_targets).tolist()
    amplitudes = sorted(float(a) for a in s.amplitudes)
    check_amplitude = amplitudes[len(amplitudes) // 2] if s.check_amplitude is None else (
        s.check_amplitude
    )  # fmt: skip
    swimmer_kwargs = {
        "aspect_ratio": config.aspect_ratio,
        "lighthill": config.lighthill,
        "mass_ratio": config.mass_ratio,
        "chord": config.chord,
        "density": config.density,
        "resolution": s.resolution,
        "steps_per_cycle": steps,
    }
    return _Setup(
        out, out / "cache", base, config, [float(t) for t in targets], steps, amplitudes,
        check_amplitude,
        s.check_frequency is not None and s.check_frequency != s.cruise_frequency,
        swimmer_kwargs,
        env_kwargs(config, backend="bem", resolution=s.resolution, steps_per_cycle=steps),
    )  # fmt: skip


def _choose_policy(s: TransferSettings, setup: _Setup, run_dir, agent, agent_label):
    """(agent, label, run_dir, trained-here run folder or None)."""
    trained = None
    if agent is None:
        if run_dir is None:
            if s.show:
                print("no policy given: training PPO on the surrogate (ppo.yml)")
            run_dir = trained = train_policy(
                setup.base, setup.out, s.train_timesteps, s.seed, s.progress
            )
        agent, agent_label = load_policy(run_dir, trusted=s.trust or trained is not None)
    label = agent_label or getattr(agent, "name", type(agent).__name__)
    return agent, label, run_dir, trained


def _bem_search(s: TransferSettings, setup: _Setup, bar) -> tuple[list, dict | None, dict | None]:
    """The cruise records per amplitude, the invariance check and its extra run."""

    def cruise_at(a: float, f: float) -> dict[str, Any]:
        return bem_cruise(a, f, setup.swimmer_kwargs, s.tol, s.max_cycles, setup.cache,
                          s.progress, s.cruise_settle_cycles)  # fmt: skip

    records, check, other = [], None, None
    for a in setup.amplitudes:
        bar.set_postfix_str(f"BEM cruise A*={a:g} f={s.cruise_frequency:g}")
        records.append(cruise_at(a, s.cruise_frequency))
        bar.update(1)
    if setup.do_check:
        a_c, f_c = setup.check_amplitude, s.check_frequency
        bar.set_postfix_str(f"invariance check A*={a_c:g} f={f_c:g}")
        other = cruise_at(a_c, f_c)
        bar.update(1)
        same = next((r for r in records if r["amplitude"] == a_c), None)
        if same is None:
            same = cruise_at(a_c, s.cruise_frequency)
        if same.get("status") == "ok" and other.get("status") == "ok":
            check = invariance_check(same, other)
    return records, check, other


def _episodes(s: TransferSettings, setup: _Setup, agent, label: str, bar):
    """The policy's episode per target on the BEM (cached) and on the surrogate."""
    episodes, sur_episodes = [], []
    for t in setup.targets:
        bar.set_postfix_str(f"policy on the BEM at U_t={t:.3g}")
        episodes.append(policy_episode(agent, t, setup.bem_kwargs, s.cycles, s.settle, label,
                                       setup.cache, s.progress))  # fmt: skip
        # the same policy on the surrogate (cheap): where it was trained
        sur_episodes.append(policy_episode(agent, t, env_kwargs(setup.config), s.cycles, s.settle))
        bar.update(1)
    return episodes, sur_episodes


def _steady(ep: dict[str, Any], settle: int):
    """Whether the settled gait is steady, and the settled f and A* traces."""
    n = max(1, min(settle, len(ep["traces"]["speed"])))
    f_tr = np.asarray(ep["traces"]["frequency"][-n:])
    a_tr = np.asarray(ep["traces"]["amplitude"][-n:])
    steady = bool(np.ptp(f_tr) <= 1e-3 * f_tr.mean() and np.ptp(a_tr) <= 1e-3 * a_tr.mean())
    return steady, f_tr, a_tr


def _analyse_target(s: TransferSettings, setup: _Setup, table, reference, t, ep, sur):
    """One row of ``targets``: the policy on the BEM vs the BEM best and the law optimum."""
    config = setup.config
    best = best_gait(table, t, config.frequency_range, config.chord)
    best_grid = best_gait(table, t, config.frequency_range, config.chord, interpolate=False)
    g = reference.gait(t)
    st = ep["settled"]
    p_best = best["power"] if best else float("nan")
    law_a_in_bem = None
    if len(table) >= 1:
        fk, fp = interpolants(table)
        f_need = float(fk(g.amplitude)) * t / config.chord
        law_a_in_bem = {
            "amplitude": float(g.amplitude),
            "frequency": f_need,
            "feasible": bool(config.frequency_range[0] <= f_need <= config.frequency_range[1]),
            "power": float(fp(g.amplitude)) * t**3,
        }
    # is the policy's settled gait steady, and does the search table predict its cruise?
    steady, f_tr, a_tr = _steady(ep, s.settle)
    table_check = None
    if table and steady:
        fk, fp = interpolants(table)
        u_pred = st["frequency"] * config.chord / float(fk(st["amplitude"]))
        p_pred = float(fp(st["amplitude"])) * u_pred**3
        table_check = {
            "speed": u_pred,
            "power": p_pred,
            "speed_error": law_error(st["speed"], u_pred),
            "power_error": law_error(st["power"], p_pred),
        }
    power_equal_speed = st["power"] * (t / st["speed"]) ** 3
    return {
        "target": t,
        "policy": {
            "speed": st["speed"],
            "speed_error": ep["speed_error"],
            "power": st["power"],
            "power_equal_speed": power_equal_speed,
            "frequency": st["frequency"],
            "amplitude": st["amplitude"],
            "law_speed": st["predicted_speed"],
            "law_power": st["predicted_power"],
            "law_speed_error": law_error(st["speed"], st["predicted_speed"]),
            "law_power_error": law_error(st["power"], st["predicted_power"]),
            "steady_gait": steady,
            "frequency_range_settled": [float(f_tr.min()), float(f_tr.max())],
            "amplitude_range_settled": [float(a_tr.min()), float(a_tr.max())],
            "search_table_check": table_check,
            "failure": ep["failure"],
            "cycles": len(ep["traces"]["speed"]),
            "wall_time_s": ep["wall_time_s"],
            "traces": ep["traces"],
        },
        "policy_on_surrogate": {
            k: sur["settled"][k] for k in ("speed", "power", "frequency", "amplitude")
        }
        | {"speed_error": sur["speed_error"]},
        "bem_best": best,
        "bem_best_grid_only": best_grid,
        "power_gap": power_gap(st["power"], p_best),
        "power_gap_equal_speed": power_gap(power_equal_speed, p_best),
        "law_optimum": {**g.__dict__, "St": float(g.St)},
        "law_optimum_amplitude_in_bem": law_a_in_bem,
        # the BEM's least power at U_t against the law's predicted least power
        "law_optimum_power_error": law_error(p_best, g.power),
        "law_amplitude_cost": power_gap(law_a_in_bem["power"], p_best) if law_a_in_bem else None,
    }


def _means(per_target: list[dict[str, Any]]) -> dict[str, float]:
    def mean(key):
        vals = [r[key] for r in per_target if r[key] is not None]
        return float(np.mean(vals)) if vals else float("nan")

    return {
        "mean_abs_speed_error": float(
            np.mean([abs(r["policy"]["speed_error"]) for r in per_target])
        ),
        "mean_power_gap": mean("power_gap"),
        "mean_power_gap_equal_speed": mean("power_gap_equal_speed"),
        "mean_law_optimum_power_error": mean("law_optimum_power_error"),
    }


def _summary(s, setup, label, run_dir, trained, records, check, other, table, per_target,
             episodes, t_start) -> dict[str, Any]:  # fmt: skip
    config = setup.config
    return {
        "task": {
            **setup.base,
            "backend": "bem",
            "resolution": s.resolution,
            "steps_per_cycle": setup.steps_per_cycle,
            "mass_ratio": config.mass_ratio,
            "frequency_range": list(config.frequency_range),
        },
        "policy": {
            "label": label,
            "run_dir": str(run_dir) if run_dir else None,
            "trained_here": trained is not None,
            "cycles": s.cycles,
            "settle": s.settle,
            "initial_speed": "target",
        },
        "search": {
            "method": "one BEM run to cruise per A* at one frequency (time-scale invariance: "
            "U ~ f at fixed A*); f = k_BEM(A*) U_t / c, P = (P/U^3)(A*) U_t^3; PCHIP "
            f"interpolation of k and log(P/U^3) over A* on {N_FINE} points",
            "amplitudes": setup.amplitudes,
            "cruise_frequency": s.cruise_frequency,
            "tol": s.tol,
            "max_cycles": s.max_cycles,
            "settle_cycles": s.cruise_settle_cycles,
            "all_converged": all(r.get("converged") for r in records),
        },
        "law_error_convention": "simulated (BEM) / predicted (law) - 1",
        "invariance_check": check,
        "fidelity": table,
        "targets": per_target,
        "means": _means(per_target),
        "bem_cruise_runs": [
            {k: v for k, v in r.items() if k not in ("stats", "inputs")} for r in records
        ],
        "bem_wall_time_s": sum(r["wall_time_s"] for r in records)
        + (other["wall_time_s"] if setup.do_check else 0.0),
        "policy_wall_time_s": sum(e["wall_time_s"] for e in episodes),
        "wall_time_s": time.perf_counter() - t_start,
        "cpu_count": os.cpu_count(),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }


def run_transfer(
    settings: TransferSettings | None = None,
    *,
    run_dir: str | Path | None = None,
    agent: Any = None,
    agent_label: str | None = None,
    **fields: Any,
) -> dict[str, Any]:
    """The transfer study: the policy on the BEM at each target, vs the BEM's own best gait.

    ``settings`` (a :class:`TransferSettings`; keyword ``fields`` of it override it, so
    ``run_transfer(targets=[0.3], cycles=20)`` works too) says what to run. The policy is
    ``agent`` (anything with ``predict(obs)``; ``agent_label`` names it for the episode
    cache), else the run folder ``run_dir`` (its model pickles loaded with a warning unless
    ``trust``), else a PPO trained here
    on the surrogate with ``training/hyperparams/ppo.yml``. Writes
    ``<out>/transfer.json`` (atomic) and ``<out>/transfer.png``; returns the summary.
    """
    from tqdm.auto import tqdm

    s = dataclasses.replace(settings or TransferSettings(), **fields)
    t_start = time.perf_counter()
    setup = _setup(s)
    agent, label, run_dir, trained = _choose_policy(s, setup, run_dir, agent, agent_label)
    n_units = len(setup.amplitudes) + int(setup.do_check) + len(setup.targets)
    with tqdm(total=n_units, desc="transfer", disable=not s.progress) as bar:
        records, check, other = _bem_search(s, setup, bar)
        episodes, sur_episodes = _episodes(s, setup, agent, label, bar)
    table = cruise_table(records, setup.config)
    reference = ScalingOptimalAgent(setup.config)
    per_target = [
        _analyse_target(s, setup, table, reference, t, ep, sur)
        for t, ep, sur in zip(setup.targets, episodes, sur_episodes, strict=True)
    ]
    summary = _summary(s, setup, label, run_dir, trained, records, check, other, table,
                       per_target, episodes, t_start)  # fmt: skip
    atomic_write_json(setup.out / "transfer.json", summary)
    if s.plot and table:
        mid = per_target[len(per_target) // 2]
        summary["figure"] = str(plot_transfer(summary, mid["target"], setup.out / "transfer.png"))
    if s.show:
        print_transfer(summary)
        print(f"wrote {setup.out / 'transfer.json'}")
    return summary
