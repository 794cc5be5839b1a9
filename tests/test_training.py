"""Training, evaluation, plotting, resume and the tracking variant (all small and fast)."""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import yaml

import swimenv
from agents import FixedGaitAgent, RandomAgent, ScalingOptimalAgent, load_agent
from swimenv.envs.vector import PitchingSwimmerVectorEnv
from training import cli
from training.assess.evaluate import (
    REFERENCE,
    evaluate_targets,
    evaluate_tracking,
    plot_learning_curve,
    run_evaluation,
)
from training.learning.train import (
    HYPERPARAMS_DIR,
    latest_checkpoint,
    load_hyperparams,
    parse_key_values,
    split_hyperparams,
    train,
)

ROOT = Path(__file__).resolve().parents[1]
TINY_PPO = {"n_envs": 8, "n_steps": 32, "batch_size": 128, "n_epochs": 2}
TARGET = 0.3  # m/s, inside the default reachable range (AR 2, Li 0.1)


# ------------------------------------------------------------------ hyperparameter files
@pytest.mark.parametrize("algo", ["ppo", "sac", "td3"])
def test_hyperparameter_files_have_the_env_entry(algo):
    entry = load_hyperparams(algo)
    assert entry["env_kwargs"]["aspect_ratio"] == 2.0
    model_kwargs, run = split_hyperparams(entry)
    assert run["n_envs"] >= 1 and run["n_timesteps"] > 0
    assert isinstance(model_kwargs["policy_kwargs"], dict)
    assert "env_kwargs" not in model_kwargs and "n_envs" not in model_kwargs
    # the env keywords in the file are accepted by the env
    gym.make(swimenv.ENV_ID, **run["env_kwargs"])
    if algo == "td3":
        assert "action_noise" in model_kwargs


def test_hyperparameter_parsing_errors_and_schedules():
    with pytest.raises(ValueError, match="algo"):
        load_hyperparams("dqn")
    with pytest.raises(ValueError, match="no hyperparameters"):
        load_hyperparams("ppo", "CartPole-v1")
    kw, run = split_hyperparams({"learning_rate": "lin_1e-3", "normalize": True, "gamma": 0.9})
    assert kw["learning_rate"](0.5) == pytest.approx(5e-4)
    assert run["normalize"] == {"gamma": 0.9}
    with pytest.raises(ValueError):
        split_hyperparams({"policy_kwargs": "__import__('os')"})
    assert parse_key_values(["coefficients:experimental", "frequency_range:[0.5,2.0]"]) == {
        "coefficients": "experimental",
        "frequency_range": [0.5, 2.0],
    }
    with pytest.raises(ValueError, match="key:value"):
        parse_key_values(["novalue"])


def test_hyperparameter_strings_are_parsed_as_data_never_executed(tmp_path):
    import torch.nn as nn

    from training.learning.hyperparameters import parse_data_expr

    marker = tmp_path / "pwned"
    attacks = [
        f"nn.functional.torch.os.system('touch {marker}')",
        f"dict(net_arch=[64], x=__import__('os').system('touch {marker}'))",
        f"dict(activation_fn=nn.ReLU.__init__.__globals__['os'].system('touch {marker}'))",
        f"[open('{marker}', 'w') for _ in (1,)]",
        "nn.ReLU.__subclasses__()",
        "list(range(3))",
        "os.system",
    ]
    for text in attacks:
        with pytest.raises(ValueError, match="policy_kwargs"):
            split_hyperparams({"policy_kwargs": text})
        with pytest.raises(ValueError, match="normalize"):
            split_hyperparams({"normalize": text})
    assert not marker.exists()
    # what the shipped files and the zoo's conventions use still parses
    assert parse_data_expr("dict(net_arch=[64, 64], log_std_init=-1.0)") == {
        "net_arch": [64, 64],
        "log_std_init": -1.0,
    }
    assert parse_data_expr("{'norm_obs': True, 'norm_reward': False}") == {
        "norm_obs": True,
        "norm_reward": False,
    }
    kw = parse_data_expr("dict(activation_fn=nn.Tanh, net_arch=dict(pi=[8], vf=[8]))")
    assert kw == {"activation_fn": nn.Tanh, "net_arch": {"pi": [8], "vf": [8]}}


def test_progress_bar_total_is_the_steps_actually_run():
    from types import SimpleNamespace

    from training.learning.train import planned_timesteps

    ppo = SimpleNamespace(n_steps=64, n_envs=64)
    assert planned_timesteps(ppo, 500_000) == 503_808  # 123 rollouts of 64 x 64
    assert planned_timesteps(ppo, 4096) == 4096
    step = SimpleNamespace(value="step")
    sac = SimpleNamespace(n_envs=8, train_freq=SimpleNamespace(frequency=1, unit=step))
    assert planned_timesteps(sac, 100) == 104
    assert planned_timesteps(SimpleNamespace(n_envs=2), 7) == 7
    assert planned_timesteps(ppo, 0) == 0


