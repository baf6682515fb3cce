# RARL on the default RDDPG's game and schedule (hyperparams/rddpg.yml), for the fair comparison of
# make reproduce: its reward, eta, bound, rates, budget, freeze and averaged user on RARL's alternating TD3
# learners. python -m sb3_robust.train --algo rarl --env QuadTrack-v0 --conf-file hyperparams/game/rarl.yml
# trains it.
# The paper's table as printed is hyperparams/paper/rarl.yml; each deviation is hyperparams/rddpg.yml's.
QuadTrack-v0:
  # Deviation: 450 000 steps (paper/rarl.yml: 500 000): the rates decay to 0 over them
  n_timesteps: !!float 4.5e5
  policy: 'MlpPolicy'
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  env_kwargs:
    max_position_error: 1.0
    # Deviation: the adversary trains at 0.15 N, 1.5 times the 0.1 N bound the robustness tests use
    disturbance_bound: 0.15
  env_wrapper:
    # The paper's game at eta_paper = eta / sqrt(s) = 10, as hyperparams/rddpg.yml
    # Deviation: failure penalty 800 (the paper: 1000) and alpha 18 (the paper: 10), as hyperparams/rddpg.yml
    - gym_quad_adv.training.FlightReward:
        bonus: 2.0
        cost_scale: 0.25
        position_weight: 2.0
        shape: linear
  callback:
    # Deviation: the adversary stays at mu(x) = 0 for the first 100 000 steps, so the user learns to fly first
    - sb3_robust.common.callbacks.FreezeAdversary:
        until: 100000
    # Deviation: the model saved is the uniform average of the user's iterates over the second half of
    # training, one every 1000 steps, as hyperparams/rddpg.yml
    - sb3_robust.common.callbacks.AverageUserIterates:
        start: 225000
        every: 1000
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        asynchronous: true
  # Deviation: the user's actor at 3e-4 (the paper: 1e-4), decayed linearly to 0
  learning_rate: lin_3e-4
  # Deviation: the adversary at 1e-3 (the paper: 1e-4), the faster player, as hyperparams/rddpg.yml
  adversary_learning_rate: lin_1e-3
  # Deviation: the critics at the paper's 1e-3, decayed linearly to 0
  critic_learning_rate: lin_1e-3
  # Deviation: eta = 5 (RARL: none): the adversary plays the game's c_user - eta^2 |w|^2, not c_user alone
  eta: 5.0
  batch_size: 256
  gamma: 0.99
  # Deviation: exploration noise 0.1 for both players (the paper: 0.2)
  action_noise: 0.1
  adversary_noise: 0.1
  # Deviation: 15 000 env steps of random actions before the first update (paper/rarl.yml: 10 000)
  learning_starts: 15000
  # Deviation: 0.1 updates per env step (2 per step of the 20-drone batch)
  train_freq: 1
  gradient_steps: 2
  # RARL's phases, as paper/rarl.yml: 1000 env steps of each player in turn
  n_user_steps: 1000
  n_adversary_steps: 1000
  # Deviation: the actors at every second critic update (TD3's delay)
  policy_delay: 2
  # Deviation: [64, 64] tanh networks (paper/rarl.yml: [256, 256])
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"
