"""``swimenv learn --gait``: the family through the CLI, the run folders and the BEM side."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from solver.gait import FAMILIES
from swimenv.envs.config import SURROGATE_GAITS

#: A cheap BEM for the training and episode checks (the coarse mesh, few steps).
CHEAP_BEM = {
    "backend": "bem",
    "resolution": "coarse",
    "steps_per_cycle": 10,
    "max_episode_steps": 4,
}
TINY_PPO = {"n_envs": 1, "n_steps": 4, "batch_size": 4, "n_epochs": 1}


def test_learn_cli_refuses_an_unknown_family_naming_the_choices(capsys):
    from training.cli import build_parser

    with pytest.raises(SystemExit):
        build_parser().parse_args(["learn", "--gait", "zigzag"])
    err = capsys.readouterr().err
    assert "zigzag" in err and all(name in err for name in FAMILIES)
    args = build_parser().parse_args(["learn", "--gait", "shaped", "--backend", "bem"])
    assert args.gait == "shaped" and args.backend == "bem"
    assert build_parser().parse_args(["learn"]).gait == "sine"  # the default: today's job


def test_train_cli_refuses_an_unknown_family(capsys):
    from training.learning.train import build_train_parser

    with pytest.raises(SystemExit):
        build_train_parser().parse_args(["--gait", "square"])
    err = capsys.readouterr().err
    assert "square" in err and all(name in err for name in FAMILIES)


def test_gait_kwargs_leave_the_sine_runs_as_they_were():
    from training.learning.learn_gait import gait_kwargs

    assert gait_kwargs("sine") == {}
    assert gait_kwargs("fourier") == {"gait": "fourier"}
    with pytest.raises(ValueError, match="shaped"):
        gait_kwargs("triangle")


def _fake_run(root, gait):
    run_dir = root / "ppo" / "PitchingSwimmer-v0_1"
    run_dir.mkdir(parents=True)
    env_kwargs = {"aspect_ratio": 2.0} | ({"gait": gait} if gait != "sine" else {})
    config = {
        "algo": "ppo",
        "env_id": "swimenv/PitchingSwimmer-v0",
        "seed": 0,
        "hyperparams": {"n_timesteps": 8, "env_kwargs": env_kwargs},
    }
    (run_dir / "config.yml").write_text(yaml.safe_dump(config))
    return run_dir


@pytest.mark.parametrize(
    ("stored", "given"), [("shaped", "fourier"), ("sine", "shaped"), ("intermittent", "sine")]
)
def test_resume_with_another_family_is_refused_before_anything_runs(tmp_path, stored, given):
    from training.learning.train import train

    run_dir = _fake_run(tmp_path, stored)
    before = sorted(p.name for p in run_dir.iterdir())
    with pytest.raises(ValueError, match=f"plays the '{stored}' gait family.*not '{given}'"):
        train("ppo", resume=run_dir, env_kwargs={"gait": given})
    assert sorted(p.name for p in run_dir.iterdir()) == before  # nothing written


def test_resume_check_accepts_the_runs_own_family(tmp_path):
    from training.learning.train_args import check_resume_gait, gait_of

    check_resume_gait(_fake_run(tmp_path, "shaped"), "shaped")
    assert gait_of({"env_kwargs": {}}) == "sine"


def test_the_familys_width_reaches_the_policy_and_the_run_folder_records_it(tmp_path):
    """A tiny PPO run on the (coarse) BEM playing the fourier family: the policy's action
    has the family's width, config.yml and train.json name the family."""
    from stable_baselines3 import PPO

    from training.learning.train import train

    res = train(
        "ppo",
        env_kwargs={**CHEAP_BEM, "gait": "fourier"},
        hyperparams=TINY_PPO,
        n_timesteps=4,
        runs_root=tmp_path,
        eval_freq=0,
        save_freq=0,
        progress_bar=False,
        vec_env="dummy",
    )
    model = PPO.load(res.model_path, device="cpu")
    assert model.action_space.shape == (FAMILIES["fourier"].width,) == (4,)
    config = yaml.safe_load((res.run_dir / "config.yml").read_text())
    assert config["hyperparams"]["env_kwargs"]["gait"] == "fourier"
    assert json.loads((res.run_dir / "train.json").read_text())["gait"] == "fourier"
    # and a sine run's train.json says sine
    from training.learning.run_folder import RunFolder, write_summary

    run = RunFolder(tmp_path, "ppo", "swimenv/PitchingSwimmer-v0", 0, {"env_kwargs": {}}, {})
    assert write_summary(run, 1, 0.0, 0.0, None, 1)["gait"] == "sine"


