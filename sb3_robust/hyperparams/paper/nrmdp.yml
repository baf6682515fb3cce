# NR-MDP (Tessler, Efroni and Mannor 2019): the paper's table ("Algorithm parameters"), as printed.
# The budget, the networks and learning_starts, which the paper does not give, are ours. Train it with
# python -m sb3_robust.train --algo nrmdp --env QuadTrack-v0 --conf-file hyperparams/paper/nrmdp.yml
# The recipe is ../nrmdp.yml; docs/guide/learning_to_fly.md compares the two.
QuadTrack-v0:
  n_timesteps: !!float 5e5
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-4
  adversary_learning_rate: !!float 1e-4
  critic_learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  action_noise: 0.2
  adversary_noise: 0.2
  learning_starts: 10000
  policy_kwargs: "dict(net_arch=[256, 256])"
  alpha: 0.1
  # The reference code's schedule: 10 actor updates to 1 adversary update.
  n_actor_updates: 10
  n_adversary_updates: 1