# ------------------------------------------------------------------ tracking variant
def test_tracking_keyword_validated():
    for bad in (-1, 1.5, 200):
        with pytest.raises(ValueError, match="target_changes"):
            gym.make(swimenv.ENV_ID, target_changes=bad)
    with pytest.raises(ValueError, match="target_horizon"):
        gym.make(swimenv.ENV_ID, target_horizon=1)


def test_tracking_target_changes_at_drawn_cycles_single_and_vector_agree():
    kw = {"target_changes": 3, "target_horizon": 50}
    env = gym.make(swimenv.ENV_ID, max_episode_steps=50, **kw)
    venv = PitchingSwimmerVectorEnv(num_envs=1, max_episode_steps=50, **kw)
    obs, _ = env.reset(seed=4)
    vobs, _ = venv.reset(seed=4)
    switches = env.unwrapped._switches[0]
    np.testing.assert_array_equal(switches, venv._switches[0])
    assert len(set(switches)) == 3 and switches.min() >= 1 and switches.max() <= 49
    targets, reward_targets = [obs[1]], []
    agent = FixedGaitAgent(env, 1.5, 0.4)
    for _ in range(50):
        a, _ = agent.predict(obs)
        obs, r, term, trunc, info = env.step(a)
        vobs, vr, *_ = venv.step(a[None])
        np.testing.assert_allclose(obs, vobs[0], rtol=1e-6)
        assert r == pytest.approx(vr[0])
        targets.append(obs[1])
        reward_targets.append(info["target_speed"])
    changed = np.nonzero(np.diff(targets))[0] + 1  # cycles after which obs shows a new target
    np.testing.assert_array_equal(changed, switches)
    # the reward of a cycle uses the target that was observed before it
    scale = env.unwrapped.task.speed_scale
    np.testing.assert_allclose(np.array(reward_targets) / scale, targets[:-1], rtol=1e-6)
    assert trunc


def test_no_tracking_leaves_seeded_episodes_unchanged():
    a = gym.make(swimenv.ENV_ID)
    b = gym.make(swimenv.ENV_ID, target_changes=0)
    np.testing.assert_array_equal(a.reset(seed=3)[0], b.reset(seed=3)[0])


# ------------------------------------------------------------------ training
def _settled_error(agent, cycles=60):
    env = gym.make(swimenv.ENV_ID, target_speed=TARGET)
    obs, _ = env.reset(seed=11)
    speeds = []
    for _ in range(cycles):
        obs, *_, info = env.step(agent.predict(obs, deterministic=True)[0])
        speeds.append(info["speed"])
    return abs(np.mean(speeds[-10:]) / TARGET - 1.0)


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """A PPO run on a simplified task (one fixed target): ~30k cycles, seconds."""
    root = tmp_path_factory.mktemp("runs")
    hp = {**TINY_PPO, "n_envs": 16, "n_epochs": 5}
    untrained = train(
        "ppo", env_kwargs={"target_speed": TARGET}, hyperparams=hp, n_timesteps=512,
        runs_root=root, eval_freq=0, save_freq=0, progress_bar=False,
    )  # fmt: skip
    result = train(
        "ppo", env_kwargs={"target_speed": TARGET}, hyperparams=hp, n_timesteps=30_720,
        runs_root=root, eval_freq=10_240, n_eval_episodes=2, save_freq=10_240,
        progress_bar=False,
    )  # fmt: skip
    return untrained, result


def test_tiny_training_learns_to_hold_the_target(tiny_run):
    untrained, result = tiny_run
    before = _settled_error(load_agent(untrained.run_dir, trusted=True))
    after = _settled_error(load_agent(result.run_dir, trusted=True))
    assert after < 0.05, after
    assert after < 0.5 * before, (before, after)


def test_run_folder_layout_and_config(tiny_run):
    _, result = tiny_run
    d = result.run_dir
    assert d.parent.name == "ppo" and d.name.startswith("PitchingSwimmer-v0_")
    for name in ("config.yml", "model.zip", "vecnormalize.pkl", "evaluations.npz",
                 "monitor.csv", "train.json", "best_model.zip"):  # fmt: skip
        assert (d / name).is_file(), name
    assert list((d / "tb").iterdir())
    cfg = yaml.safe_load((d / "config.yml").read_text())
    assert cfg["algo"] == "ppo" and cfg["env_id"] == swimenv.ENV_ID
    assert cfg["hyperparams"]["env_kwargs"]["target_speed"] == TARGET
    assert cfg["hyperparams"]["n_timesteps"] == 30_720
    summary = json.loads((d / "train.json").read_text())
    assert summary["timesteps"] == result.timesteps >= 30_720
    ck = latest_checkpoint(d)
    assert ck is not None and ck[2] == 30_720 and ck[1] is not None


