# RARL (Pinto et al. 2017) in its off-policy TD3 form: two TD3 learners in alternating phases. RARL has
# no eta: its adversary's reward is the opposite of the user's, bounded only by the env's disturbance box.
# QuadTrack-v0 holds the learning-to-fly recipe, the same as td3.yml's and rddpg.yml's wherever the
# algorithms share a setting (docs/guide/learning_to_fly.md has its ablation); the paper's table as printed is
# hyperparams/paper/rarl.yml (--conf-file).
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
    # r = 0.5 + exp(-2 c_user) while flying, 0 on the failing step: flying always beats crashing
    - gym_quad_adv.training.FlightReward:
        bonus: 0.5
        cost_scale: 2.0
        position_weight: 0.0
        shape: exp
  callback:
    # as rddpg.yml: the adversary starts at mu(x) = 0 and does not learn for the first 100 000 steps, so that
    # the user learns to fly before it is pushed (RARL's adversary phases then train only the critics)
    - sb3_robust.common.callbacks.FreezeAdversary:
        until: 100000
    # the paper's cost on Traj (1) and (2), nominal and +-0.2 N, every 25 000 steps: evaluations.csv and
    # best_model.zip in the run folder (its episodes are seeded apart from the final evaluation's)
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        # in a worker process on the second core, while training goes on
        asynchronous: true
  # Deviation: the actors at the critics' rate (the paper: 1e-4 for both actors), all decayed linearly to 0
  learning_rate: lin_1e-3
  adversary_learning_rate: lin_1e-3
  critic_learning_rate: lin_1e-3
  # RARL's own setting, its phases: the class's defaults (the paper gives none), 1000 env steps of user
  # learning then 1000 of adversary learning, multiples of train_freq so that the phases are exact. The
  # user therefore learns in half of the 3e5 steps. RARL has no eta and no target_aggregation: each
  # player is a TD3 learner on its own critics, with TD3's clipped double Q (the pessimistic target).
  n_user_steps: 1000
  n_adversary_steps: 1000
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
  batch_size: 256
  gamma: 0.99
  action_noise: 0.2
  adversary_noise: 0.2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[64, 64])"
  # Phase lengths: the class's defaults, written out (the paper does not give RARL's).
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
  # Phase lengths: the class's defaults, written out (the paper does not give RARL's).
  n_user_steps: 1000
  n_adversary_steps: 1000
