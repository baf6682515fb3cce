# The paper's table, every value as printed ("Algorithm parameters"), for comparison with the recipe in
# ../rarl.yml: python -m sb3_robust.train --algo rarl --env QuadTrack-v0 --conf-file <this file>.
# docs/guide/learning_to_fly.md compares the two.
# RARL (Pinto et al. 2017) in its off-policy TD3 form: two TD3 learners in alternating phases. The
# paper's table, the same for every algorithm: user actor lr 1e-4 (learning_rate), adversary lr 1e-4,
# critic lr 1e-3, batch 256, gamma 0.99, sigma 0.2 for both players. RARL has no eta: its adversary's
# reward is +c_user, bounded only by the env's disturbance box.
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
  # Phase lengths: the class's defaults, written out (the paper does not give RARL's).
  n_user_steps: 1000
  n_adversary_steps: 1000
