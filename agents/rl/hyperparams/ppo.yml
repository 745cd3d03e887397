# rl-zoo3 format (usable with `python -m rl_zoo3.train --algo ppo --env annav/TrackingRandom-v0
# --gym-packages annav_gym -conf agents/rl/hyperparams/ppo.yml`); read by benchmarks/train.py.
# Both ids set up the problem `annav-bench train` solves: actions in [-1, 1] (rl-zoo3's
# env_wrapper; `annav-bench train` rescales inside its vector adapter and skips this key).
annav/TrackingRandom-v0: &ppo
  env_wrapper:
    - gymnasium.wrappers.RescaleAction:
        min_action: -1.0
        max_action: 1.0
  n_envs: 16
  n_timesteps: !!float 8e6
  policy: 'MlpPolicy'
  normalize: true
  n_steps: 512
  batch_size: 2048
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs: "dict(log_std_init=-1.0, net_arch=dict(pi=[128, 128], vf=[128, 128]))"
annav/Tracking-v0:
  <<: *ppo
