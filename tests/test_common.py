"""training/common: atomic writes, JSON conversion, metrics (one sign convention), tables
that keep their units, the help formatter and the one episode runner."""

from __future__ import annotations

import argparse
import json
import math

import gymnasium as gym
import numpy as np
import pytest

import swimenv
from agents import FixedGaitAgent
from training.common.cli import HelpFormatter, plain
from training.common.episode import TRACE_KEYS, run_episode
from training.common.io import (
    atomic_path,
    atomic_savez,
    atomic_write_json,
    atomic_write_text,
    jsonable,
    read_json,
)
from training.common.metrics import law_error, power_gap_equal_speed, settled_means, speed_error
from training.common.tables import add_row, new_table, render_text, styled


# ------------------------------------------------------------------------------ io
def test_jsonable_cases_where_the_two_former_helpers_differed():
    # evaluate's helper kept int keys, NumPy arrays and NaN; transfer's made them JSON
    obj = {
        1: np.array([1.0, np.nan]),
        "nan": float("nan"),
        "np_nan": np.float64("nan"),
        "inf": np.inf,
        "int": np.int64(3),
        "tuple": (np.float32(0.5), None),
        "nested": [{2: np.bool_(True)}],
    }
    out = jsonable(obj)
    assert out == {
        "1": [1.0, None],
        "nan": None,
        "np_nan": None,
        "inf": None,
        "int": 3,
        "tuple": [0.5, None],
        "nested": [{"2": True}],
    }
    assert type(out["int"]) is int and type(out["nested"][0]["2"]) is bool
    json.dumps(out, allow_nan=False)  # strict JSON


def test_atomic_writes_replace_whole_files_and_leave_no_temporaries(tmp_path):
    path = tmp_path / "sub" / "a.json"
    atomic_write_json(path, {"x": np.float64(1.5), "y": np.array([1, 2])})
    assert read_json(path) == {"x": 1.5, "y": [1, 2]}
    with pytest.raises(RuntimeError):
        with atomic_path(path) as tmp:
            tmp.write_text("{half")
            # a reader globbing the folder (sweep: cases/*.json) never sees the temporary
            assert list(path.parent.glob("*.json")) == [path] and tmp.suffix == ".tmp"
            raise RuntimeError("crash mid-write")
    assert read_json(path) == {"x": 1.5, "y": [1, 2]}  # the old file, whole
    atomic_write_text(tmp_path / "t.txt", "hello")
    atomic_savez(tmp_path / "z.npz", a=np.arange(3))
    assert np.load(tmp_path / "z.npz")["a"].tolist() == [0, 1, 2]
    leftovers = [p.name for p in tmp_path.rglob(".*")]
    assert leftovers == []
    assert read_json(tmp_path / "missing.json") is None


# ------------------------------------------------------------------------------ metrics
def test_one_sign_convention_simulated_over_predicted():
    # the simulation swims 10 % faster than the law predicts: +10 %
    assert law_error(1.1, 1.0) == pytest.approx(0.1)
    assert law_error(0.9, 1.0) == pytest.approx(-0.1)
    np.testing.assert_allclose(law_error(np.array([2.0, 1.0]), np.array([1.0, 2.0])), [1, -0.5])
    assert speed_error(0.33, 0.3) == pytest.approx(0.1)
    # P ~ U^3 at fixed efficiency: twice the power at 2^(1/3) the speed is no gap
    assert power_gap_equal_speed(2.0, 1.0, 2 ** (1 / 3), 1.0) == pytest.approx(0.0)
    # converting a stored value of the former (predicted over simulated) convention
    old = 1.0 / 1.1 - 1.0
    assert 1.0 / (1.0 + old) - 1.0 == pytest.approx(law_error(1.1, 1.0))
    assert settled_means({"a": [1.0, 2.0, 4.0], "b": []}, 2) == {"a": 3.0}


# ------------------------------------------------------------------------------ tables
def test_tables_keep_units_in_brackets():
    t = new_table("speed [m/s] and power [mW]", ("agent", "U [m/s]", "P [mW]", "t [s]"))
    add_row(t, "[b]not markup[/b]", "0.3", "1.0", "2")
    add_row(t, styled("[b]bold[/b]"), "", "", "")
    text = render_text(t)
    for unit in ("[m/s]", "[mW]", "[s]", "[b]not markup[/b]"):
        assert unit in text
    assert "bold" in text and "[b]bold" not in text


