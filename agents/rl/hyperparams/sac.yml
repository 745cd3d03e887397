# rl-zoo3 format; read by agents/rl/train.py.
annav/TrackingRandom-v0:
  n_envs: 8
  n_timesteps: !!float 6e5
  policy: 'MlpPolicy'
  normalize: true
  learning_starts: 10000
  buffer_size: 1000000
  batch_size: 256
  learning_rate: !!float 7.3e-4
  gamma: 0.98
  tau: 0.02
  train_freq: 1
  gradient_steps: 2
  policy_kwargs: "dict(log_std_init=-3, net_arch=[256, 256])"
