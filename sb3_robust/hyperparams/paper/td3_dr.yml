# TD3-DR (TD3 under uniform random forces): the paper's table ("Algorithm parameters"), as printed.
# The budget, the networks and learning_starts, which the paper does not give, are ours. Train it with
# python -m sb3_robust.train --algo td3_dr --env QuadTrack-v0 --conf-file hyperparams/paper/td3_dr.yml
# The recipe is ../td3_dr.yml; docs/guide/learning_to_fly.md compares the two.
QuadTrack-v0:
  n_timesteps: !!float 5e5
  policy: 'MlpPolicy'
  # Deviation: SB3's TD3 has one rate for actor and critics: the paper's critic rate 1e-3, as paper/td3.yml
  learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.2
  learning_starts: 10000
  policy_kwargs: "dict(net_arch=[256, 256])"
  # Training only, as in rl-zoo3: the evaluation env is nominal unless --eval-env-kwargs says otherwise
  env_kwargs:
    disturbance: 'uniform'
