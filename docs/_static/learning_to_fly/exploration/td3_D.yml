QuadTrack-v0:
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  env_kwargs:
    max_position_error: 1.0
  env_wrapper:
    - gym_quad_adv.training.FlightReward:
        bonus: 4.0
        cost_scale: 0.5
        position_weight: 5.0
        shape: linear
  callback:
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
  learning_rate: lin_1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.1
  learning_starts: 15000
  train_freq: 10
  gradient_steps: 1
  policy_delay: 2
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"
