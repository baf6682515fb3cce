# The paper's table, every value as printed ("Algorithm parameters"), for comparison with the recipe in
# ../rddpg.yml: python -m sb3_robust.train --algo rddpg --env QuadTrack-v0 --conf-file <this file>.
# docs/guide/learning_to_fly.md compares the two.
# RDDPG (the paper's method). The paper's table, every value as given: user actor lr 1e-4
# (learning_rate), adversary lr 1e-4, critic lr 1e-3, batch 256, gamma 0.99, sigma 0.2 for both
# players' exploration (normalized units), eta 10.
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
