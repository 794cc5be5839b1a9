"""A run folder is input from someone else: stored addresses, env ids and symbolic links in it
are not followed; ``--init-from`` and ``--resume`` chains keep their start and leave no
orphan folders; the README's fine-tune command runs."""

from __future__ import annotations

import os
import shutil
import socket
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
import yaml

from training.learning import train as train_module
from training.learning.run_folder import check_inside, refuse_symlinks
from training.learning.train import train

#: A tiny PPO run on the surrogate (seconds).
TINY = {"n_envs": 4, "n_steps": 32, "batch_size": 64, "n_epochs": 1}
#: A cheap BEM for the fine-tune checks (the coarse mesh, few steps, short episodes).
CHEAP_BEM = {"backend": "bem", "resolution": "coarse", "steps_per_cycle": 10,
             "max_episode_steps": 6}  # fmt: skip
QUIET = {"progress_bar": False, "eval_freq": 0}


@pytest.fixture(scope="module")
def base_run(tmp_path_factory):
    """A finished tiny run with checkpoints, evaluations, monitor.csv and tb/ logs."""
    root = tmp_path_factory.mktemp("base")
    return train("ppo", hyperparams=TINY, n_timesteps=256, runs_root=root, save_freq=128,
                 eval_freq=128, n_eval_episodes=1, progress_bar=False)  # fmt: skip


@pytest.fixture(scope="module")
def init_run(tmp_path_factory):
    """A finished surrogate run to fine-tune from (normalised, net_arch [64, 64])."""
    root = tmp_path_factory.mktemp("init")
    return train("ppo", hyperparams=TINY, n_timesteps=256, runs_root=root, save_freq=0,
                 **QUIET)  # fmt: skip


def _copy(run, tmp_path: Path) -> Path:
    dest = tmp_path / "ppo" / run.run_dir.name
    shutil.copytree(run.run_dir, dest)
    return dest


def _set(run_dir: Path, **changes) -> None:
    config = yaml.safe_load((run_dir / "config.yml").read_text())
    for key, value in changes.items():
        if key == "settings":
            config["settings"] = {**config.get("settings", {}), **value}
        else:
            config[key] = value
    (run_dir / "config.yml").write_text(yaml.safe_dump(config))


def _weights(path) -> np.ndarray:
    from stable_baselines3 import PPO

    model = PPO.load(path, device="cpu")
    return np.concatenate([p.detach().numpy().ravel() for p in model.policy.parameters()])


