# RDDPG (the paper's method), the recommended setting: the paper's H-infinity game at its eta = 10, with the
# adversary learning faster than the user. python -m sb3_robust.train --algo rddpg --env QuadTrack-v0
# trains it. The paper's table as printed is hyperparams/paper/rddpg.yml; the learning-to-fly recipe that the
# seven algorithms' comparison trains is hyperparams/recipe/rddpg.yml. Each deviation from the paper below
# says in one line what it does; the evidence is docs/studies/robustness.md.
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
    # Deviation: the model saved is the uniform average of the user's iterates over the second half of
    # training, one every 1000 steps, not its last iterate (the last iterate of the game cycles)
    - sb3_robust.common.callbacks.AverageUserIterates:
        start: 225000
        every: 1000
    # The paper's protocol every 25 000 steps, in a worker process on the second core
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        asynchronous: true
  # Deviation: the user's actor at 3e-4 (the paper: 1e-4), decayed linearly to 0
  learning_rate: lin_3e-4
  # Deviation: the adversary at 1e-3 (the paper: 1e-4), the faster player: the game settles at a local
  # minimax point instead of cycling, and no seed of five falls to the fresh attackers at 0.1 N
  adversary_learning_rate: lin_1e-3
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
  # Deviation: [64, 64] tanh networks (the paper: [256, 256])
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"

LinearGame-v0:
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-4
  adversary_learning_rate: !!float 1e-4
  critic_learning_rate: !!float 1e-3
  # Deviation: eta = 1.5, LinearGame's own default, where the adversary matters (saddle adversary gain
  # 0.445). At the paper's 10 the saddle adversary's gain is 0.0066: the game would be nearly nominal.
  eta: 1.5
  batch_size: 256
  gamma: 0.99
  action_noise: 0.2
  adversary_noise: 0.2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[64, 64])"

default:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-4
  adversary_learning_rate: !!float 1e-4
  critic_learning_rate: !!float 1e-3
  eta: 10.0
  batch_size: 256
  gamma: 0.99
  action_noise: 0.2
  adversary_noise: 0.2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[256, 256])"
