# RARL's learning-to-fly recipe, the one the recipe's comparison trains (make reproduce
# SHIPPED=trained_agents/recipe REPRODUCE_ARGS=--recipe, docs/studies/recipe_comparison.md): two TD3 learners
# in alternating phases; the adversary's reward is the opposite of the user's (no eta), bounded only by the
# env's disturbance box. Train it with python -m sb3_robust.train --algo rarl --env QuadTrack-v0 --conf-file
# hyperparams/recipe/rarl.yml. RARL's recommended setting is hyperparams/rarl.yml; the evidence is
# docs/guide/learning_to_fly.md.
QuadTrack-v0:
  # Deviation: 300 000 steps (paper/rarl.yml: 500 000, the paper gives none): the rates decay to 0 over them
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  # 20 drones stepped as one batch on the numpy backend; one batched drone trains as one env, bit for bit
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  env_kwargs:
    # Training only: an episode ends 1 m from the target (the evaluation: the paper's 5 m)
    max_position_error: 1.0
  env_wrapper:
    # Deviation: r = 0.5 + exp(-2 c_user) while flying, 0 on failing (the paper: -c_user): crashing never pays
    - gym_quad_adv.training.FlightReward:
        bonus: 0.5
        cost_scale: 2.0
        position_weight: 0.0
        shape: exp
  callback:
    # Deviation: the adversary stays at mu(x) = 0 for the first 100 000 steps, so the user learns to fly first
    - sb3_robust.common.callbacks.FreezeAdversary:
        until: 100000
    # The paper's protocol every 25 000 steps, in a worker process on the second core
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        asynchronous: true
  # Deviation: the actors at the critics' rate 1e-3 (the paper: 1e-4), all three decayed linearly to 0
  learning_rate: lin_1e-3
  adversary_learning_rate: lin_1e-3
  critic_learning_rate: lin_1e-3
  # RARL's phases (the paper gives none): the class's defaults, 1000 env steps of each player in turn
  n_user_steps: 1000
  n_adversary_steps: 1000
  batch_size: 256
  gamma: 0.99
  # Deviation: exploration noise 0.1 for both players (the paper: 0.2)
  action_noise: 0.1
  adversary_noise: 0.1
  # Deviation: 15 000 env steps of random actions before the first update (paper/rarl.yml: 10 000)
  learning_starts: 15000
  # Deviation: 0.1 updates per env step (2 per step of the 20-drone batch), the actors every second one
  train_freq: 1
  gradient_steps: 2
  policy_delay: 2
  # Deviation: [64, 64] tanh networks (paper/rarl.yml: [256, 256])
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"

LinearGame-v0:
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-4
  adversary_learning_rate: !!float 1e-4
  critic_learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  action_noise: 0.2
  adversary_noise: 0.2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[64, 64])"
  # RARL's phases (the paper gives none): the class's defaults, written out
  n_user_steps: 1000
  n_adversary_steps: 1000

default:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-4
  adversary_learning_rate: !!float 1e-4
  critic_learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  action_noise: 0.2
  adversary_noise: 0.2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[256, 256])"
  # RARL's phases (the paper gives none): the class's defaults, written out
  n_user_steps: 1000
  n_adversary_steps: 1000
