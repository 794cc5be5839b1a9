# PPO fine-tuning on the BEM: `swimenv learn --backend bem` starts it from the policy and
# VecNormalize statistics of a surrogate run (`swimenv-train --init-from RUN --conf-file
# training/hyperparams/ppo_bem.yml`). The network comes from that run; these are the rollout
# and optimiser settings of the new run. The BEM runs at the RL preset, ~13 env-steps/s per
# process (one per core: n_envs 2 on the 2-core reference machine), so the budget is small:
# 2 x 1536 steps, about 5 min there (`learn` checkpoints it four times, so that a rerun
# resumes it; with swimenv-train pass --save-freq 768). A small learning rate and clip range
# keep the surrogate's gait while the BEM's speed bias is corrected; what bias is left at an
# AR or Li it was not tuned on, `learn` measures on the BEM and removes (bem-calibrated).
swimenv/PitchingSwimmer-v0:
  n_envs: 2
  n_timesteps: 3072
  policy: "MlpPolicy"
  normalize: true
  n_steps: 128
  batch_size: 64
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 1e-4
  clip_range: 0.1
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
  env_kwargs:
    backend: bem
    aspect_ratio: 2.0
    lighthill: 0.1
    coefficients: bem
    # episodes of 64 cycles from near the target: more targets per budget than 200
    max_episode_steps: 64
    initial_speed_ratio: [0.9, 1.1]
