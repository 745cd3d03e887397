# rl-zoo3 format (usable with `python -m rl_zoo3.train --algo ppo --env annav/TrackingRandom-v0
# --gym-packages annav_gym -conf agents/rl/hyperparams/ppo.yml`); read by agents/rl/train.py.
annav/TrackingRandom-v0:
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
