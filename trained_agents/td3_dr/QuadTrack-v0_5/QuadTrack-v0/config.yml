!!python/object/apply:collections.OrderedDict
- - - batch_size
    - 256
  - - callback
    - - sb3_robust.evaluation.callbacks.PaperEvalCallback:
          asynchronous: true
          eval_freq: 25000
          n_episodes: 50
  - - env_kwargs
    - disturbance: uniform
      max_position_error: 1.0
  - - env_wrapper
    - - gym_quad_adv.training.FlightReward:
          bonus: 0.5
          cost_scale: 2.0
          position_weight: 0.0
          shape: exp
  - - gamma
    - 0.99
  - - gradient_steps
    - 2
  - - learning_rate
    - lin_1e-3
  - - learning_starts
    - 15000
  - - n_envs
    - 20
  - - n_timesteps
    - 300000.0
  - - noise_std
    - 0.1
  - - noise_type
    - normal
  - - policy
    - MlpPolicy
  - - policy_delay
    - 2
  - - policy_kwargs
    - dict(net_arch=[64, 64], activation_fn=nn.Tanh, optimizer_kwargs=dict(fused=True))
  - - train_freq
    - 1
  - - vec_env_class
    - gym_quad_adv.vector_env.QuadTrackVecEnv
