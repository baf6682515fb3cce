# PR-MDP (Tessler, Efroni and Mannor 2019): with probability alpha the adversary's action replaces
# the user's.
# QuadTrack-v0 holds the learning-to-fly recipe, the same as td3.yml's and rddpg.yml's wherever the
# algorithms share a setting (docs/guide/learning_to_fly.md has its ablation); the paper's table as printed is
# hyperparams/paper/prmdp.yml (--conf-file).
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
    # as rddpg.yml: the adversary starts at mu(x) = 0 (mid-range commands) and does not learn for the first
    # 100 000 steps, so that the user learns to fly before the adversary takes over its action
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
  # PR-MDP's own setting: alpha = 0.1, the probability that the adversary's action replaces the user's
  # (Tessler et al. 2019). No target_aggregation: the critics are TD3's, with its clipped double Q
  # (the pessimistic target, as rddpg.yml's max_cost).
  alpha: 0.1
  # The reference code's schedule: 10 user updates to 1 adversary update.
  n_actor_updates: 10
  n_adversary_updates: 1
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
  alpha: 0.1
  # The reference code's schedule: 10 actor updates to 1 adversary update.
  n_actor_updates: 10
  n_adversary_updates: 1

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
  alpha: 0.1
  # The reference code's schedule: 10 actor updates to 1 adversary update.
  n_actor_updates: 10
  n_adversary_updates: 1
