"""The committed BEM study at the rl preset: records at cruise, and the shipped "bem" set is
their refit."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

import swimenv
from solver.bem import EXTRAPOLATED_PRESETS
from solver.laws.scaling import fit_coefficients, get_coefficients
from training.common.cases import scan_cases
from training.study.sweep import load_records

STUDY = Path(__file__).resolve().parents[1] / "benchmarks" / "results" / "study_rl"


def test_committed_cases_are_bem_cruise_states():
    assert scan_cases(STUDY)[1] == []  # every case file is a valid record (one schema)
    records = load_records(STUDY)
    assert len(records) >= 50
    for r in records:
        assert r["solver"] == "bem" and r["status"] == "ok"
        # the paper's cruise criterion |C_T,net| <= 1e-5 is met by each level of the rl
        # preset; their extrapolation f_f + w (f_f - f_c) combines the net thrusts with
        # weights 1 + w and w, normalised by the extrapolated speed's dynamic pressure, up
        # to 1.5x below the levels' (the 12 x 6 level swims up to 25 % fast)
        w = EXTRAPOLATED_PRESETS["rl"].weight(EXTRAPOLATED_PRESETS["rl"].speed_order)
        assert abs(r["C_T_net"]) <= 1e-5 * (1 + 2 * w) * 1.5
        assert 0.2 < r["k"] < 1.6 and r["C_P"] > r["C_T"] > 0  # eta < 1


def test_shipped_bem_set_is_the_refit_of_the_committed_study():
    fitted, _ = fit_coefficients(load_records(STUDY), name="bem")
    shipped = get_coefficients("bem")
    np.testing.assert_allclose(shipped.as_array(), fitted.as_array(), rtol=1e-9)
    assert "cruise cases" in shipped.source


def test_env_runs_on_the_refit_laws():
    env = gym.make(swimenv.ENV_ID, coefficients="bem", target_speed=0.2)
    env.reset(seed=0)
    obs, reward, *_, info = env.step(np.zeros(2, dtype=np.float32))
    assert np.isfinite(reward) and info["predicted_speed"] > 0