def test_subcommand_tables_show_their_units(capsys, tmp_path):
    from training.assess.demo import run_demo
    from training.assess.evaluate import evaluate_targets, report_tables
    from training.learning.learn import summary_table
    from training.study.compare_report import print_result as print_compare

    ev = evaluate_targets({}, {}, n_targets=1, cycles=3, settle=1)
    text = "".join(render_text(t, 240) for t in report_tables(ev))
    assert "U_t [m/s]" in text and "P [mW]" in text
    row = {"run_dir": "runs/ppo/PitchingSwimmer-v0_7", "timesteps": 1, "train_wall_time_s": 1,
           "train_cpu_time_s": 1, "mean_abs_speed_error": 0.01, "mean_power_gap": 0.0,
           "mean_power_gap_equal_speed": 0.0, "tracking": None, "passed": True}  # fmt: skip
    text = render_text(summary_table({"numerical": row}), 240)
    assert "wall/CPU [s]" in text and "PitchingSwimmer-v0_7" in text and "PASS" in text
    run_demo(out_dir=tmp_path, cycles=3)
    out = capsys.readouterr().out
    assert "U [m/s]" in out and "P [mW]" in out
    demo = json.loads((tmp_path / "demo.json").read_text())
    assert demo["units"]["power"] == "W" and "law_speed" in demo["episodes"][0]
    grid = {"frequency": 1.0, "amplitude": 0.4, "bem_speed": 0.1, "bem_power": 0.01,
            "cycles": 3, "converged": True, "law_numerical_speed_error": 0.0,
            "law_numerical_power_error": 0.0}  # fmt: skip
    errors = {"numerical": {"speed": 0.0, "power": 0.0}}
    block = {"aspect_ratio": 2, "grid": [grid], "sequences": {}, "mean_abs_error": errors,
             "max_abs_error": errors, "sequence_rms_error": {}}  # fmt: skip
    print_compare({"lighthill": 0.1, "coefficient_sets": ["numerical"],
                   "aspect_ratios": {"2": block}})  # fmt: skip
    out = capsys.readouterr().out
    assert "f [Hz]" in out and "BEM P [mW]" in out and "BEM U [m/s]" in out


# ------------------------------------------------------------------------------ help
def test_help_formatter_shows_each_default_once_and_plain_text():
    p = argparse.ArgumentParser(formatter_class=HelpFormatter, description=plain("``x`` y"))
    p.add_argument("--a", type=int, default=3, help="count")
    p.add_argument("--b", default=None, help="path (default: the env's)")
    p.add_argument("--c", default="numerical", help="laws, default: numerical")
    p.add_argument("--d", action="store_true", help="flag")
    p.add_argument("--e", type=float, default=0.5, help="5 % of it")
    text = " ".join(p.format_help().split())
    assert "count (default: 3)" in text
    assert "path (default: the env's)" in text and "(default: None)" not in text
    assert text.count("numerical") == 1
    assert "flag (default" not in text and "5 % of it (default: 0.5)" in text
    assert "``" not in text and " x y" in text
    assert plain(":func:`run` and :class:`~a.B`") == "run and a.B"


# ------------------------------------------------------------------------------ episodes
def test_episode_runner_records_and_stops():
    env = gym.make(swimenv.ENV_ID, target_speed=0.3, max_episode_steps=5)
    agent = FixedGaitAgent(env, 1.5, 0.4)
    seen = []
    ep = run_episode(env, agent, seed=1, cycles=10, on_cycle=lambda info: seen.append(info))
    assert ep.cycles == 5 and ep.truncated and not ep.terminated and ep.failure is None
    assert set(ep.traces) == set(TRACE_KEYS) and len(seen) == 5
    np.testing.assert_allclose(ep.traces["frequency"], 1.5)
    short = run_episode(env, agent, seed=1, cycles=3, keys=None)
    assert short.cycles == 3 and "efficiency" in short.traces
    np.testing.assert_array_equal(short.traces["speed"], ep.traces["speed"][:3])
    assert math.isclose(short.total_reward, float(np.sum(ep.rewards[:3])))