class _Hold:
    """An agent that always plays one action (the middle of the box)."""

    def __init__(self, width):
        self.action = np.zeros(width, dtype=np.float32)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.broadcast_to(self.action, (*np.shape(obs)[:-1], self.action.size)), state


def test_gait_episode_on_the_bem_records_the_shape_and_the_equal_speed_power(tmp_path):
    from training.learning.learn_gait_eval import gait_episode

    kw = {k: v for k, v in CHEAP_BEM.items() if k != "max_episode_steps"} | {"gait": "shaped"}
    row = gait_episode(
        _Hold(3), 0.3, kw, "shaped", cycles=3, settle=2, label="hold", cache_dir=tmp_path
    )
    assert row["gait"]["shape"] == [pytest.approx(2.0)]  # the middle of S in [0, 4]
    scale = 0.3 / row["speed"]
    assert row["power_equal_speed"] == pytest.approx(row["power"] * scale**3)
    assert row["gait_at_target"]["frequency"] == pytest.approx(row["gait"]["frequency"] * scale)
    assert set(row["settled_std"]) == {"frequency", "amplitude", "shape"}
    again = gait_episode(
        _Hold(3), 0.3, kw, "shaped", cycles=3, settle=2, label="hold", cache_dir=tmp_path
    )
    assert again["power"] == row["power"]  # from the cache
    assert len(list(tmp_path.glob("gaitep_*.json"))) == 1


def _search_file(tmp_path, targets, aspect_ratio=2.0):
    """A search.json in the direct search's schema (training.study.gait_search)."""

    def row(family, i, t, shape):
        return {
            "family": family,
            "target": t,
            "feasible": True,
            "power": 0.01 * (1 + i),
            "frequency": 1.0 + i,
            "amplitude": 0.3,
            "shape": shape,
            "fine": {"power": 0.011 * (1 + i)},
        }

    data = {
        "schema": 1,
        "what": "direct search",
        "task": {
            "aspect_ratio": aspect_ratio,
            "lighthill": 0.1,
            "resolution": "rl",
            "fine_resolution": "paper",
        },
        "targets": targets,
        "families": {
            "sine": {"targets": [row("sine", i, t, []) for i, t in enumerate(targets)]},
            "shaped": {"targets": [row("shaped", i, t, [1.5]) for i, t in enumerate(targets)]},
        },
    }
    path = tmp_path / "search.json"
    path.write_text(json.dumps(data))
    return path


def test_load_search_matches_the_targets_and_says_what_is_missing(tmp_path):
    from training.learning.learn_gait_eval import load_search

    path = _search_file(tmp_path, [0.144, 0.326])
    got = load_search(path, "shaped", 2.0, 0.1, targets=[0.144, 0.2, 0.326])
    assert [r and r["frequency"] for r in got["per_target"]] == [1.0, None, 2.0]
    assert got["per_target"][0]["fine_power"] == pytest.approx(0.011)
    assert got["per_target"][2]["search_sine_power"] == pytest.approx(0.02)
    assert load_search(path, "fourier", 2.0, 0.1) is None
    with pytest.raises(ValueError, match="no fourier family"):
        load_search(path, "fourier", 2.0, 0.1, required=True)
    with pytest.raises(ValueError, match="not AR 4"):
        load_search(path, "shaped", 4.0, 0.1, required=True)
    with pytest.raises(ValueError, match="no such file"):
        load_search(tmp_path / "none.json", "shaped", 2.0, 0.1, required=True)


