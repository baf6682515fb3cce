# Stock Stable-Baselines3 TD3: the paper's TD3 baseline (no disturbance in training).
# QuadTrack-v0 holds the learning-to-fly recipe, the same for every algorithm (the paper: "All algorithms
# were trained using the same set of hyperparameters"); docs/guide/learning_to_fly.md has its ablation.
# The paper's table as printed is hyperparams/paper/td3.yml (--conf-file).
# Envs without an entry here fall back to rl-zoo3's own td3.yml (e.g. Pendulum-v1), then to `default`.
QuadTrack-v0:
  n_timesteps: !!float 3e5
  policy: 'MlpPolicy'
  # Trains on a batch of 20 drones stepped together on the numpy backend (QuadTrackVecEnv, its channel
  # batched); one batched drone trains bit for bit as one numpy env (docs/guide/performance.md)
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  # Training-side options only; the evaluation is the paper's env and cost. Episodes fail at 1 m instead
  # of 5 m (gym_quad_adv.training explains each option).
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
    # the paper's cost on Traj (1) and (2), nominal and +-0.2 N, every 25 000 steps: evaluations.csv and
    # best_model.zip in the run folder (its episodes are seeded apart from the final evaluation's)
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        # in a worker process on the second core, while training goes on
        asynchronous: true
  # Deviation: SB3's TD3 has one learning rate for its actor and its critics: the paper's critic rate,
  # decayed linearly to 0 (a constant rate lets a flying policy drift off again).
  learning_rate: lin_1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  # Deviation: exploration 0.1 instead of 0.2 (0.2 is about +-40 % thrust on a motor below hover).
  noise_std: 0.1
  learning_starts: 15000
  # Deviation: 0.1 updates per env step, the actor every second one (Learning to Fly in Seconds).
  # 0.1 updates per env step as gradient_steps / (train_freq * n_envs) = 2 / (1 * 20): SB3 counts train_freq
  # in steps of all the envs together
  train_freq: 1
  gradient_steps: 2
  policy_delay: 2
  # The paper gives no network size: [64, 64] tanh, as Learning to Fly in Seconds.
  # Adam's fused kernel, as the robust algorithms' policies use by default (the same update to float
  # rounding, about a quarter less time per gradient step here: benchmarks/fused_adam.py)
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh, optimizer_kwargs=dict(fused=True))"

LinearGame-v0:
  # The 1-D game learns in a few thousand steps; small networks suffice for linear gains.
  n_timesteps: !!float 2e4
  policy: 'MlpPolicy'
  learning_rate: !!float 1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  noise_std: 0.2
  learning_starts: 1000
  policy_kwargs: "dict(net_arch=[64, 64])"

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
