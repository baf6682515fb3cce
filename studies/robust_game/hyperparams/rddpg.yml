# RDDPG on the paper's game, the game study's setting (docs/studies/robustness.md): the robust default
# hyperparams/rddpg.yml with the adversary as the slower player. Train it with python -m sb3_robust.train
# --algo rddpg --env QuadTrack-v0 --conf-file studies/robust_game/hyperparams/rddpg.yml. studies/robust_game/hyperparams/rdpg.yml and studies/robust_game/hyperparams/rarl.yml
# play the same game on the same schedule, studies/robust_game/hyperparams/td3.yml is TD3 on its reward. The paper's table as printed is
# hyperparams/paper/rddpg.yml; each deviation from it below says in one line what it does.
QuadTrack-v0:
  # Deviation: 450 000 steps (paper/rddpg.yml: 500 000, the recipe: 300 000): the rates decay to 0 over them
  n_timesteps: !!float 4.5e5
  policy: 'MlpPolicy'
  # 20 drones stepped as one batch on the numpy backend; one batched drone trains as one env, bit for bit
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  env_kwargs:
    # Training only: an episode ends 1 m from the target (the evaluation: the paper's 5 m)
    max_position_error: 1.0
    # Deviation: the adversary trains at 0.15 N, 1.5 times the 0.1 N bound the robustness tests use
    disturbance_bound: 0.15
  env_wrapper:
    # The paper's game cost up to a positive scale and a constant: r = b - s (c_user + (k / s) |e_p|^2) while
    # flying, 0 on the failing step; the buffer adds eta^2 |w|^2, so eta_paper = eta / sqrt(s) = 5 / 0.5 = 10.
    # Deviation: bonus 2 sets the failure penalty b / (s (1 - gamma)) at 800 (the paper's 1000 is bonus 2.5)
    # Deviation: position_weight 2 weighs the position error at alpha 18 (the paper: 10)
    - gym_quad_adv.training.FlightReward:
        bonus: 2.0
        cost_scale: 0.25
        position_weight: 2.0
        shape: linear
  callback:
    # Deviation: the adversary stays at mu(x) = 0 for the first 100 000 steps, so the user learns to fly first
    - sb3_robust.common.callbacks.FreezeAdversary:
        until: 100000
    # The paper's protocol every 25 000 steps, in a worker process on the second core
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        asynchronous: true
  # Deviation: the user's actor at 3e-4 (the paper: 1e-4), decayed linearly to 0
  learning_rate: lin_3e-4
  # Deviation: the adversary at the paper's 1e-4 decayed linearly to 0, a third of the user's: the slower one
  adversary_learning_rate: lin_1e-4
  # Deviation: the critics at the paper's 1e-3, decayed linearly to 0
  critic_learning_rate: lin_1e-3
  # eta = 5 on the scaled cost is the paper's eta = 10 (see env_wrapper)
  eta: 5.0
  # Deviation: TD3's clipped double Q in reward terms (the paper's min_cost never flew)
  target_aggregation: 'max_cost'
  batch_size: 256
  gamma: 0.99
  # Deviation: exploration noise 0.1 for both players (the paper: 0.2)
  action_noise: 0.1
  adversary_noise: 0.1
  # Deviation: 15 000 env steps of random actions before the first update (paper/rddpg.yml: 10 000)
  learning_starts: 15000
  # Deviation: 0.1 updates per env step (2 per step of the 20-drone batch), the actors every second one
  train_freq: 1
  gradient_steps: 2
  policy_delay: 2
  # Deviation: [64, 64] tanh networks (paper/rddpg.yml: [256, 256])
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"