def test_resolution_error_is_the_rl_over_paper_ratio_and_sets_the_finding(monkeypatch):
    from swimenv.envs.config import SwimmerConfig
    from training.learning import learn_gait_eval as ev

    # rl power: learned 1.0, sine 1.1; paper: learned 1.0, sine 1.0 -> rl says -9.1 % of it
    power = {
        ("shaped", "rl"): 1.0,
        ("sine", "rl"): 1.1,
        ("shaped", "paper"): 1.0,
        ("sine", "paper"): 1.0,
    }
    calls = []

    def fake(family, amplitude, shape, target, config, level, cache):
        calls.append((family, level))
        return {
            "frequency": 1.0,
            "power": power[(family, level)],
            "f_in_box": True,
            "converged": True,
            "error": None,
        }

    monkeypatch.setattr(ev, "stroke_power", fake)
    learned = {
        "power_equal_speed": 0.9,
        "speed": 0.3,
        "speed_error": 0.0,
        "settled_std": {},
        "steady": True,
        "failure": None,
        "gait_at_target": {"frequency": 1.2, "amplitude": 0.3, "shape": [1.0]},
    }
    sine = {"frequency": 1.3, "amplitude": 0.3, "power": 1.0}
    opt = {"frequency": 1.1, "amplitude": 0.3, "shape": [2.0], "power": 0.95, "fine_power": 1.0}
    strokes = ev.target_strokes(
        learned, sine, opt, "shaped", SwimmerConfig(), 0.3, ev.CHECK_LEVELS, None
    )
    assert ("shaped", "rl") in calls and len(calls) == 4  # the optimum's come from the search
    row = ev.compare_target(0.3, learned, sine, opt, strokes)
    assert row["difference"]["learned_vs_sine"] == pytest.approx(1.0 / 1.1 - 1.0)
    assert row["resolution_error"]["learned_vs_sine"] == pytest.approx(1.0 / 1.1 - 1.0)
    assert row["finding"]["learned_vs_sine"] is False  # the paper level sees no difference
    assert row["difference"]["learned_vs_optimum"] == pytest.approx(1.0 / 0.95 - 1.0)
    assert row["resolution_error"]["learned_vs_optimum"] == pytest.approx(1.0 / 0.95 - 1.0)
    power[("sine", "rl")] = 1.3  # the rl preset now overstates the sine by 8 %
    power[("sine", "paper")] = 1.2
    strokes = ev.target_strokes(
        learned, sine, None, "shaped", SwimmerConfig(), 0.3, ev.CHECK_LEVELS, None
    )
    row = ev.compare_target(0.3, learned, sine, None, strokes)
    assert row["difference"]["learned_vs_sine"] == pytest.approx(1.0 / 1.3 - 1.0)
    assert row["resolution_error"]["learned_vs_sine"] == pytest.approx(1.2 / 1.3 - 1.0)
    assert row["finding"]["learned_vs_sine"] is True  # -23 % and -17 %, 6 points apart
    assert row["difference_paper"]["learned_vs_sine"] == pytest.approx(1.0 / 1.2 - 1.0)
    assert "learned_vs_optimum" not in row["difference"]  # no optimum: not compared
    strokes = ev.target_strokes(
        learned, sine, None, "shaped", SwimmerConfig(), 0.3, ev.CHECK_LEVELS[:1], None
    )
    row = ev.compare_target(0.3, learned, sine, None, strokes)
    assert row["resolution_error"]["learned_vs_sine"] is None  # no check: no verdict
    assert row["finding"]["learned_vs_sine"] is None


@pytest.mark.parametrize(
    ("coarse", "fine", "found"),
    [
        (0.032, 0.024, True),
        (-0.378, -0.003, False),
        (-0.185, 0.070, False),
        (0.0, 0.0, False),
        (-0.20, -0.12, True),
        (-0.20, -0.09, False),
    ],
)
def test_a_finding_needs_one_sign_on_both_levels_each_beyond_their_gap(coarse, fine, found):
    from training.learning.learn_gait_eval import is_finding

    assert is_finding(coarse, fine) is found


def test_readme_table_is_the_committed_results():
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    sys.path.insert(0, str(root / "benchmarks"))
    from learn_gait import readme_rows

    index = json.loads((root / "benchmarks/results/learn_gait/learn_gait.json").read_text())
    readme = (root / "README.md").read_text()
    rows = readme_rows(index)
    assert len(rows) == 3 * len(index["families"]) >= 3
    for row in rows:
        assert row in readme, f"README's learn --gait table is stale: expected {row!r}"


def test_check_gait_task_refuses_a_missing_search_file(tmp_path):
    from training.learning.learn_gait import check_gait_task

    if "shaped" not in SURROGATE_GAITS:
        with pytest.raises(ValueError, match="surrogate"):
            check_gait_task("shaped", 2.0, 0.1, "bem")
        return
    with pytest.raises(ValueError, match="no such file"):
        check_gait_task("shaped", 2.0, 0.1, "bem", search=tmp_path / "none.json")