def test_resume_from_last_checkpoint(tmp_path):
    first = train(
        "ppo", hyperparams=TINY_PPO, n_timesteps=512, runs_root=tmp_path, eval_freq=0,
        save_freq=256, progress_bar=False,
    )  # fmt: skip
    ck = latest_checkpoint(first.run_dir)
    assert ck[2] == 512
    (first.run_dir / "model.zip").unlink()  # as if the run had been killed after it
    resumed = train(resume=first.run_dir, n_timesteps=1024, save_freq=256, eval_freq=0,
                    progress_bar=False)  # fmt: skip
    assert resumed.run_dir == first.run_dir
    assert resumed.timesteps == 1024
    summary = json.loads((first.run_dir / "train.json").read_text())
    assert summary["resumed_from"] == 512
    assert latest_checkpoint(first.run_dir)[2] == 1024
    from stable_baselines3.common.vec_env import VecNormalize

    # the VecNormalize statistics continued from the checkpoint's rather than restarting
    norm = VecNormalize.load(str(first.run_dir / "vecnormalize.pkl"), _dummy_venv())
    start = VecNormalize.load(str(ck[1]), _dummy_venv())
    assert norm.obs_rms.count > start.obs_rms.count + 400


def _dummy_venv():
    from swimenv.sb3 import SwimmerVecEnv

    return SwimmerVecEnv(num_envs=1)


@pytest.mark.parametrize("algo", ["sac", "td3"])
def test_off_policy_algorithms_run(tmp_path, algo):
    result = train(
        algo, hyperparams={"n_envs": 2, "learning_starts": 32, "batch_size": 32,
                           "buffer_size": 1000}, n_timesteps=128, runs_root=tmp_path,
        eval_freq=0, save_freq=64, progress_bar=False,
    )  # fmt: skip
    assert result.timesteps == 128
    agent = load_agent(result.run_dir, trusted=True)
    obs, _ = gym.make(swimenv.ENV_ID).reset(seed=0)
    assert agent.predict(obs)[0].shape == (2,)
    resumed = train(resume=result.run_dir, n_timesteps=192, save_freq=64, eval_freq=0,
                    progress_bar=False)  # fmt: skip
    assert resumed.timesteps == 192


def test_cli_train_and_console_script(tmp_path):
    rc = cli.main(["train", "-n", "256", "--runs", str(tmp_path), "--no-progress-bar",
                   "--eval-freq", "0", "--save-freq", "0", "--hyperparams", "n_envs:4",
                   "n_steps:64", "batch_size:64", "n_epochs:1",
                   "--env-kwargs", "coefficients:experimental"])  # fmt: skip
    assert rc == 0
    cfg = yaml.safe_load((tmp_path / "ppo" / "PitchingSwimmer-v0_1" / "config.yml").read_text())
    assert cfg["hyperparams"]["env_kwargs"]["coefficients"] == "experimental"
    assert cfg["hyperparams"]["n_envs"] == 4
    from training.learning.train import main

    assert main(["--env-kwargs", "aspect_ratio:0.1", "--runs", str(tmp_path),
                 "--no-progress-bar", "-n", "64"]) == 2  # fmt: skip


# ------------------------------------------------------------------ evaluation
def test_evaluation_metrics_and_law_check():
    env = gym.make(swimenv.ENV_ID)
    agents = {"fixed": FixedGaitAgent(env, 2.0, 0.5), "random": RandomAgent(env, seed=0)}
    ev = evaluate_targets(agents, {}, n_targets=2, cycles=60, settle=10)
    assert len(ev.targets) == 2 and len(ev.optimal_gaits) == 2
    ref = ev.summary[REFERENCE]
    assert ref["mean_abs_speed_error"] < 0.03  # the optimum itself settles onto the target
    assert abs(ref["mean_power_gap"]) < 1e-12
    fixed = ev.summary["fixed"]
    # a fixed gait swims at its own cruise speed, which the law predicts on the surrogate
    assert fixed["mean_abs_speed_error"] > 0.05
    assert fixed["mean_abs_law_speed_error"] < 0.01
    for r in fixed["per_target"]:
        assert r["frequency"] == pytest.approx(2.0) and r["amplitude"] == pytest.approx(0.5)
        assert r["power_gap"] == pytest.approx(r["power"] / r["reference_power"] - 1)


