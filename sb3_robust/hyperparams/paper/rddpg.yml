# RDDPG (the paper's method): the paper's table ("Algorithm parameters"), as printed.
# The budget, the networks and learning_starts, which the paper does not give, are ours. Train it with
# python -m sb3_robust.train --algo rddpg --env QuadTrack-v0 --conf-file hyperparams/paper/rddpg.yml
# The recommended setting is ../rddpg.yml, the comparison's recipe ../recipe/rddpg.yml;
# docs/guide/learning_to_fly.md compares them.
QuadTrack-v0:
  n_timesteps: !!float 5e5
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-4
  adversary_learning_rate: !!float 1e-4
  critic_learning_rate: !!float 1e-3
  eta: 10.0
  batch_size: 256
  gamma: 0.99
  action_noise: 0.2
  adversary_noise: 0.2
  learning_starts: 10000
  policy_kwargs: "dict(net_arch=[256, 256])"
