# RDPG's learning-to-fly recipe, the one the recipe's comparison trains (make reproduce
# SHIPPED=trained_agents/recipe REPRODUCE_ARGS=--recipe, docs/studies/recipe_comparison.md): one critic, no
# target smoothing and no policy delay (both actors step at every critic update). Train it with
# python -m sb3_robust.train --algo rdpg --env QuadTrack-v0 --conf-file hyperparams/recipe/rdpg.yml.
# RDPG's recommended setting is hyperparams/rdpg.yml; the evidence is docs/guide/learning_to_fly.md.
QuadTrack-v0:
  # Deviation: 300 000 steps (paper/rdpg.yml: 500 000, the paper gives none): the rates decay to 0 over them
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  # 20 drones stepped as one batch on the numpy backend; one batched drone trains as one env, bit for bit
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  env_kwargs:
    # Training only: an episode ends 1 m from the target (the evaluation: the paper's 5 m)
    max_position_error: 1.0
  env_wrapper:
    # The buffer adds eta^2 |w|^2 to this reward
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
  # Deviation: eta = 5 (the paper: 10, whose eta^2 |w|^2, 3 per step at the bound, swamps the flight reward)
  eta: 5.0
  batch_size: 256
  gamma: 0.99
  # Deviation: exploration noise 0.1 for both players (the paper: 0.2)
  action_noise: 0.1
  adversary_noise: 0.1
  # Deviation: 15 000 env steps of random actions before the first update (paper/rdpg.yml: 10 000)
  learning_starts: 15000
  # Deviation: 0.1 updates per env step (2 per step of the 20-drone batch), both actors at every one
  train_freq: 1
  gradient_steps: 2
  # Deviation: [64, 64] tanh networks (paper/rdpg.yml: [256, 256])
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