def test_stroke_figure_and_table_from_a_summary(tmp_path):
    from training.learning.learn_gait_eval import compare_target
    from training.learning.learn_gait_report import learn_gait_table, plot_strokes

    row = {
        "power_equal_speed": 0.02,
        "speed": 0.3,
        "speed_error": 0.01,
        "settled_std": {"shape": 0.0},
        "steady": True,
        "failure": None,
        "gait_at_target": {"frequency": 1.2, "amplitude": 0.3, "shape": [2.5]},
    }
    sine = {"frequency": 1.3, "amplitude": 0.35, "power": 0.021}
    opt = {"frequency": 1.1, "amplitude": 0.32, "shape": [1.5], "power": 0.0195}
    strokes = {
        "learned": {"rl": {"power": 0.02, "error": None}},
        "sine": {"rl": {"power": 0.021, "error": None}},
    }
    comps = [compare_target(0.3, row, sine, opt, strokes)]
    summary = {
        "task": {"gait": "shaped", "resolution": "rl", "aspect_ratio": 2.0, "lighthill": 0.1},
        "comparisons": comps,
        "policies": {"bem-finetuned": {"per_target": [row]}},
    }
    path = plot_strokes(summary, tmp_path / "strokes.png")
    assert path.stat().st_size > 10_000
    assert learn_gait_table(summary).row_count == 1


@pytest.mark.slow
@pytest.mark.skipif("shaped" not in SURROGATE_GAITS, reason="the surrogate runs no shaped gait")
def test_learn_gait_shaped_end_to_end_writes_the_expected_files(tmp_path):
    """The whole job at toy budgets: surrogate stage, BEM fine-tune, BEM evaluation against
    the best sinusoid and a given search file, the resolution check, the files."""
    from training.learning.learn_gait import POLICIES, run_learn_gait

    search = _search_file(tmp_path, [])
    summary = run_learn_gait(
        "shaped",
        out_dir=tmp_path / "out",
        runs_root=tmp_path / "runs",
        surrogate_timesteps=512,
        finetune_timesteps=8,
        n_bem_envs=1,
        n_targets=2,
        cycles=3,
        settle=2,
        progress=False,
        hyperparams={"n_envs": 16},
        search=search,
    )
    assert list(summary["policies"]) == list(POLICIES)
    for c in summary["comparisons"]:
        assert np.isfinite(c["difference"]["learned_vs_sine"])
        assert np.isfinite(c["resolution_error"]["learned_vs_sine"])
    for name in ("learn_gait.json", "learn_gait_strokes.png"):
        assert (tmp_path / "out" / name).exists()
    runs = {
        p.name: json.loads((p / "train.json").read_text())["gait"]
        for p in (tmp_path / "runs" / "ppo").iterdir()
    }
    assert set(runs.values()) == {"shaped"} and len(runs) == 2


@pytest.mark.slow
def test_learn_gait_shaped_on_the_surrogate_writes_the_expected_files(tmp_path):
    """``swimenv learn --gait shaped`` (surrogate backend) at a toy budget: the run folder
    names the family, the policy has its width, learn.json and the evaluation are written."""
    from stable_baselines3 import PPO

    from training.cli import main

    out, runs = tmp_path / "out", tmp_path / "runs"
    argv = ["learn", "--gait", "shaped", "--coefficients", "experimental", "--timesteps",
            "1024", "--n-envs", "16", "--n-targets", "1", "--tracking-changes", "0", "--out",
            str(out), "--runs", str(runs), "--no-progress-bar"]  # fmt: skip
    assert main(argv) == 0
    summary = json.loads((out / "learn.json").read_text())
    assert summary["task"]["gait"] == "shaped"
    result = summary["results"]["experimental"]
    assert len(result["per_target"]) == 1
    assert (out / "experimental" / "evaluation.json").exists()
    run_dir = next((runs / "ppo").iterdir())
    assert json.loads((run_dir / "train.json").read_text())["gait"] == "shaped"
    model = PPO.load(run_dir / "model.zip", device="cpu")
    assert model.action_space.shape == (FAMILIES["shaped"].width,)
