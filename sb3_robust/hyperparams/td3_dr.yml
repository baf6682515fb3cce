# TD3-DR, TD3 with domain randomisation: stock TD3 trained under forces drawn uniformly in the env's own
# disturbance bound (the box RDDPG's adversary acts in), a non-adversarial robust baseline. `--algo td3_dr`
# is TD3 with this file: python -m sb3_robust.train --algo td3_dr --env QuadTrack-v0 trains it. QuadTrack-v0
# is td3.yml's learning-to-fly recipe plus the training disturbance; the paper's table as printed is
# hyperparams/paper/td3_dr.yml; the evidence is docs/guide/learning_to_fly.md.
QuadTrack-v0:
  # Deviation: 300 000 steps (paper/td3_dr.yml: 500 000, the paper gives none): the rate decays to 0 over them
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  # 20 drones stepped as one batch on the numpy backend; one batched drone trains as one env, bit for bit
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  # Training only, as in rl-zoo3: the evaluation env is nominal unless --eval-env-kwargs says otherwise
  # (docs/guide/zoo.md)
  env_kwargs:
    # An episode ends 1 m from the target (the evaluation: the paper's 5 m)
    max_position_error: 1.0
    # TD3-DR's own setting: w uniform in the env's default bound, 0.1 N per axis (left unset on purpose)
    disturbance: 'uniform'
  env_wrapper:
    # Deviation: r = 0.5 + exp(-2 c_user) while flying, 0 on failing (the paper: -c_user): crashing never pays
    - gym_quad_adv.training.FlightReward:
        bonus: 0.5
        cost_scale: 2.0
        position_weight: 0.0
        shape: exp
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
  # Deviation: 15 000 env steps of random actions before the first update (paper/td3_dr.yml: 10 000)
  learning_starts: 15000
  # Deviation: 0.1 updates per env step (2 per step of the 20-drone batch), the actor every second one
  train_freq: 1
  gradient_steps: 2
  policy_delay: 2
  # Deviation: [64, 64] tanh networks (paper/td3_dr.yml: [256, 256])
  # Adam's fused kernel: the same update to float rounding, a quarter less time (benchmarks/fused_adam.py)
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, optimizer_kwargs=dict(fused=True))"

LinearGame-v0:
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[64, 64])"
  env_kwargs:
    disturbance: 'uniform'

default:
  n_timesteps: !!float 1e5
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[256, 256])"
  env_kwargs:
    disturbance: 'uniform'
