"""``swimenv transfer``: structure, invariance-based frequency mapping, cache and files (fast)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from agents import FixedGaitAgent, ScalingOptimalAgent
from swimenv.envs.task import SwimmerConfig
from training import cli
from training.transfer import best_gait, cruise_table, invariance_check, run_transfer

TARGET = 0.3  # m/s, inside the default reachable range (AR 2, Li 0.1)
TINY = {
    "targets": [TARGET],
    "amplitudes": [0.3, 0.5],
    "cruise_frequency": 1.5,
    "check_frequency": 1.0,
    "check_amplitude": 0.3,
    "cycles": 2,
    "settle": 1,
    "tol": 5e-2,
    "max_cycles": 2,
    "cruise_settle_cycles": 1,
    "resolution": "coarse",  # the pipeline, cheaply (the rl preset fixes 20 steps)
    "steps_per_cycle": 8,
    "progress": False,
    "show": False,
}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out = tmp_path_factory.mktemp("transfer")
    agent = FixedGaitAgent(SwimmerConfig(), 2.0, 0.3)
    summary = run_transfer(agent=agent, agent_label="fixed-2-0.3", out_dir=out, **TINY)
    return out, summary


def test_structure_and_files(tiny):
    out, s = tiny
    assert (out / "transfer.json").is_file() and (out / "transfer.png").is_file()
    on_disk = json.loads((out / "transfer.json").read_text())
    assert on_disk["task"]["backend"] == "bem" and on_disk["task"]["steps_per_cycle"] == 8
    assert [r["amplitude"] for r in s["fidelity"]] == [0.3, 0.5]
    (row,) = s["targets"]
    p = row["policy"]
    assert p["cycles"] == 2 and p["failure"] is None
    assert p["frequency"] == pytest.approx(2.0) and p["amplitude"] == pytest.approx(0.3)
    assert p["speed_error"] == pytest.approx(p["speed"] / TARGET - 1)
    assert p["law_speed"] > 0 and p["law_power"] > 0
    assert p["law_speed_error"] == pytest.approx(p["speed"] / p["law_speed"] - 1)
    assert p["law_power_error"] == pytest.approx(p["power"] / p["law_power"] - 1)
    assert row["power_gap"] == pytest.approx(p["power"] / row["bem_best"]["power"] - 1)
    assert row["law_optimum"]["speed"] == pytest.approx(TARGET)
    for key in ("k_bem", "k_law", "eta_bem", "eta_law", "law_speed_error"):
        assert all(np.isfinite(r[key]) for r in s["fidelity"])
    # 2 cruises + check + 1 episode on the BEM: each its own cache file
    assert len(list((out / "cache").glob("cruise_*.json"))) == 3
    assert len(list((out / "cache").glob("episode_*.json"))) == 1
    # converged runs swim on freely and cruise again; the drift is recorded
    for run in s["bem_cruise_runs"]:
        assert run["converged"] and "first_cruise" in run
        assert run["cycles"] >= run["first_cruise"]["cycles"] + 1
    assert "steady_gait" in p and p["steady_gait"]


def test_invariance_and_frequency_mapping(tiny):
    _, s = tiny
    check = s["invariance_check"]
    # U ~ f and P ~ f^3 at fixed A*: exact for the self-propelled BEM, converged or not
    assert abs(check["speed_ratio_error"]) < 1e-6
    assert abs(check["power_ratio_error"]) < 1e-6
    table = s["fidelity"]
    for r, run in zip(table, s["bem_cruise_runs"], strict=True):
        assert r["k_bem"] == pytest.approx(run["frequency"] * 0.1 / run["speed"])
    grid_best = s["targets"][0]["bem_best_grid_only"]
    row = next(r for r in table if r["amplitude"] == grid_best["amplitude"])
    # the frequency that holds the target at this A*: f = k_BEM U_t / c
    assert grid_best["frequency"] == pytest.approx(row["k_bem"] * TARGET / 0.1)
    assert grid_best["power"] == pytest.approx(row["power_constant_bem"] * TARGET**3)
    best = s["targets"][0]["bem_best"]
    assert best["interpolated"] and best["power"] <= grid_best["power"] * (1 + 1e-9)


def test_best_gait_respects_frequency_bounds():
    table = [
        {"amplitude": 0.2, "k_bem": 1.0, "power_constant_bem": 1.0},
        {"amplitude": 0.4, "k_bem": 0.5, "power_constant_bem": 2.0},
    ]
    # U_t = 0.3: f = 3 Hz at A* 0.2 (out of bounds), 1.5 Hz at 0.4
    g = best_gait(table, 0.3, (0.5, 2.5), interpolate=False)
    assert g["amplitude"] == 0.4 and g["frequency"] == pytest.approx(1.5)
    assert best_gait(table, 0.3, (0.5, 2.5))["frequency"] == pytest.approx(2.5, rel=1e-2)
    assert best_gait(table, 10.0, (0.5, 2.5)) is None


def test_cruise_table_law_errors():
    rec = {
        "status": "ok",
        "amplitude": 0.4,
        "frequency": 1.5,
        "converged": True,
        "cycles": 3,
        "C_T_net": 0.0,
        "efficiency": 0.3,
        "k": 0.5,
        "power_constant": 1.0,
    }
    (row,) = cruise_table([rec], SwimmerConfig())
    # law errors are simulated (BEM) over predicted (law) minus one: at one gait
    # U_BEM/U_law = k_law/k_BEM, and P = (P/U^3) U^3
    assert row["law_speed_error"] == pytest.approx(row["k_law"] / 0.5 - 1)
    assert row["law_power_error_same_speed"] == pytest.approx(1 / row["power_constant_law"] - 1)
    same_gait = 1.0 / (row["power_constant_law"] * (0.5 / row["k_law"]) ** 3) - 1
    assert row["law_power_error_same_gait"] == pytest.approx(same_gait)
    a = {
        "amplitude": 0.4,
        "frequency": 1.0,
        "speed": 0.2,
        "power": 0.01,
        "k": 0.5,
        "efficiency": 0.3,
    }
    b = {**a, "frequency": 2.0, "speed": 0.4, "power": 0.08}
    assert invariance_check(a, b)["speed_ratio_error"] == pytest.approx(0.0)
    assert invariance_check(a, b)["power_ratio_error"] == pytest.approx(0.0)


def test_rerun_uses_the_cache(tiny):
    out, s = tiny
    agent = FixedGaitAgent(SwimmerConfig(), 2.0, 0.3)
    again = run_transfer(agent=agent, agent_label="fixed-2-0.3", out_dir=out, plot=False, **TINY)
    assert again["targets"][0]["policy"]["power"] == s["targets"][0]["policy"]["power"]
    assert again["bem_wall_time_s"] == pytest.approx(s["bem_wall_time_s"])  # read back


def test_cli_help(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["transfer", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    assert "BEM" in text and "`" not in text  # reST markup shown as plain text
    # each default shown once: by the formatter, or by the help text itself
    flat = " ".join(text.split())
    assert "(default: 1.5)" in flat and "(default: None)" not in flat
    assert "(default: the resolution's own: rl 20" in flat and "paper 50) (default" not in flat


def test_settings_dataclass_and_keywords_agree(tmp_path):
    from training.transfer import TransferSettings

    agent = FixedGaitAgent(SwimmerConfig(), 2.0, 0.3)
    kw = {**TINY, "cycles": 1, "check_frequency": None, "amplitudes": [0.3]}
    settings = TransferSettings(out_dir=tmp_path / "a", plot=False, **kw)
    a = run_transfer(settings, agent=agent, agent_label="fixed")
    b = run_transfer(agent=agent, agent_label="fixed", out_dir=tmp_path / "b", plot=False, **kw)
    assert a["targets"][0]["policy"]["power"] == b["targets"][0]["policy"]["power"]
    assert a["fidelity"] == b["fidelity"] and a["invariance_check"] is None
    with pytest.raises(TypeError):
        run_transfer(settings, agent=agent, no_such_setting=1)


@pytest.mark.slow
def test_scaling_optimal_on_coarse_bem(tmp_path):
    """The scaling-law optimum on the default BEM for one target (a few minutes)."""
    s = run_transfer(
        agent=ScalingOptimalAgent(SwimmerConfig()),
        agent_label="scaling-optimal",
        targets=[TARGET],
        cycles=20,
        out_dir=tmp_path,
        progress=False,
        show=False,
    )
    assert s["search"]["all_converged"]
    assert abs(s["invariance_check"]["speed_ratio_error"]) < 1e-6
    assert s["targets"][0]["bem_best"] is not None
