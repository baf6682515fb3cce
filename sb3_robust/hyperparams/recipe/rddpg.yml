# RDDPG's learning-to-fly recipe: the bounded shaped flight reward, the same as td3.yml's wherever the two
# algorithms share a setting (docs/guide/learning_to_fly.md has its ablation). It is the recipe the seven
# algorithms' comparison trains (make reproduce, trained_agents/rddpg/); its game is empty (J <= 0 for every
# pair of policies), so it is not RDDPG's default. Train it with --conf-file hyperparams/recipe/rddpg.yml.
QuadTrack-v0:
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  # Trains on a batch of 20 drones stepped together on the numpy backend (QuadTrackVecEnv, its channel
  # batched); one batched drone trains bit for bit as one numpy env (docs/guide/performance.md)
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  # Training-side options only (gym_quad_adv.training); the evaluation is the paper's env and cost.
  env_kwargs:
    max_position_error: 1.0
  env_wrapper:
    # r = 0.5 + exp(-2 c_user) while flying, 0 on the failing step; the buffer adds eta^2 |w|^2
    - gym_quad_adv.training.FlightReward:
        bonus: 0.5
        cost_scale: 2.0
        position_weight: 0.0
        shape: exp
  callback:
    # RDDPG's own setting: the adversary starts at mu(x) = 0 and does not learn for the first 100 000
    # steps, so that the user learns to fly before it is pushed (without it, training episodes last about
    # 40 steps: the adversary learns to push the drone out of the training ball at once)
    - sb3_robust.common.callbacks.FreezeAdversary:
        until: 100000
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        # in a worker process on the second core, while training goes on
        asynchronous: true
  # Deviation: the actors at the critics' rate (the paper: 1e-4 for both actors), all decayed linearly to 0
  learning_rate: lin_1e-3
  adversary_learning_rate: lin_1e-3
  critic_learning_rate: lin_1e-3
  # Deviation: eta = 5 instead of 10. The buffer adds eta^2 |w|^2 to a flight reward in (0.5, 1.5]: at
  # eta = 10 an adversary at its bound adds up to 3 per step and swamps the user's signal (eta 20 hardly
  # flew, eta 10 flew at 2.4x the controller, eta 5 at TD3's cost; docs/guide/learning_to_fly.md)
  eta: 5.0
  # Deviation: TD3's clipped double Q (in reward terms); the paper's min_cost never flew
  target_aggregation: 'max_cost'
  batch_size: 256
  gamma: 0.99
  # Deviation: exploration 0.1 for both players instead of 0.2
  action_noise: 0.1
  adversary_noise: 0.1
  learning_starts: 15000
  # Deviation: 0.1 updates per env step, the actors every second one (as td3.yml)
  # 0.1 updates per env step as gradient_steps / (train_freq * n_envs) = 2 / (1 * 20): SB3 counts train_freq
  # in steps of all the envs together
  train_freq: 1
  gradient_steps: 2
  policy_delay: 2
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
