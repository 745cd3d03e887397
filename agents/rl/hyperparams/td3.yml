# rl-zoo3 format; read by benchmarks/train.py.
# Both ids set up the problem `annav-bench train` solves: actions in [-1, 1] (rl-zoo3's
# env_wrapper; `annav-bench train` rescales inside its vector adapter and skips this key).
annav/TrackingRandom-v0: &td3
  env_wrapper:
    - gymnasium.wrappers.RescaleAction:
        min_action: -1.0
        max_action: 1.0
  n_envs: 8
  n_timesteps: !!float 6e5
  policy: 'MlpPolicy'
  normalize: true
  learning_starts: 10000
  buffer_size: 1000000
  batch_size: 256
  learning_rate: !!float 1e-3
  gamma: 0.98
  train_freq: 1
  gradient_steps: 2
  policy_kwargs: "dict(net_arch=[400, 300])"
annav/Tracking-v0:
  <<: *td3
