"""Hostile files and interrupted runs: corrupted case files, sweep resume with
other settings, malicious configs and pickles, CLI failures, file modes, kill-and-resume of
a sweep and of a training run."""

from __future__ import annotations

import csv
import io
import json
import os
import pickle
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import swimenv
from training import cli
from training.common.cases import CaseFileError, read_case, scan_cases
from training.common.io import atomic_write_json, atomic_write_text
from training.study.fit import fit_sweep
from training.study.sweep import grid, run_case, write_json_atomic, write_table

ROOT = Path(__file__).resolve().parents[1]
TINY_PPO = {"n_envs": 8, "n_steps": 32, "batch_size": 128, "n_epochs": 1}
EVIL_POLICY = "nn.functional.torch.os.system('touch {marker}')"


def _write_cases(folder: Path, cases, **changes) -> list[dict]:
    """Surrogate records of ``cases`` written as a sweep would (``changes`` edit them)."""
    recs = []
    for case in cases:
        rec = {**run_case(case, backend="surrogate"), **changes}
        write_json_atomic(folder / "cases" / f"{case.key}.json", rec)
        recs.append(rec)
    return recs


def _table(path: Path) -> list[dict]:
    """results.csv without its wall-time column (the only field that differs between runs)."""
    with open(path, newline="") as fh:
        return [{k: v for k, v in row.items() if k != "wall_time"} for row in csv.DictReader(fh)]


# the corruptions of the hostile pass, by what the file holds
CORRUPT = {
    "list": b"[1, 2]",
    "string": b'"just a string"',
    "status_only": b'{"status": "ok"}',
    "binary": bytes(range(256)),
    "truncated": None,  # the first half of a real record
    "nan_and_text": None,  # status ok, NaN speed, C_T "abc"
}


