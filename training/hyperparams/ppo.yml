# PPO hyperparameters, rl-baselines3-zoo layout (top-level key = env id). Read by
# training/learning/train.py (`swimenv-train`) and by `python -m rl_zoo3.train --conf-file ...`.
# env_kwargs: the task (AR 2, Li 0.1, numerical scaling laws); override from the command
# line with `--env-kwargs coefficients:experimental`.
swimenv/PitchingSwimmer-v0:
  n_envs: 64
  n_timesteps: !!float 5e5
  policy: "MlpPolicy"
  normalize: true
  n_steps: 64
  batch_size: 1024
  n_epochs: 5
  gamma: 0.98
  gae_lambda: 0.95
  learning_rate: !!float 1e-3
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=[64, 64], log_std_init=-1.0)"
  env_kwargs:
    aspect_ratio: 2.0
    lighthill: 0.1
    coefficients: numerical
