"""Surrogate-vs-BEM comparison on a tiny setting: structure, consistency, files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from solver.cruise import cruise
from training.compare import compare


def test_compare_tiny(tmp_path):
    result = compare(
        tmp_path,
        frequencies=(1.0,),
        amplitudes=(0.4,),
        sequences={"switch": [(1.0, 0.4, 1), (2.0, 0.4, 1)]},
        steps_per_cycle=8,
        tol=1e-2,
        max_cycles=2,
        progress=False,
    )
    row = result["grid"][0]
    # the NUMERICAL prediction is the scaling-law cruise; the law error is simulated (BEM)
    # over predicted (law) minus one, as in every report
    u_law = cruise(2.0, 0.4, 0.1).speed(1.0, 0.1)
    assert row["law_numerical_speed"] == pytest.approx(u_law, rel=1e-12)
    assert row["law_numerical_speed_error"] == pytest.approx(row["bem_speed"] / u_law - 1)
    p_law = row["law_numerical_power"]
    assert row["law_numerical_power_error"] == pytest.approx(row["bem_power"] / p_law - 1)
    assert set(result["coefficient_sets"]) >= {"numerical", "experimental"}
    seq = result["sequences"]["switch"]
    assert len(seq["bem_speed"]) == len(seq["surrogate_speed"]) == 2
    rms = np.sqrt(np.mean((np.divide(seq["bem_speed"], seq["surrogate_speed"]) - 1) ** 2))
    assert seq["speed_rms_error"] == pytest.approx(rms)
    # U ~ f at fixed A*: doubling f speeds both backends up
    assert seq["bem_speed"][1] > seq["bem_speed"][0]
    assert seq["surrogate_speed"][1] > seq["surrogate_speed"][0]
    # a timing is reported, never asserted (tests do not depend on the machine's load)
    assert np.isfinite(result["bem_over_surrogate_time"]) and result["bem_over_surrogate_time"] > 0
    saved = json.loads((tmp_path / "compare.json").read_text())
    assert saved["grid"][0]["bem_speed"] == row["bem_speed"]
    assert (tmp_path / "compare.png").stat().st_size > 10_000
    assert saved["units"]["power"] == "W"
