!!python/object/apply:collections.OrderedDict
- - - action_noise
    - 0.1
  - - adversary_learning_rate
    - lin_1e-3
  - - adversary_noise
    - 0.1
  - - batch_size
    - 256
  - - callback
    - - sb3_robust.common.callbacks.FreezeAdversary:
          until: 100000
      - sb3_robust.common.callbacks.AverageUserIterates:
          every: 1000
          start: 225000
      - sb3_robust.evaluation.callbacks.PaperEvalCallback:
          asynchronous: true
          eval_freq: 25000
          n_episodes: 50
  - - critic_learning_rate
    - lin_1e-3
  - - env_kwargs
    - disturbance_bound: 0.15
      max_position_error: 1.0
  - - env_wrapper
    - - gym_quad_adv.training.FlightReward:
          bonus: 2.0
          cost_scale: 0.25
          position_weight: 2.0
          shape: linear
  - - eta
    - 5.0
  - - gamma
    - 0.99
  - - gradient_steps
    - 2
  - - learning_rate
    - lin_3e-4
  - - learning_starts
    - 15000
  - - n_envs
    - 20
  - - n_timesteps
    - 450000.0
  - - policy
    - MlpPolicy
  - - policy_kwargs
    - dict(net_arch=[64, 64], activation_fn=nn.Tanh)
  - - train_freq
    - 1
  - - vec_env_class
    - gym_quad_adv.vector_env.QuadTrackVecEnv
