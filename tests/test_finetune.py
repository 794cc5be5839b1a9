"""Fine-tuning (``--init-from``), the BEM training envs and ``swimenv learn --backend bem``."""

from __future__ import annotations

import numpy as np
import pytest

#: A cheap BEM for the training-env checks (the coarse mesh, few steps, short episodes).
CHEAP_BEM = {"backend": "bem", "resolution": "coarse", "steps_per_cycle": 10,
             "max_episode_steps": 6}  # fmt: skip


@pytest.fixture(scope="module")
def surrogate_run(tmp_path_factory):
    from training.learning.train import train

    root = tmp_path_factory.mktemp("runs")
    return train("ppo", hyperparams={"n_envs": 8, "n_steps": 32, "batch_size": 64},
                 n_timesteps=512, runs_root=root, eval_freq=0, save_freq=0,
                 progress_bar=False)  # fmt: skip


def test_init_model_carries_the_policy_and_statistics_and_takes_new_hyperparameters(
    surrogate_run, tmp_path
):
    from stable_baselines3 import PPO

    from agents.learned import load_vec_normalize
    from swimenv.sb3 import SwimmerVecEnv
    from training.learning.vec_envs import init_model

    old = PPO.load(surrogate_run.model_path, device="cpu")
    stats = load_vec_normalize(surrogate_run.vecnormalize_path)
    venv = SwimmerVecEnv(num_envs=3)
    model, env = init_model(PPO, surrogate_run.run_dir, venv, {}, {"learning_rate": 1e-5,
                            "n_steps": 16}, str(tmp_path), 0, 0, True)  # fmt: skip
    for a, b in zip(old.policy.parameters(), model.policy.parameters(), strict=True):
        np.testing.assert_array_equal(a.detach().numpy(), b.detach().numpy())
    np.testing.assert_array_equal(env.obs_rms.mean, stats.obs_rms.mean)
    assert env.training and model.n_steps == 16 and model.n_envs == 3
    assert model.lr_schedule(1.0) == pytest.approx(1e-5)


def test_fine_tune_on_the_bem_from_a_surrogate_run(surrogate_run, tmp_path):
    import yaml

    from training.learning.train import train

    res = train("ppo", env_kwargs=CHEAP_BEM, hyperparams={"n_envs": 1, "n_steps": 6,
                "batch_size": 6, "n_epochs": 1}, n_timesteps=6, runs_root=tmp_path,
                eval_freq=0, save_freq=0, progress_bar=False, init_from=surrogate_run.run_dir,
                trust=True, vec_env="dummy")  # fmt: skip
    assert res.timesteps == 6
    config = yaml.safe_load((res.run_dir / "config.yml").read_text())
    assert config["settings"]["init_from"] == str(surrogate_run.run_dir)


@pytest.mark.slow
def test_bem_swimmers_in_subprocesses_train(surrogate_run, tmp_path):
    from training.learning.train import train

    res = train("ppo", env_kwargs=CHEAP_BEM, hyperparams={"n_envs": 2, "n_steps": 4,
                "batch_size": 8, "n_epochs": 1}, n_timesteps=8, runs_root=tmp_path,
                eval_freq=0, save_freq=0, progress_bar=False, init_from=surrogate_run.run_dir,
                trust=True)  # fmt: skip
    assert res.timesteps == 8


def test_bad_training_env_choices(surrogate_run, tmp_path):
    from training.learning.train import train
    from training.learning.vec_envs import make_env

    with pytest.raises(ValueError, match="vec_env must be one of"):
        make_env("swimenv/PitchingSwimmer-v0", 2, {"backend": "bem"}, vec_env="ray")
    with pytest.raises(ValueError, match="ppo_bem.yml"):
        make_env("swimenv/PitchingSwimmer-v0", 64, {"backend": "bem"})
    with pytest.raises(ValueError, match="surrogate is batched"):
        make_env("swimenv/PitchingSwimmer-v0", 2, {}, vec_env="subproc")
    with pytest.raises(ValueError, match="not both"):
        train("ppo", runs_root=tmp_path, init_from=surrogate_run.run_dir,
              resume=surrogate_run.run_dir)  # fmt: skip


def test_learn_cli_accepts_the_bem_backend():
    from training.cli import build_parser

    args = build_parser().parse_args(
        ["learn", "--backend", "bem", "--finetune-timesteps", "64", "--vec-env", "dask"]
    )
    assert args.backend == "bem" and args.finetune_timesteps == 64 and args.vec_env == "dask"


@pytest.mark.slow
def test_learn_bem_end_to_end(tmp_path):
    """The whole job at toy budgets: three policies, evaluated on the BEM, learn.json."""
    from training.learning.learn_bem import POLICIES, run_learn_bem

    summary = run_learn_bem(out_dir=tmp_path / "out", runs_root=tmp_path / "runs",
                            surrogate_timesteps=1024, finetune_timesteps=16, n_bem_envs=1,
                            n_targets=2, cycles=4, settle=2, tracking=True,
                            progress=False, hyperparams={"n_envs": 16})  # fmt: skip
    assert list(summary["policies"]) == list(POLICIES)
    for p in summary["policies"].values():
        assert np.isfinite(p["max_abs_speed_error"]) and "tracking" in p
    assert (tmp_path / "out" / "learn.json").exists()
    assert (tmp_path / "out" / "learn_gaits.png").exists()


def test_set_target_speed_changes_the_target_from_the_next_cycle():
    import gymnasium as gym
    from gymnasium.error import ResetNeeded

    import swimenv

    env = gym.make(swimenv.ENV_ID, target_speed=0.2, initial_speed=0.2)
    with pytest.raises(ResetNeeded):
        env.unwrapped.set_target_speed(0.3)
    obs, _ = env.reset(seed=0)
    new = env.unwrapped.set_target_speed(0.3)
    decoded = env.unwrapped.task.decode_observation(new)
    assert decoded["target_speed"] == pytest.approx(0.3, rel=1e-6)
    assert decoded["speed"] == pytest.approx(env.unwrapped.task.decode_observation(obs)["speed"])
    _, _, _, _, info = env.step(np.zeros(2))
    assert info["target_speed"] == 0.3
    for bad in (0.0, -1.0, float("nan"), "0.3"):
        with pytest.raises(ValueError):
            env.unwrapped.set_target_speed(bad)