def test_tracking_evaluation_against_the_same_schedules():
    env = gym.make(swimenv.ENV_ID)
    res = evaluate_tracking({"fixed": FixedGaitAgent(env, 1.5, 0.4)}, {}, target_changes=2,
                            episodes=2, cycles=40)  # fmt: skip
    ref, fixed = res["agents"][REFERENCE], res["agents"]["fixed"]
    assert ref["tracking_error_ratio"] == 1.0 and ref["energy_ratio"] == 1.0
    assert fixed["tracking_error"] > ref["tracking_error"]
    assert fixed["energy_J"] > 0 and fixed["distance_m"] > 0


def test_run_evaluation_writes_json_and_plots(tmp_path, tiny_run):
    _, result = tiny_run
    env = gym.make(swimenv.ENV_ID)
    agents = {"ppo": load_agent(result.run_dir, trusted=True), "opt": ScalingOptimalAgent(env)}
    out = run_evaluation(agents, {}, out_dir=tmp_path, run_dir=result.run_dir, n_targets=2,
                         cycles=20, settle=5, tracking_changes=1, tracking_episodes=1,
                         show=False)  # fmt: skip
    data = json.loads((tmp_path / "evaluation.json").read_text())
    assert data["agents"].keys() == out["agents"].keys() >= {"ppo", "opt", REFERENCE}
    for name in ("traces.png", "gait_map.png", "learning_curve.png", "traces.npz"):
        assert (tmp_path / name).stat().st_size > 1000, name
    assert plot_learning_curve(tmp_path / "nothing", tmp_path / "x.png") is None


def test_cli_evaluate(tmp_path, tiny_run):
    _, result = tiny_run
    rc = cli.main(["evaluate", str(result.run_dir), "--out", str(tmp_path), "--n-targets", "2",
                   "--cycles", "10", "--settle", "3", "--tracking-changes", "0",
                   "--fixed-gait", "1.5", "0.4"])  # fmt: skip
    assert rc == 0
    data = json.loads((tmp_path / "evaluation.json").read_text())
    # a learned agent is named by its algorithm; its run folder is recorded next to it
    assert set(data["agents"]) == {"ppo", "fixed", REFERENCE}
    assert data["runs"] == {"ppo": str(result.run_dir)}
    assert data["units"]["power"] == "W"


def test_learn_main_job_smoke(tmp_path):
    from training.learning.learn import run_learn

    summary = run_learn(("experimental",), timesteps=512, out_dir=tmp_path / "out",
                        runs_root=tmp_path / "runs", n_targets=2, tracking_changes=1,
                        progress_bar=False, hyperparams=TINY_PPO, eval_freq=0, save_freq=0,
                        show=False)  # fmt: skip
    r = summary["results"]["experimental"]
    assert r["timesteps"] >= 512 and len(r["per_target"]) == 2
    assert isinstance(r["passed"], bool)
    assert json.loads((tmp_path / "out" / "learn.json").read_text())["results"]


# ------------------------------------------------------------------ rl-baselines3-zoo
@pytest.mark.skipif(importlib.util.find_spec("rl_zoo3") is None, reason="rl_zoo3 not installed")
def test_rl_zoo_accepts_env_id_and_hyperparameter_file(tmp_path):
    cmd = [sys.executable, "-m", "rl_zoo3.train", "--algo", "ppo", "--env", swimenv.ENV_ID,
           "--gym-packages", "swimenv", "--conf-file", str(HYPERPARAMS_DIR / "ppo.yml"),
           "-n", "128", "--hyperparams", "n_envs:2", "n_steps:64", "batch_size:64",
           "n_epochs:1", "-f", str(tmp_path), "--eval-freq", "-1", "--save-freq", "-1",
           "--seed", "0"]  # fmt: skip
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    runs = list((tmp_path / "ppo").iterdir())
    assert len(runs) == 1
    cfg = (runs[0] / "swimenv-PitchingSwimmer-v0" / "config.yml").read_text()
    assert "lighthill" in cfg  # env_kwargs came from our YAML
    agent = load_agent(runs[0], algo="ppo", trusted=True)
    obs, _ = gym.make(swimenv.ENV_ID).reset(seed=0)
    assert agent.predict(obs)[0].shape == (2,)


@pytest.mark.slow
def test_evaluation_runs_on_the_bem_backend():
    """evaluate_targets takes env keywords: the learned/baseline comparison runs on the BEM."""
    env = gym.make(swimenv.ENV_ID)
    bem = {"backend": "bem", "resolution": "coarse", "steps_per_cycle": 12}
    ev = evaluate_targets({"fixed": FixedGaitAgent(env, 2.0, 0.3)}, bem, targets=[0.3],
                          cycles=2, settle=1)  # fmt: skip
    row = ev.summary["fixed"]["per_target"][0]
    assert np.isfinite(row["speed"]) and np.isfinite(row["law_power_error"])
    assert ev.env_kwargs["backend"] == "bem"