def _corrupt(path: Path, how: str) -> None:
    rec = json.loads(path.read_text())
    if how == "truncated":
        data = path.read_bytes()[: len(path.read_bytes()) // 2]
    elif how == "nan_and_text":
        rec.update(speed=float("nan"), C_T="abc")
        data = json.dumps(rec).encode()  # json writes NaN, which json.loads accepts
    else:
        data = CORRUPT[how]
    path.write_bytes(data)


def test_every_corruption_is_an_error_naming_the_file(tmp_path):
    (case,) = grid([2.0], [0.4], [1.0], [0.1])
    for how in CORRUPT:
        _write_cases(tmp_path, [case])
        path = tmp_path / "cases" / f"{case.key}.json"
        _corrupt(path, how)
        with pytest.raises(CaseFileError, match=re.escape(str(path))):
            read_case(path)
    # a valid record passes, and the committed study is valid throughout
    _write_cases(tmp_path, [case])
    assert read_case(tmp_path / "cases" / f"{case.key}.json")["status"] == "ok"
    records, bad = scan_cases(ROOT / "benchmarks" / "results" / "study")
    assert len(records) >= 50 and bad == []


def test_sweep_reruns_corrupted_case_files_and_names_them(tmp_path, capsys):
    cases = grid([1.0, 2.0, 4.0, 8.0, 12.0, 1000.0], [0.3], [1.0], [0.1])
    args = ["sweep", "--out", str(tmp_path), "--backend", "surrogate", "--workers", "1",
            "--no-progress", "--aspect-ratio", "1", "2", "4", "8", "12", "1000",
            "--amplitude", "0.3", "--frequency", "1", "--lighthill", "0.1"]  # fmt: skip
    assert cli.main(args) == 0
    clean = _table(tmp_path / "results.csv")
    for case, how in zip(cases, CORRUPT, strict=True):
        _corrupt(tmp_path / "cases" / f"{case.key}.json", how)
    capsys.readouterr()
    assert cli.main(args) == 0
    err = capsys.readouterr().err
    for case in cases:
        assert f"{case.key}.json" in err, err  # each bad file is named...
    assert err.count("rerunning it") == len(cases)  # ...and rerun
    assert _table(tmp_path / "results.csv") == clean
    records, bad = scan_cases(tmp_path)
    assert len(records) == len(cases) and not bad


def test_fit_skips_bad_case_files_by_name_with_a_count(tmp_path, capsys):
    cases = grid([1.0, 2.0, 6.0, 1000.0], [0.2, 0.6], [1.0], [0.1])[:8] + grid(
        [3.0], [0.4], [1.0], [0.05]
    )
    _write_cases(tmp_path, cases)
    bad = {cases[0].key: "truncated", cases[1].key: "list", cases[2].key: "status_only"}
    for key, how in bad.items():
        _corrupt(tmp_path / "cases" / f"{key}.json", how)
    capsys.readouterr()
    study = fit_sweep(tmp_path, name="refit", plots=False)
    err = capsys.readouterr().err
    assert study["n_cases"] == len(cases) - len(bad)
    assert f"skipped {len(bad)} of {len(cases)} case files" in err
    for key in bad:
        assert f"{key}.json" in err
    assert sorted(Path(p).stem for p in study["skipped_files"]) == sorted(bad)


def test_sweep_resume_with_other_settings_is_an_error_unless_overwrite(tmp_path, capsys):
    cases = grid([1.0, 2.0], [0.3], [1.0], [0.1])
    # a "BEM" folder: records naming the BEM at coarse resolution, 50 steps per cycle
    _write_cases(tmp_path, cases, solver="bem", resolution="coarse", steps_per_cycle=50)
    write_table(tmp_path)
    atomic_write_json(tmp_path / "sweep.json", {"options": {"backend": "bem", "tol": 1e-5}})
    before = {p.name: p.read_bytes() for p in (tmp_path / "results.csv", tmp_path / "sweep.json")}
    args = ["sweep", "--out", str(tmp_path), "--backend", "surrogate", "--workers", "1",
            "--no-progress", "--aspect-ratio", "1", "2", "--amplitude", "0.3", "--frequency",
            "1", "--lighthill", "0.1"]  # fmt: skip
    capsys.readouterr()
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("swimenv sweep: error:") and "\n" not in err
    assert "--overwrite" in err and "new --out folder" in err and "solver bem" in err
    after = {p.name: p.read_bytes() for p in (tmp_path / "results.csv", tmp_path / "sweep.json")}
    assert after == before  # nothing computed, nothing rewritten
    # another tolerance is another setting too
    _write_cases(tmp_path, cases)
    assert cli.main([*args, "--tol", "1e-4"]) == 2
    assert "tol 1e-05" in capsys.readouterr().err
    # --overwrite reruns them with the asked settings
    _write_cases(tmp_path, cases, solver="bem", resolution="coarse", steps_per_cycle=50)
    assert cli.main([*args, "--overwrite"]) == 0
    records, _ = scan_cases(tmp_path)
    assert [r["solver"] for r in records] == ["surrogate", "surrogate"]
    assert {row["solver"] for row in _table(tmp_path / "results.csv")} == {"surrogate"}


def test_killed_tiny_sweep_resumes_to_the_uninterrupted_results_csv(tmp_path):
    grid_args = ["--aspect-ratio", "1", "2", "4", "8", "1000", "--amplitude", "0.2", "0.4",
                 "0.6", "--lighthill", "0.05", "0.15", "--frequency", "1"]  # fmt: skip
    n_cases = 5 * 3 * 2
    base = [sys.executable, "-m", "training.study.sweep", "--backend", "surrogate", "--workers",
        "1",
            "--no-progress", *grid_args]  # fmt: skip
    killed = tmp_path / "killed"
    proc = subprocess.Popen([*base, "--out", str(killed)], cwd=ROOT, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    deadline, cases_dir = time.time() + 120, killed / "cases"
    while time.time() < deadline and proc.poll() is None:
        if cases_dir.is_dir() and len(list(cases_dir.glob("*.json"))) >= 2:
            break
        time.sleep(0.002)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = len(scan_cases(killed)[0])
    assert 0 < done < n_cases, "the sweep was not interrupted mid-way"
    assert not (killed / "results.csv").exists()
    run = subprocess.run([*base, "--out", str(killed)], cwd=ROOT, capture_output=True,
                         text=True, timeout=240)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    clean = tmp_path / "clean"
    run = subprocess.run([*base, "--out", str(clean)], cwd=ROOT, capture_output=True, timeout=240)
    assert run.returncode == 0
    assert _table(killed / "results.csv") == _table(clean / "results.csv")
    assert len(_table(clean / "results.csv")) == n_cases


# ------------------------------------------------------------- malicious configs and pickles
class _Evil:
    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def _tiny_model_folder(folder: Path, marker: Path) -> Path:
    """A run folder: a real model.zip, a config.yml and a malicious vecnormalize.pkl."""
    from stable_baselines3 import PPO

    from swimenv.sb3 import SwimmerVecEnv

    folder.mkdir(parents=True)
    model = PPO("MlpPolicy", SwimmerVecEnv(num_envs=2), n_steps=16, batch_size=32, device="cpu")
    model.save(folder / "model.zip")
    (folder / "vecnormalize.pkl").write_bytes(pickle.dumps(_Evil(marker)))
    config = {"algo": "ppo", "env_id": swimenv.ENV_ID, "seed": 0, "hyperparams": {}}
    atomic_write_text(folder / "config.yml", yaml.safe_dump(config))
    return folder


def test_malicious_config_is_refused_and_runs_nothing(tmp_path, capsys):
    marker = tmp_path / "MARKER"
    conf = tmp_path / "evil.yml"
    evil = EVIL_POLICY.format(marker=marker)
    conf.write_text(yaml.safe_dump({swimenv.ENV_ID: {"n_timesteps": 64, "policy_kwargs": evil}}))
    runs = tmp_path / "runs"
    rc = cli.main(["train", "--conf-file", str(conf), "--runs", str(runs), "--no-progress-bar"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and err.startswith("swimenv train: error:") and "\n" not in err
    assert "policy_kwargs" in err and not marker.exists()
    assert not list(runs.glob("*/*"))  # no run folder made for a refused entry
    # the same string in a run folder's config.yml: --resume refuses it too
    folder = tmp_path / "run"
    folder.mkdir()
    config = {"algo": "ppo", "env_id": swimenv.ENV_ID, "seed": 0,
              "hyperparams": {"n_timesteps": 64, "policy_kwargs": evil}}  # fmt: skip
    (folder / "config.yml").write_text(yaml.safe_dump(config))
    from training.learning.train import main

    assert main(["--resume", str(folder), "--no-progress-bar"]) == 2
    assert "policy_kwargs" in capsys.readouterr().err and not marker.exists()


def test_malicious_vecnormalize_pickle_is_refused_everywhere(tmp_path, capsys):
    marker = tmp_path / "MARKER"
    folder = _tiny_model_folder(tmp_path / "run", marker)
    for argv in (
        ["evaluate", str(folder), "--out", str(tmp_path / "ev")],
        ["evaluate", str(folder), "--trust", "--out", str(tmp_path / "ev")],
        ["transfer", str(folder), "--out", str(tmp_path / "tr"), "--no-progress-bar"],
    ):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert "refused to load" in err and "vecnormalize.pkl" in err and "\n" not in err
        assert not marker.exists(), argv
    # a checkpoint with such statistics: resume skips it, and with no other it stops
    ck = folder / "checkpoints"
    ck.mkdir()
    (folder / "model.zip").rename(ck / "rl_model_64_steps.zip")
    (folder / "vecnormalize.pkl").rename(ck / "rl_model_vecnormalize_64_steps.pkl")
    config = {"algo": "ppo", "env_id": swimenv.ENV_ID, "seed": 0,
              "hyperparams": {**TINY_PPO, "normalize": True, "n_timesteps": 512}}  # fmt: skip
    (folder / "config.yml").write_text(yaml.safe_dump(config))
    with pytest.warns(UserWarning, match="pickle"):
        rc = cli.main(["train", "--resume", str(folder), "--no-progress-bar"])
    err = capsys.readouterr().err
    assert rc == 2 and "refused to load" in err and not marker.exists()


def test_loading_a_run_folders_model_warns_unless_trusted(tmp_path):
    import warnings

    from agents.learned import load_agent

    folder = _tiny_model_folder(tmp_path / "run", tmp_path / "MARKER")
    (folder / "vecnormalize.pkl").unlink()
    with pytest.warns(UserWarning, match="pickle") as record:
        load_agent(folder)
    assert len([w for w in record if "pickle" in str(w.message)]) == 1  # once per load
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_agent(folder, trusted=True)
    from training.transfer.policy import load_policy

    with pytest.warns(UserWarning, match="pickle"):  # transfer DIR: no silent trust
        load_policy(folder)


# ------------------------------------------------------------------------- CLI failures
def test_cli_failures_are_one_line_and_exit_2(tmp_path, capsys):
    empty = tmp_path / "empty"
    empty.mkdir()
    assert cli.main(["evaluate", str(empty), "--out", str(tmp_path / "ev")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("swimenv evaluate: error:") and "\n" not in err
    assert "model.zip" in err and "pickle" not in err  # the missing file before the warning
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "config.yml").write_text(yaml.safe_dump({"algo": "ppo", "env_id": "x", "seed": 0}))
    (bad / "model.zip").write_bytes(b"")
    for argv in (["evaluate", str(bad)], ["train", "--resume", str(bad)]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert "hyperparams" in err and "\n" not in err, err
    (bad / "config.yml").write_text("algo: [unclosed\n")
    assert cli.main(["train", "--resume", str(bad)]) == 2
    err = capsys.readouterr().err.strip()
    assert "not valid YAML" in err and "\n" not in err
    assert cli.main(["fit", "--sweep", str(empty)]) == 2
    assert "\n" not in capsys.readouterr().err.strip()
    from training.learning.train import main

    assert main(["--resume", str(empty)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("swimenv-train: error:") and "config.yml" in err and "\n" not in err


def test_unexpected_exceptions_keep_their_traceback(monkeypatch):
    import training.study.fit

    def boom(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr(training.study.fit, "fit_sweep", boom)
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["fit", "--sweep", "nowhere"])


# ---------------------------------------------------------------------------- file modes
def test_atomic_writes_respect_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        path = atomic_write_text(tmp_path / "a.txt", "x")
        assert path.stat().st_mode & 0o777 == 0o640
        _write_cases(tmp_path, grid([2.0], [0.4], [1.0], [0.1]))
        table = write_table(tmp_path)
        os.umask(0o002)
        loose = atomic_write_json(tmp_path / "b.json", {"a": 1})
    finally:
        os.umask(old)
    assert table.stat().st_mode & 0o777 == 0o640
    assert all(p.stat().st_mode & 0o777 == 0o640 for p in (tmp_path / "cases").glob("*.json"))
    assert loose.stat().st_mode & 0o777 == 0o664


# --------------------------------------------------------------------- training resume
def test_training_resume_falls_back_and_continues_its_logs(tmp_path, capsys):
    from training.learning.train import train

    first = train("ppo", hyperparams=TINY_PPO, n_timesteps=2048, runs_root=tmp_path,
                  eval_freq=512, n_eval_episodes=1, save_freq=512, progress_bar=False)  # fmt: skip
    d = first.run_dir
    ck = d / "checkpoints"
    monitor_rows = (d / "monitor.csv").read_text().count("\n")
    # as if killed while writing the newest checkpoint, with the one before missing its
    # statistics: resume must go back to the 1024-step pair
    newest = ck / "rl_model_2048_steps.zip"
    newest.write_bytes(newest.read_bytes()[:100])
    (ck / "rl_model_vecnormalize_1536_steps.pkl").unlink()
    with open(d / "monitor.csv", "a") as fh:
        fh.write("1.5,12")  # a torn last line
    capsys.readouterr()
    with pytest.warns(UserWarning, match="pickle"):
        resumed = train(resume=d, n_timesteps=4096)  # settings: from config.yml
    err = capsys.readouterr().err
    assert "rl_model_2048_steps.zip" in err and "rl_model_1536_steps.zip" in err
    assert "resuming from rl_model_1024_steps.zip" in err
    assert resumed.timesteps == 4096
    assert json.loads((d / "train.json").read_text())["resumed_from"] == 1024
    # the stored save_freq (512, not the 100000 default) kept writing checkpoints
    steps = sorted(int(p.name.split("_")[2]) for p in ck.glob("rl_model_*_steps.zip"))
    assert steps == list(range(512, 4097, 512))
    cfg = yaml.safe_load((d / "config.yml").read_text())
    assert cfg["settings"]["save_freq"] == 512 and cfg["settings"]["eval_freq"] == 512
    # evaluations.npz: the history up to the checkpoint, then the new evaluations
    with np.load(d / "evaluations.npz") as ev:
        assert ev["timesteps"].tolist() == list(range(512, 4097, 512))
    text = (d / "monitor.csv").read_text()
    assert text.count("#{") == 1 and text.count("r,l,t") == 1
    assert "1.5,12\n" not in text and text.count("\n") > monitor_rows
    rows = list(csv.reader(io.StringIO(text)))[2:]
    assert all(len(r) == 3 for r in rows)
    from agents.learned import load_vec_normalize

    # the statistics went on from the checkpoint (about 1024 + 3072), not from zero (3072)
    assert load_vec_normalize(d / "vecnormalize.pkl").obs_rms.count > 3072 + 512
