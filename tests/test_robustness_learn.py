"""``swimenv learn --backend bem`` under hostile conditions: reruns of interrupted runs, bad
cache records, thread counts that change the BEM's last bits, the verdict's reasons, the
target-speed calibration and the paths stored in its results."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _row(target, err, gap=-0.01, std=1e-4, failure=None):
    return {"target": target, "speed_error": err, "power_gap": gap,
            "settled_std": {"frequency": 0.0, "amplitude": std}, "failure": failure}  # fmt: skip


# ------------------------------------------------------------------------- verdict
def test_verdict_names_each_goal_missed():
    from training.learning.learn_bem import verdict

    ok = verdict([_row(0.17, -0.003), _row(0.37, 0.004), _row(0.58, -0.008)])
    assert ok["passed"] and ok["failed"] == []
    # the other machine's run: -1.02 % at the top target and a period-2 zig-zag of A*
    bad = verdict([_row(0.14, -0.0028), _row(0.33, -0.0059), _row(0.51, -0.0102, std=1.5e-2)])
    assert not bad["passed"]
    assert [f.split(":")[0] for f in bad["failed"]] == ["speed_error", "settled_gait_std"]
    assert "1.02%" in bad["failed"][0] and "0.510" in bad["failed"][0]
    gap = verdict([_row(0.2, 0.0, gap=0.05)])
    assert [f.split(":")[0] for f in gap["failed"]] == ["power_gap"]
    nan = verdict([_row(0.2, float("nan"), failure="reversed")])
    assert not nan["passed"] and nan["failed"][0].startswith("episode failed")


def test_seeds_summary_gives_each_seed_its_worst_values_and_failed_goals():
    from training.learning.learn_bem import verdict
    from training.learning.learn_bem_report import seeds_readme_rows, seeds_summary

    def run(seed, rows):
        pol = {"per_target": rows, **verdict(rows), "train_wall_time_s": 10.0}
        return {"seed": seed, "task": {"aspect_ratio": 2.0, "lighthill": 0.1},
                "policies": {"bem-calibrated": pol}}  # fmt: skip

    # the top target listed first: its A* std is found by the target, not the position
    steady = run(0, [_row(0.51, 0.003, std=2e-5), _row(0.14, -0.004, gap=0.011)])
    zigzag = run(1, [_row(0.51, -0.0126, std=4.9e-2), _row(0.14, 0.002)])
    seeds = seeds_summary([steady, zigzag])
    pol = seeds["policies"]["bem-calibrated"]
    assert seeds["seeds"] == [0, 1] and pol["passed"] == [True, False]
    a, b = pol["per_seed"]
    assert a["top_target"] == 0.51 and a["top_target_amplitude_std"] == 2e-5
    assert a["max_abs_speed_error"] == 0.004 and a["max_power_gap"] == 0.011
    assert a["failed_goals"] == [] and b["failed_goals"] == ["speed_error", "settled_gait_std"]
    assert pol["max_abs_speed_error"] == 0.0126
    assert seeds_readme_rows(seeds) == [
        "| 0 | bem-calibrated | 0.40 % | +1.10 % | 2.0e-05 | PASS |",
        "| 1 | bem-calibrated | 1.26 % | -1.00 % | 4.9e-02 | FAIL: speed_error, settled_gait_std |",
    ]


# -------------------------------------------------------------------- BEM cache
def _cruise(k=0.3):
    return {"inputs": {"amplitude": 0.4}, "status": "ok", "amplitude": 0.4, "frequency": 1.5,
            "speed": 0.5, "power": 0.1, "thrust": 0.0, "drag": 0.1, "efficiency": 0.2,
            "C_T_net": 0.0, "k": k, "power_constant": 0.8, "cycles": 12,
            "converged": True}  # fmt: skip


@pytest.mark.parametrize(
    "bad",
    [
        {**_cruise(), "k": "abc"},
        {**_cruise(), "k": True},
        {**_cruise(), "speed": float("nan")},
        {**_cruise(), "k": -0.3},
        {**_cruise(), "power_constant": None},
        {**_cruise(), "status": "weird"},
        {"status": "ok"},
        [1, 2, 3],
    ],
)
def test_bad_cache_record_is_set_aside_with_a_warning(tmp_path, bad):
    from training.learning.learn_bem_stages import check_cache

    (tmp_path / "cruise_good.json").write_text(json.dumps(_cruise()))
    text = json.dumps(bad).replace("NaN", "NaN")
    (tmp_path / "cruise_bad.json").write_text(text)
    with pytest.warns(UserWarning, match="cruise_bad.json"):
        aside = check_cache(tmp_path)
    assert [p.name for p in aside] == ["cruise_bad.json.bad"]
    assert (tmp_path / "cruise_good.json").is_file() and not (tmp_path / "cruise_bad.json").exists()


def test_torn_and_bad_episode_records_are_set_aside(tmp_path):
    from training.learning.learn_bem_stages import check_cache

    good = {"inputs": {}, "target": 0.3, "speed_error": -0.01, "failure": None,
            "traces": {"speed": [0.3, 0.31]}, "settled": {"speed": 0.31}}  # fmt: skip
    (tmp_path / "episode_good.json").write_text(json.dumps(good))
    (tmp_path / "episode_torn.json").write_text(json.dumps(good)[:40])
    (tmp_path / "episode_trace.json").write_text(json.dumps({**good, "traces": {"speed": "x"}}))
    with pytest.warns(UserWarning):
        aside = check_cache(tmp_path)
    assert sorted(p.name for p in aside) == ["episode_torn.json.bad", "episode_trace.json.bad"]
    assert check_cache(tmp_path / "missing") == []


def test_a_bad_cruise_record_is_recomputed_not_a_traceback(tmp_path):
    """The transfer study reads the record through the check: the bad record is computed
    again (here: a tiny BEM cruise), and the table is built from numbers."""
    from training.learning.learn_bem_stages import check_cache
    from training.transfer.study import bem_cruise, cache_key

    kw = {"aspect_ratio": 2.0, "lighthill": 0.1, "mass_ratio": 1.0, "chord": 0.1,
          "density": 1000.0, "resolution": "coarse", "steps_per_cycle": 16}  # fmt: skip
    inputs = {"amplitude": 0.4, "frequency": 1.5, "tol": 1e-2, "max_cycles": 3,
              "settle_cycles": 0, **kw}  # fmt: skip
    path = tmp_path / f"{cache_key('cruise', **inputs)}.json"
    path.write_text(json.dumps({**_cruise(k="abc"), "inputs": inputs}))
    with pytest.warns(UserWarning, match="'k' is 'abc'"):
        check_cache(tmp_path)
    rec = bem_cruise(0.4, 1.5, kw, tol=1e-2, max_cycles=3, cache_dir=tmp_path, progress=False,
                     settle_cycles=0)  # fmt: skip
    assert not rec["cached"] and isinstance(rec.get("k", 0.0), float)


# ------------------------------------------------------------------ reuse and resume
def _train_kw(n_timesteps=1024):
    return {"env_kwargs": {"aspect_ratio": 2.0, "lighthill": 0.1}, "n_timesteps": n_timesteps,
            "hyperparams": {"n_envs": 16}, "eval_freq": 0, "save_freq": 256,
            "progress_bar": False}  # fmt: skip


def test_a_rerun_reuses_the_complete_stage_and_resumes_an_interrupted_one(tmp_path):
    from training.learning.learn_bem import _entry
    from training.learning.learn_bem_stages import train_stage

    runs = tmp_path / "runs"
    kw = _train_kw()
    entry = _entry(None, kw["hyperparams"], kw["env_kwargs"], kw["n_timesteps"])
    first, how = train_stage("a", runs, 0, entry, kw)
    assert how == "trained" and (first.run_dir / "model.zip").is_file()
    again, how = train_stage("a", runs, 0, entry, kw)
    assert how == "reused" and again.run_dir == first.run_dir
    assert again.timesteps == first.timesteps
    # another seed or budget is another stage
    _, how = train_stage("a", runs, 1, entry, kw)
    assert how == "trained"
    # interrupted: checkpoints, no model.zip, train.json short of the budget
    (first.run_dir / "model.zip").unlink()
    (first.run_dir / "train.json").unlink()
    resumed, how = train_stage("a", runs, 0, entry, kw)
    assert how == "resumed" and resumed.run_dir == first.run_dir
    assert (first.run_dir / "model.zip").is_file() and resumed.timesteps >= 1024
    assert len(list((runs / "ppo").iterdir())) == 2  # no new folder for a rerun


def test_a_complete_finetune_is_found_by_its_start_run_from_another_directory(
    tmp_path, monkeypatch
):
    """The fine-tune stores its start run as given (relative to where it ran): a rerun from
    another directory still finds it, and never one started from another run."""
    import yaml

    import training.learning.train as train_module
    from training.learning.learn_bem import FINETUNE_CONF, _entry
    from training.learning.learn_bem_stages import train_stage

    runs = tmp_path / "work" / "runs"
    entry = _entry(FINETUNE_CONF, None, {"aspect_ratio": 3.0, "lighthill": 0.08}, None)
    for n, start in ((2, None), (3, "runs/ppo/PitchingSwimmer-v0_1"),
                     (4, "runs/ppo/PitchingSwimmer-v0_2")):  # fmt: skip
        folder = runs / "ppo" / f"PitchingSwimmer-v0_{n}"
        folder.mkdir(parents=True)
        config = {"algo": "ppo", "env_id": "swimenv/PitchingSwimmer-v0", "seed": 0,
                  "hyperparams": entry, "settings": {"init_from": start}}  # fmt: skip
        (folder / "config.yml").write_text(yaml.safe_dump(config, sort_keys=False))
        (folder / "model.zip").write_bytes(b"zip")
        (folder / "train.json").write_text(json.dumps({"timesteps": 3072, "wall_time_s": 9.0}))

    def no_training(*args, **kwargs):
        raise AssertionError("a complete stage was trained again")

    monkeypatch.setattr(train_module, "train", no_training)
    monkeypatch.chdir(tmp_path)  # not the directory the runs were started from
    res, how = train_stage("c", runs, 0, entry,
                           {"init_from": runs / "ppo" / "PitchingSwimmer-v0_2"})  # fmt: skip
    assert how == "reused" and res.run_dir.name == "PitchingSwimmer-v0_4"
    assert res.timesteps == 3072 and res.wall_time == 9.0
    with pytest.raises(AssertionError, match="trained again"):  # another start: trains
        train_stage("c", runs, 0, entry, {"init_from": runs / "ppo" / "PitchingSwimmer-v0_9"})


def test_the_finetune_checkpoints_within_its_budget(monkeypatch, tmp_path):
    import training.learning.learn_bem_stages as stages
    from training.learning.learn_bem import _stages

    seen = {}

    def fake(label, runs_root, seed, entry, train_kw):
        seen[label] = (entry, train_kw)

        class R:
            run_dir, timesteps, wall_time = tmp_path / label, 0, 0.0

        return R(), "trained"

    monkeypatch.setattr(stages, "train_stage", fake)
    _stages({"aspect_ratio": 3.0, "lighthill": 0.08}, tmp_path, 0, False, None, None, None,
            "auto", None, None)  # fmt: skip
    entry, kw = seen["c"]
    assert 0 < kw["save_freq"] <= entry["n_timesteps"] // 2
    assert kw["init_from"] == tmp_path / "b"
    for label in ("a", "b"):
        assert seen[label][0]["env_kwargs"]["aspect_ratio"] == 3.0


# ------------------------------------------------------------------------- threads
def test_pinned_threads_sets_one_blas_and_torch_thread_and_restores():
    import torch

    from training.learning.learn_bem_stages import (
        THREAD_VARIABLES,
        pinned_threads,
        set_blas_threads,
    )

    before = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    torch_before = torch.get_num_threads()
    with pinned_threads():
        assert all(os.environ[k] == "1" for k in THREAD_VARIABLES)
        assert torch.get_num_threads() == 1
        now = set_blas_threads(1)  # returns the counts in force
        assert all(n == 1 for n in now.values())
        code = "import os; print(os.environ['OPENBLAS_NUM_THREADS'])"
        child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert child.stdout.strip() == "1"  # BEM worker processes start with one thread
    assert {k: os.environ.get(k) for k in THREAD_VARIABLES} == before
    assert torch.get_num_threads() == torch_before


# ----------------------------------------------------------------------- calibration
class _Echo:
    """An agent whose action is the target it is shown (obs units)."""

    def predict(self, obs, deterministic=True):
        from swimenv.envs.task import OBS_INDEX

        return np.atleast_2d(obs)[:, OBS_INDEX["target_speed"]].copy(), None


def test_target_corrected_agent_scales_only_the_target():
    from swimenv.envs.task import N_OBS, OBS_INDEX
    from training.learning.learn_bem_calibrate import TargetCorrectedAgent

    agent = TargetCorrectedAgent(_Echo(), [0.2, 0.4], [1.02, 1.04], speed_scale=0.5)
    obs = np.full(N_OBS, 0.3, dtype=np.float32)
    for u_t, c in ((0.1, 1.02), (0.2, 1.02), (0.3, 1.03), (0.4, 1.04), (0.6, 1.04)):
        obs[OBS_INDEX["target_speed"]] = u_t / 0.5
        shown, _ = agent.predict(obs)
        assert shown[0] == pytest.approx(u_t / 0.5 * c, rel=1e-6)
    assert obs[OBS_INDEX["target_speed"]] == pytest.approx(1.2)  # the caller's obs untouched
    for bad in (([0.4, 0.2], [1, 1], 0.5), ([0.2], [np.nan], 0.5), ([0.2], [1.0], 0.0),
                ([], [], 0.5), ([0.2, 0.3], [1.0], 0.5)):  # fmt: skip
        with pytest.raises(ValueError):
            TargetCorrectedAgent(_Echo(), *bad)


class _Alternating:
    """An agent whose action alternates +1 / -1 (a period-2 gait), or a constant."""

    def __init__(self, constant=None):
        self.n, self.constant = 0, constant

    def predict(self, obs, deterministic=True):
        self.n += 1
        value = self.constant if self.constant is not None else (-1.0) ** (self.n + 1)
        return np.array([value, value]), None


def test_the_low_pass_damps_a_period_2_action_and_passes_a_constant():
    from swimenv.envs.task import N_OBS
    from training.learning.learn_bem_calibrate import TargetCorrectedAgent

    obs = np.full(N_OBS, 0.3, dtype=np.float32)
    agent = TargetCorrectedAgent(_Alternating(), [0.2], [1.0], 0.5, smoothing=0.5)
    actions = [agent.predict(obs)[0][0] for _ in range(40)]
    assert actions[0] == 1.0  # the first action of an episode is the policy's own
    assert abs(actions[-1]) == pytest.approx(1 / 3, abs=1e-6)  # +-1 becomes +-1/3
    agent.on_reset(None)
    assert agent.predict(obs)[0][0] == 1.0 - 2 * (len(actions) % 2)  # forgets the last one
    steady = TargetCorrectedAgent(_Alternating(0.25), [0.2], [1.0], 0.5, smoothing=0.5)
    assert all(steady.predict(obs)[0][0] == pytest.approx(0.25) for _ in range(5))
    raw = TargetCorrectedAgent(_Alternating(), [0.2], [1.0], 0.5)
    assert [raw.predict(obs)[0][0] for _ in range(3)] == [1.0, -1.0, 1.0]
    for bad in (-0.1, 1.0, float("nan")):
        with pytest.raises(ValueError, match="smoothing"):
            TargetCorrectedAgent(_Alternating(), [0.2], [1.0], 0.5, smoothing=bad)


@pytest.mark.parametrize("bias", [0.97, 0.985, 1.01])
def test_calibration_removes_a_proportional_speed_bias(monkeypatch, bias):
    """A stand-in BEM that settles at ``bias`` x the target shown (with a small offset that
    grows with speed): the calibration finds c within its tolerance in <= 3 episodes."""
    import training.transfer.policy as policy
    from training.learning.learn_bem_calibrate import calibrate, calibration_speeds

    calls = []

    def episode(agent, target, env_kwargs, cycles, settle, label, cache_dir, progress):
        c = float(agent.factor(target))
        u = bias * c * target * (1.0 - 0.02 * target)
        calls.append(label)
        return {"speed_error": u / target - 1.0, "failure": None}

    monkeypatch.setattr(policy, "policy_episode", episode)
    speeds = calibration_speeds([0.15, 0.33, 0.51], (0.08, 0.66))
    assert len(speeds) == 4 and speeds[0] < 0.15 and speeds[-1] > 0.51
    assert not any(np.isclose(speeds, t).any() for t in (0.15, 0.33, 0.51))
    cal = calibrate(_Echo(), "p", {}, 0.66, speeds)
    for u, c in zip(speeds, cal["factors"], strict=True):
        assert abs(bias * c * (1.0 - 0.02 * u) - 1.0) <= 0.0025
    assert len(calls) <= 3 * len(speeds)
    assert all(len(p["episodes"]) <= 3 for p in cal["points"])


def _kinked(u):
    """A factor curve with a kink: flat to 0.58 m/s, then rising 1.2 per m/s (the BEM/surrogate
    speed ratio once the gait's frequency sits at its bound)."""
    return 1.0 + 1.2 * max(u - 0.58, 0.0)


def _stand_in_bem(monkeypatch, curve):
    """A stand-in BEM that settles at c U_t / curve(U_t): the right factor is curve(U_t)."""
    import training.transfer.policy as policy

    calls = []

    def episode(agent, target, env_kwargs, cycles, settle, label, cache_dir, progress):
        calls.append(float(target))
        c = float(agent.factor(target))
        return {"speed_error": c / curve(target) - 1.0, "failure": None}

    monkeypatch.setattr(policy, "policy_episode", episode)
    return calls


def test_adaptive_calibration_finds_a_kink_between_far_neighbours(monkeypatch):
    """Four log-spaced speeds put the kink inside the top interval, where interpolation
    overshoots at the top target by > 1 %; the adaptive points resolve it to within the
    speed goal, and no calibration episode swims at (or within 2 % of) a target."""
    from training.learning.learn_bem_calibrate import TargetCorrectedAgent, calibrate
    from training.learning.learn_bem_calibrate import calibration_speeds as speeds_for

    targets = [0.2, 0.42, 0.62]
    speeds = speeds_for(targets, (0.1, 0.75))
    calls = _stand_in_bem(monkeypatch, _kinked)
    coarse = calibrate(_Echo(), "p", {}, 0.75, speeds)  # no targets: no refinement
    assert len(coarse["speeds"]) == 4
    coarse_agent = TargetCorrectedAgent(_Echo(), coarse["speeds"], coarse["factors"], 0.75)
    assert max(abs(coarse_agent.factor(t) / _kinked(t) - 1) for t in targets) > 0.01
    calls.clear()
    cal = calibrate(_Echo(), "p", {}, 0.75, speeds, targets=targets)
    assert 4 < len(cal["speeds"]) <= cal["max_points"]
    assert np.all(np.diff(cal["speeds"]) > 0)
    assert any(0.58 < r["speed"] < speeds[-1] for r in cal["refinements"])
    agent = TargetCorrectedAgent(_Echo(), cal["speeds"], cal["factors"], 0.75)
    for t in targets:
        assert abs(agent.factor(t) / _kinked(t) - 1) <= 0.0075  # goal 1 %, less c's own tol
    assert all(abs(u / t - 1) >= 0.02 for u in calls for t in targets)  # never at a target
    for u, c in zip(cal["speeds"], cal["factors"], strict=True):  # each point converged
        assert abs(c / _kinked(u) - 1) <= 0.0025


def test_adaptive_calibration_adds_nothing_where_the_factor_is_smooth(monkeypatch):
    """Factor steps below ``refine_step`` between neighbours (as at AR 1.5-3) add no point,
    so such a calibration is the four-point one."""
    from training.learning.learn_bem_calibrate import calibrate, calibration_speeds

    def curve(u):
        return 1.0 + 0.03 * u

    targets = [0.15, 0.33, 0.51]
    speeds = calibration_speeds(targets, (0.08, 0.66))
    _stand_in_bem(monkeypatch, curve)
    cal = calibrate(_Echo(), "p", {}, 0.66, speeds, targets=targets)
    assert cal["speeds"] == speeds and cal["refinements"] == []
    with pytest.raises(ValueError, match="max_points"):
        calibrate(_Echo(), "p", {}, 0.66, speeds, targets=targets, max_points=3)
    with pytest.raises(ValueError, match="positive"):
        calibrate(_Echo(), "p", {}, 0.66, speeds, targets=targets, refine_tol=0.0)


def test_inner_speed_keeps_off_the_targets():
    from training.learning.learn_bem_calibrate import inner_speed

    assert inner_speed(0.4, 0.9, [0.2]) == pytest.approx(0.6)  # the geometric midpoint
    u = inner_speed(0.4, 0.9, [0.6])  # the midpoint is a target: moved off it
    assert u is not None and 0.4 < u < 0.9 and abs(u / 0.6 - 1) >= 0.02
    assert inner_speed(0.5, 0.51, [0.2]) is None  # too narrow to split
    assert inner_speed(0.5, 0.52, [0.5 * 1.04**0.35, 0.5 * 1.04**0.5, 0.5 * 1.04**0.65]) is None


# ------------------------------------------------------------------------ results
def test_committed_learn_results_hold_no_machine_paths():
    folder = ROOT / "benchmarks" / "results" / "learn_bem"
    files = sorted(folder.rglob("*.json"))
    assert files
    for path in files:
        text = path.read_text()
        assert not re.search(r'"/(work|tmp|home|root|Users)/', text), path
    summary = json.loads((folder / "learn.json").read_text())
    assert summary["finetune_conf"] == "training/hyperparams/ppo_bem.yml"


def test_learn_help_group_title_says_the_fact():
    from training.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    titles = [g.title for g in sub.choices["learn"]._action_groups]
    assert any(t and t.startswith("--backend bem") for t in titles)
    assert not any(t and re.search(r"issue\s*\d", t, re.I) for t in titles)