# ------------------------------------------------------------------ stored scheduler
class _Listener:
    """A TCP server that counts the connections it gets (and answers none)."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(8)
        self.sock.settimeout(0.2)
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"
        self.connections, self._stop = 0, False
        self.thread = threading.Thread(target=self._serve, daemon=True)
        self.thread.start()

    def _serve(self) -> None:
        while not self._stop:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            self.connections += 1
            conn.close()

    def close(self) -> None:
        self._stop = True
        self.thread.join(2)
        self.sock.close()


def test_a_stored_scheduler_is_not_contacted_on_resume(base_run, tmp_path, monkeypatch, capsys):
    listener = _Listener()
    seen = []
    real = train_module.make_env

    def recording(env_id, n, kwargs, seed=None, vec_env="auto", scheduler=None):
        seen.append(scheduler)  # what train hands on; the surrogate itself never connects
        return real(env_id, n, kwargs, seed)

    monkeypatch.setattr(train_module, "make_env", recording)
    try:
        run_dir = _copy(base_run, tmp_path)
        _set(run_dir, settings={"scheduler": listener.address, "vec_env": "dask"})
        train(resume=run_dir, n_timesteps=384, trust=True, **QUIET)
        err = capsys.readouterr().err
        assert listener.address in err and "not contacted" in err and "--scheduler" in err
        assert seen and set(seen) == {None} and listener.connections == 0
        stored = yaml.safe_load((run_dir / "config.yml").read_text())["settings"]
        assert stored["scheduler"] == listener.address  # kept, for the user to give again
        seen.clear()
        train(resume=run_dir, n_timesteps=512, trust=True, scheduler=listener.address, **QUIET)
        assert set(seen) == {listener.address}  # given again: the user's own choice
    finally:
        listener.close()


# ------------------------------------------------------------------ env id from config.yml
HOSTILE_ENV_IDS = ["this:Nope-v0", "os:Nope-v0", "antigravity:X-v0", "CartPole-v1",
                   "swimenv/Nope-v0", "swimenv/PitchingSwimmer-v0:x", "", "../../x", 5, None,
                   ["swimenv/PitchingSwimmer-v0"],
                   "swimenv.envs.pitching_swimmer:Env-v0"]  # fmt: skip


@pytest.mark.parametrize("env_id", HOSTILE_ENV_IDS, ids=repr)
def test_only_the_projects_env_ids_are_accepted_from_a_run_folder(base_run, tmp_path, env_id):
    run_dir = _copy(base_run, tmp_path)
    _set(run_dir, env_id=env_id)
    before = set(sys.modules)
    with pytest.raises(ValueError, match="env_id") as err:
        train(resume=run_dir, trust=True, **QUIET)
    assert "config.yml" in str(err.value)
    assert not {"this", "antigravity"} & (set(sys.modules) - before)  # nothing imported


# ------------------------------------------------------------------ stored settings
HOSTILE_SETTINGS = [("torch_threads", 0), ("torch_threads", -4), ("torch_threads", "x"),
                    ("torch_threads", True), ("eval_freq", -5), ("eval_freq", 1.5),
                    ("save_freq", -1), ("save_freq", 10**11), ("n_eval_episodes", 0),
                    ("verbose", 9), ("progress_bar", "yes"), ("vec_env", "evil"),
                    ("scheduler", 5), ("seed", -1), ("seed", 2**40)]  # fmt: skip


@pytest.mark.parametrize(("key", "value"), HOSTILE_SETTINGS, ids=repr)
def test_stored_settings_are_checked_as_the_command_line_checks_them(base_run, tmp_path, key,
                                                                      value):  # fmt: skip
    run_dir = _copy(base_run, tmp_path)
    _set(run_dir, **({"seed": value} if key == "seed" else {"settings": {key: value}}))
    with pytest.raises(ValueError, match=key) as err:
        train(resume=run_dir, n_timesteps=512, trust=True)
    assert "config.yml" in str(err.value)


def test_stored_threads_beyond_this_machine_are_lowered(base_run, tmp_path, capsys):
    run_dir = _copy(base_run, tmp_path)
    _set(run_dir, settings={"torch_threads": 100_000})
    train(resume=run_dir, n_timesteps=384, trust=True, **QUIET)
    assert "torch_threads 100000 lowered" in capsys.readouterr().err


# ------------------------------------------------------------------ symlinks
LINKED = ["monitor.csv", "tb", "checkpoints", "model.zip", "vecnormalize.pkl", "config.yml",
          "train.json", "evaluations.npz", "best_model.zip", "checkpoints/ZIP", "tb/run_1",
          ".evaluations.partial.npz"]  # fmt: skip


@pytest.mark.parametrize("entry", LINKED)
def test_a_symlink_inside_a_resumed_run_folder_is_refused(base_run, tmp_path, entry):
    run_dir = _copy(base_run, tmp_path)
    if entry == "checkpoints/ZIP":
        entry = f"checkpoints/{sorted((run_dir / 'checkpoints').glob('*.zip'))[-1].name}"
    target = run_dir / entry
    victim = tmp_path / "victim"
    if target.is_dir():
        shutil.copytree(target, victim)
        shutil.rmtree(target)
    elif target.exists():
        shutil.copy2(target, victim)
        target.unlink()
    else:
        victim.write_bytes(b"")
    before = {p: p.read_bytes() for p in ([victim] if victim.is_file() else victim.rglob("*"))
              if p.is_file()}  # fmt: skip
    target.symlink_to(victim)
    with pytest.raises(ValueError, match="symbolic link") as err:
        train(resume=run_dir, n_timesteps=512, trust=True, **QUIET)
    assert str(target) in str(err.value)
    after = {p: p.read_bytes() for p in ([victim] if victim.is_file() else victim.rglob("*"))
             if p.is_file()}  # fmt: skip
    assert after == before  # nothing outside the folder written


def test_writes_are_checked_inside_the_run_folder(tmp_path):
    run_dir = tmp_path / "run"
    (run_dir / "sub").mkdir(parents=True)
    assert check_inside(run_dir, run_dir / "sub" / "x") == run_dir / "sub" / "x"
    (tmp_path / "elsewhere").mkdir()
    (run_dir / "tb").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(ValueError, match="tb: a symbolic link"):
        check_inside(run_dir, run_dir / "tb" / "events")
    with pytest.raises(ValueError, match="outside the run folder"):
        check_inside(run_dir, run_dir / ".." / "escape")
    with pytest.raises(ValueError, match="symbolic link"):
        refuse_symlinks(run_dir)
    linked_root = tmp_path / "alias"  # the folder itself reached by the user's own link
    linked_root.symlink_to(run_dir / "sub")
    refuse_symlinks(linked_root)
    assert check_inside(linked_root, linked_root / "x") == linked_root / "x"


# ------------------------------------------------------------------ --init-from and --resume
def test_resume_of_an_interrupted_fine_tune_keeps_its_start(init_run, tmp_path, monkeypatch):
    """Ctrl-C before the first checkpoint, then --resume: the weights descend from the
    --init-from policy (checkpoint 0), not a fresh network."""
    real_learn = train_module._learn

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(train_module, "_learn", interrupted)
    with pytest.raises(KeyboardInterrupt):
        train("ppo", hyperparams={**TINY, "learning_rate": 1e-4}, n_timesteps=128,
              runs_root=tmp_path, init_from=init_run.run_dir, trust=True, save_freq=0,
              **QUIET)  # fmt: skip
    monkeypatch.setattr(train_module, "_learn", real_learn)
    (run_dir,) = (tmp_path / "ppo").iterdir()  # the interrupted run's folder is kept
    assert (run_dir / "checkpoints" / "rl_model_0_steps.zip").is_file()
    np.testing.assert_array_equal(_weights(run_dir / "checkpoints" / "rl_model_0_steps.zip"),
                                  _weights(init_run.model_path))  # fmt: skip
    resumed = train(resume=run_dir, trust=True, **QUIET)
    assert resumed.timesteps == 128
    init, final = _weights(init_run.model_path), _weights(resumed.model_path)
    fresh = train("ppo", hyperparams=TINY, n_timesteps=128, runs_root=tmp_path / "fresh",
                  save_freq=0, seed=5, **QUIET)  # fmt: skip
    to_fresh = np.linalg.norm(_weights(fresh.model_path) - init)
    assert np.linalg.norm(final - init) < 0.1 * to_fresh, (np.linalg.norm(final - init), to_fresh)


def test_resume_of_a_fine_tune_without_its_start_is_an_error(init_run, tmp_path):
    res = train("ppo", hyperparams=TINY, n_timesteps=128, runs_root=tmp_path,
                init_from=init_run.run_dir, trust=True, save_freq=0, **QUIET)  # fmt: skip
    shutil.rmtree(res.run_dir / "checkpoints")  # as a run made before checkpoint 0 existed
    with pytest.raises(ValueError, match="--init-from .* no checkpoint"):
        train(resume=res.run_dir, trust=True, **QUIET)


def _bad_zip(tmp_path: Path) -> Path:
    folder = tmp_path / "badzip"
    folder.mkdir()
    (folder / "model.zip").write_bytes(b"not a zip")
    return folder


def _empty_data_zip(tmp_path: Path, init_run) -> Path:
    """A zip whose JSON part names a PPO policy but whose weights are missing."""
    import zipfile

    folder = tmp_path / "torn"
    folder.mkdir()
    shutil.copy(init_run.vecnormalize_path, folder / "vecnormalize.pkl")
    with zipfile.ZipFile(init_run.model_path) as src, zipfile.ZipFile(folder / "model.zip",
                                                                      "w") as dst:  # fmt: skip
        dst.writestr("data", src.read("data"))
    return folder


#: (name, train keywords, the error type, a phrase of its message) of failing setups.
FAILING = [
    ("missing path", {"init_from": "nowhere/run"}, FileNotFoundError, "no model"),
    ("bad zip", {"init_from": "BADZIP"}, ValueError, "not an SB3 model zip"),
    ("weights missing", {"init_from": "TORN"}, ValueError, "cannot start this run"),
    ("sac from ppo", {"init_from": "INIT", "algo": "sac"}, ValueError,
     "that run is ppo, this one sac"),
    ("unnormalised from normalised", {"init_from": "INIT", "hyperparams": {"normalize": False}},
     ValueError, "that run is normalised"),
    ("net_arch", {"init_from": "INIT", "hyperparams": {"policy_kwargs": "dict(net_arch=[32])"}},
     ValueError, "net_arch=.*64, 64.*this one's net_arch=.*32"),
    ("env kwargs", {"env_kwargs": {"aspect_ratio": -1.0}}, ValueError, "aspect_ratio"),
    ("env kwargs, init", {"init_from": "INIT", "env_kwargs": {"lighthill": "x"}}, ValueError,
     "lighthill"),
    ("BEM process count", {"init_from": "INIT", "env_kwargs": {"backend": "bem"},
                           "hyperparams": {"n_envs": 64}}, ValueError, "processes"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("name", "kwargs", "error", "phrase"), FAILING, ids=[f[0] for f in FAILING]
)
def test_a_failing_setup_leaves_no_run_folder(init_run, tmp_path, name, kwargs, error, phrase):
    kwargs = dict(kwargs)
    places = {"INIT": init_run.run_dir, "BADZIP": None, "TORN": None}
    if kwargs.get("init_from") == "BADZIP":
        kwargs["init_from"] = _bad_zip(tmp_path)
    elif kwargs.get("init_from") == "TORN":
        kwargs["init_from"] = _empty_data_zip(tmp_path, init_run)
    elif kwargs.get("init_from") in places:
        kwargs["init_from"] = places[kwargs["init_from"]]
    kwargs["hyperparams"] = {**TINY, **kwargs.get("hyperparams", {})}
    if kwargs.get("algo") == "sac":
        kwargs["hyperparams"] = {"n_envs": 2}
    runs = tmp_path / "runs"
    with pytest.raises(error, match=phrase):
        train(kwargs.pop("algo", "ppo"), n_timesteps=128, runs_root=runs, trust=True,
              save_freq=0, **QUIET, **kwargs)  # fmt: skip
    left = [p for p in runs.rglob("*") if p.is_dir() and p.parent.parent == runs]
    assert left == [], left


def test_a_normalised_fine_tune_from_an_unnormalised_run_is_an_error(tmp_path):
    plain = train("ppo", hyperparams={**TINY, "normalize": False}, n_timesteps=128,
                  runs_root=tmp_path / "plain", save_freq=0, **QUIET)  # fmt: skip
    with pytest.raises(ValueError, match="not normalised, this one normalises"):
        train("ppo", hyperparams=TINY, n_timesteps=128, runs_root=tmp_path / "runs",
              init_from=plain.run_dir, trust=True, **QUIET)  # fmt: skip
    assert not (tmp_path / "runs" / "ppo").exists() or not list(
        (tmp_path / "runs" / "ppo").iterdir()
    )


# ------------------------------------------------------------------ the README's fine-tune
def test_bem_evaluation_runs_in_process(monkeypatch):
    """The eval env of a BEM run is one in-process swimmer, whatever the episode count:
    it adds nothing to the BEM process check."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    from training.learning.vec_envs import make_eval_env

    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    env = make_eval_env("swimenv/PitchingSwimmer-v0", 8, CHEAP_BEM, seed=1)
    try:
        assert isinstance(env, DummyVecEnv) and env.num_envs == 1
    finally:
        env.close()


@pytest.mark.slow
def test_readme_fine_tune_command_runs(init_run, tmp_path, monkeypatch):
    """``swimenv-train --init-from RUN --conf-file training/hyperparams/ppo_bem.yml`` on a
    2-core machine (8 evaluation episodes, 2 BEM processes), shortened: the coarse mesh,
    short episodes, a 16-step budget with one evaluation."""
    from training.learning.train import main

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    root = Path(__file__).resolve().parents[1]
    argv = ["--init-from", str(init_run.run_dir), "--conf-file",
            str(root / "training/hyperparams/ppo_bem.yml"), "--runs", str(tmp_path),
            "--env-kwargs", "resolution:coarse", "steps_per_cycle:10", "max_episode_steps:3",
            "-n", "16", "--hyperparams", "n_steps:8", "batch_size:16", "--eval-freq", "16",
            "--trust", "--no-progress-bar"]  # fmt: skip
    assert main(argv) == 0
    (run_dir,) = (tmp_path / "ppo").iterdir()
    assert (run_dir / "model.zip").is_file() and (run_dir / "evaluations.npz").is_file()
    with np.load(run_dir / "evaluations.npz") as data:
        assert data["results"].shape == (1, 8)  # the 8 evaluation episodes, in process
