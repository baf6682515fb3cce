# The paper's table, every value as printed ("Algorithm parameters"), for comparison with the recipe in
# ../td3_dr.yml: python -m sb3_robust.train --algo td3_dr --env QuadTrack-v0 --conf-file <this file>.
# docs/guide/learning_to_fly.md compares the two.
# TD3 with domain randomisation: stock TD3 trained under random forces, a stronger non-adversarial
# baseline. It is a configuration, not a class (`--algo td3_dr` is TD3 with this file): the training
# env draws w uniformly in the env's own disturbance bound, the same box RDDPG's adversary acts in
# (`disturbance_bound` is left at the env's default on purpose). Needs an env with the disturbance
# channel. As in rl-zoo3, these env_kwargs apply to training only: the evaluation env is nominal unless
# `--eval-env-kwargs` says otherwise (pass the evaluation disturbance there, see docs/guide/zoo.md).
# Otherwise identical to td3.yml (the paper's table; same deviation on the single learning rate).
QuadTrack-v0:
  n_timesteps: !!float 5e5
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.2
  learning_starts: 10000
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs:
    disturbance: 'uniform'
