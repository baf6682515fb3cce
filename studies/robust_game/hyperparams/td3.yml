# TD3 on the reward of the paper's game, the game study's baseline (docs/studies/robustness.md): td3.yml's
# recipe with studies/robust_game/hyperparams/rddpg.yml's linear reward in place of the bounded exp one, so that TD3 and the game's RDDPG
# are compared on one reward. Train it with python -m sb3_robust.train --algo td3 --env QuadTrack-v0
# --conf-file studies/robust_game/hyperparams/td3.yml. The paper's table as printed is hyperparams/paper/td3.yml.
QuadTrack-v0:
  # Deviation: 300 000 steps (paper/td3.yml: 500 000, the paper gives none): the rate decays to 0 over them
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  # 20 drones stepped as one batch on the numpy backend; one batched drone trains as one env, bit for bit
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  env_kwargs:
    # Training only: an episode ends 1 m from the target (the evaluation: the paper's 5 m)
    max_position_error: 1.0
  env_wrapper:
    # The game's reward without its adversary, the paper's cost up to a positive scale and a constant:
    # r = b - s (c_user + (k / s) |e_p|^2) while flying, 0 on the failing step (as studies/robust_game/hyperparams/rddpg.yml)
    # Deviation: bonus 2 sets the failure penalty b / (s (1 - gamma)) at 800 (the paper's 1000 is bonus 2.5)
    # Deviation: position_weight 2 weighs the position error at alpha 18 (the paper: 10)
    - gym_quad_adv.training.FlightReward:
        bonus: 2.0
        cost_scale: 0.25
        position_weight: 2.0
        shape: linear
  callback:
    # The paper's protocol every 25 000 steps, in a worker process on the second core
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        asynchronous: true
  # Deviation: SB3's one rate for actor and critics at the paper's critic rate, decayed linearly to 0
  learning_rate: lin_1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  # Deviation: exploration noise 0.1 (the paper: 0.2, about +-40 % of a motor's thrust below hover)
  noise_std: 0.1
  # Deviation: 15 000 env steps of random actions before the first update (paper/td3.yml: 10 000)
  learning_starts: 15000
  # Deviation: 0.1 updates per env step (2 per step of the 20-drone batch), the actor every second one
  train_freq: 1
  gradient_steps: 2
  policy_delay: 2
  # Deviation: [64, 64] tanh networks (paper/td3.yml: [256, 256])
  # Adam's fused kernel: the same update to float rounding, a quarter less time (benchmarks/fused_adam.py)
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, optimizer_kwargs=dict(fused=True))"
