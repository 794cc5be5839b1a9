"""The direct search over gait families (``swimenv gait-search``) and cruise with a gait."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from solver.bem import Resolution, Swimmer, make_swimmer
from solver.gait import get_family
from solver.panel import cycles
from training.study.gait_burst import energy_ratios, run_burst_coast
from training.study.gait_search import (
    PointCache,
    frequency_invariance,
    search_target,
    target_power,
)
from training.study.gait_search_run import run_search

CHEAP = {"resolution": Resolution(8, 4, 2, chordwise="half_cosine"), "steps_per_cycle": 10}


def _cheap(u0: float) -> Swimmer:
    return Swimmer(2.0, 0.1, initial_speed=u0, **CHEAP)


def _stats(st) -> dict:
    return {k: v for k, v in dataclasses.asdict(st).items() if not isinstance(v, list)}


def test_speed_scales_with_frequency_on_the_bem_with_a_gait():
    # inviscid loads + quadratic drag: no time scale, so the cruise at f is the 1 Hz cruise
    # with U x f and P x f^3 (the same stroke, the start speed scaled too)
    def at(f: float) -> dict:
        sw = _cheap(0.2 * f)
        res = cycles.run_to_cruise(
            sw, gait=get_family("shaped").gait(f, 0.4, 2.0), tol=1e-4, progress=False
        )
        assert res.converged
        return {"speed": res.stats.speed, "power": res.stats.power, "cycles": res.cycles}

    inv = frequency_invariance(at, (1.0, 2.5))
    assert inv["runs"][0]["cycles"] == inv["runs"][1]["cycles"]
    assert abs(inv["speed_ratio_error"]) < 1e-9
    assert abs(inv["power_ratio_error"]) < 1e-9


def test_cruise_with_the_sine_gait_is_todays_cruise_bit_for_bit():
    a = cycles.run_to_cruise(_cheap(0.2), 1.0, 0.4, tol=1e-4, progress=False)
    b = cycles.run_to_cruise(
        _cheap(0.2), gait=get_family("sine").gait(1.0, 0.4), tol=1e-4, progress=False
    )
    assert a.cycles == b.cycles and a.speed_jumps == b.speed_jumps
    assert _stats(a.stats) == _stats(b.stats)


def test_the_extrapolated_pair_cruises_with_a_gait():
    sw = make_swimmer(2.0, 0.1, resolution="rl", initial_speed=0.2)
    with pytest.warns(cycles.CruiseWarning, match="still falling"):  # 3 cycles: a start
        res = sw.run_to_cruise(
            gait=get_family("intermittent").gait(1.0, 0.4, 0.5),
            tol=1e-3,
            max_cycles=3,
            progress=False,
        )
    assert res.cycles >= 1 and np.isfinite(res.stats.speed) and res.stats.power > 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gait": "sine"}, "must be a solver.gait.Gait"),
        ({"gait": get_family("sine").gait(1.0, 0.4), "frequency": 2.0}, "differs"),
        ({}, "a frequency and an amplitude, or gait="),
        ({"gait": get_family("sine").gait(1.0, 0.4), "max_cycles": 0}, "max_cycles"),
    ],
)
def test_cruise_argument_errors(kwargs, match):
    sw = _cheap(0.2)
    with pytest.raises(ValueError, match=match):
        cycles.run_to_cruise(sw, progress=False, **kwargs)
    assert sw.cycle_index == 0  # refused before any cycle


def _analytic(family, amplitude, shape):
    # U_1 = A*, P_1 = A*^3 g(A*) c(S): P at any U_t is U_t^3 g(A*) c(S), least at A* 0.35,
    # S 1.5 unless the frequency box (f = U_t / A* <= 2.5) forces A* >= U_t / 2.5
    s = shape[0] if shape else 0.0  # the sinusoid is S = 0
    return {
        "unit_speed": amplitude,
        "error": None,
        "unit_power": amplitude**3 * (1 + 10 * (amplitude - 0.35) ** 2) * (1 + (s - 1.5) ** 2),
    }


def test_search_finds_the_optimum_of_an_analytic_objective():
    cache = PointCache()
    free = search_target(_analytic, "shaped", 0.3, max_evals=60, cache=cache)
    assert free["feasible"] and free["evaluations"] <= 60
    assert free["amplitude"] == pytest.approx(0.35, abs=2e-3)
    assert free["shape"][0] == pytest.approx(1.5, abs=2e-2)
    assert free["speed"] == pytest.approx(0.3)
    n = cache.new
    edge = search_target(_analytic, "shaped", 1.0, max_evals=60, cache=cache)
    assert edge["amplitude"] == pytest.approx(0.4, abs=1e-3)  # on the f = 2.5 edge
    assert edge["frequency"] <= 2.5 and edge["frequency"] == pytest.approx(2.5, abs=5e-3)
    assert cache.new - n < edge["evaluations"]  # the shared start simplex came from the cache


def test_search_budget_and_failed_cruises():
    calls = []

    def fails_above(family, amplitude, shape):
        calls.append(amplitude)
        rec = _analytic(family, amplitude, (1.5,))
        return {**rec, "error": "no cruise"} if amplitude > 0.45 else rec

    r = search_target(fails_above, "sine", 0.3, max_evals=5)
    assert r["evaluations"] <= 5 and len(calls) <= 5
    assert r["feasible"] and r["amplitude"] <= 0.45
    assert target_power({"error": "x"}, 0.3, (0.5, 2.5))["feasible"] is False


def test_point_cache_resumes_from_its_file(tmp_path):
    path = tmp_path / "points.json"
    c = PointCache(path)
    c.get(_analytic, "shaped", 0.3, (1.0,))
    again = PointCache(path)
    assert again.points == json.loads(path.read_text()) and len(again.points) == 1
    again.get(lambda *a: pytest.fail("evaluated again"), "shaped", 0.3, (1.0,))
    path.write_text("[1, 2]")
    with pytest.raises(ValueError, match="not a point cache"):
        PointCache(path)


def test_energy_ratio_of_the_sinusoid_against_itself_is_zero():
    sines = {a: _analytic("sine", a, ()) for a in (0.2, 0.4, 0.6)}
    r = energy_ratios(sines[0.4], sines, 0.4)
    assert r["vs_same_amplitude"] == pytest.approx(0.0, abs=1e-12)
    assert r["vs_best_sine"] <= 1e-12
    assert energy_ratios({"error": "x"}, sines, 0.4)["vs_best_sine"] is None


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda: search_target(_analytic, "square", 0.3), "gait must be one of"),
        (lambda: search_target(_analytic, "shaped", -0.3), "target"),
        (lambda: search_target(_analytic, "shaped", 0.3, start=(0.4, 9.0)), "inside"),
        (
            lambda: search_target(_analytic, "shaped", 0.3, frequency_range=(0.0, 2.5)),
            "frequency_range",
        ),
        (lambda: search_target(_analytic, "shaped", 0.3, max_evals=1), "max_evals"),
        (lambda: run_search("unused", families=("square",)), "gait must be one of"),
        (lambda: run_search("unused", fine_resolution="fine"), "fine_resolution"),
        (lambda: run_burst_coast("unused", duties=(1.5,)), r"\(0, 1\]"),
        (lambda: run_burst_coast("unused", amplitude=0.45), "sine grid"),
    ],
)
def test_bad_input_is_a_value_error(call, match, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=match):
        call()
    assert not (tmp_path / "unused").exists()  # refused before any output


def test_cli_refuses_an_unknown_family(capsys):
    from training.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["gait-search", "--families", "square"])
    assert exc.value.code == 2
    assert "invalid choice" in capsys.readouterr().err


class _Fake:
    """A fine-resolution evaluator: the analytic cruise with the shaped stroke's power
    scaled by ``gain`` (the sinusoid untouched)."""

    def __init__(self, gain: float) -> None:
        self.gain = gain

    def key(self, family, amplitude, shape):
        return json.dumps(["fake", self.gain, family, amplitude, list(shape)])

    def __call__(self, family, amplitude, shape):
        rec = _analytic(family, amplitude, shape)
        if family == "shaped":
            rec["unit_power"] *= self.gain
        return rec


@pytest.mark.parametrize(("gain", "survives"), [(0.95, True), (3.0, False), (3.5, False)])
def test_a_difference_counts_only_beyond_the_resolution_error(gain, survives):
    from training.study.gait_search_run import _compare

    sine = search_target(_analytic, "sine", 0.3, max_evals=20)
    sine["family"] = "sine"
    # the shaped optimum (S 1.5) costs 1/3.25 of the sinusoid: -69 %; at the fine level
    # -71 % (gain 0.95: a finding), -8 % (3.0: smaller than the gap), +8 % (3.5: flips)
    row = search_target(_analytic, "shaped", 0.3, max_evals=60)
    _compare(row, sine, None, _Fake(gain), PointCache(), (0.5, 2.5))
    assert row["power_vs_sine"] < -0.5
    assert row["fine"]["power_vs_sine"] == pytest.approx(
        gain * (1 + row["power_vs_sine"]) - 1, rel=1e-6
    )
    assert row["survives"] is survives
