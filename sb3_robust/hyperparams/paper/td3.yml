# TD3 (stock Stable-Baselines3): the paper's table ("Algorithm parameters"), as printed.
# The budget, the networks and learning_starts, which the paper does not give, are ours. Train it with
# python -m sb3_robust.train --algo td3 --env QuadTrack-v0 --conf-file hyperparams/paper/td3.yml
# The recipe is ../td3.yml; docs/guide/learning_to_fly.md compares the two.
QuadTrack-v0:
  n_timesteps: !!float 5e5
  policy: 'MlpPolicy'
  # Deviation: SB3's TD3 has one rate for actor and critics: the paper's critic rate (the actor's: 1e-4)
  learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.2
  learning_starts: 10000
  policy_kwargs: "dict(net_arch=[256, 256])"
