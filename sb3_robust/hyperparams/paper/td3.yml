# The paper's table, every value as printed ("Algorithm parameters"), for comparison with the recipe in
# ../td3.yml: python -m sb3_robust.train --algo td3 --env QuadTrack-v0 --conf-file <this file>.
# docs/guide/learning_to_fly.md compares the two.
# Stock Stable-Baselines3 TD3 on the nominal env: the paper's TD3 baseline (no disturbance in training).
# The paper's table ("Algorithm parameters") sets the QuadTrack-v0 values and applies them to every
# algorithm: actor lr 1e-4, adversary lr 1e-4, critic lr 1e-3, batch 256, gamma 0.99, sigma 0.2.
# Envs without an entry here fall back to rl-zoo3's own td3.yml (e.g. Pendulum-v1), then to `default`.
QuadTrack-v0:
  # The paper states no training budget; 5e5 steps is our choice for every algorithm.
  n_timesteps: !!float 5e5
  policy: 'MlpPolicy'
  # Deviation: SB3's TD3 has one learning rate for its actor and its critics. We give both the paper's
  # critic rate 1e-3 (TD3's own default) rather than the actor's 1e-4.
  learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.2
  learning_starts: 10000
  # The paper gives no network size: two layers of 256 for every algorithm.
  policy_kwargs: "dict(net_arch=[256, 256])"
