# TD3 with domain randomisation: stock TD3 trained under random forces, a stronger non-adversarial
# baseline. It is a configuration, not a class (`--algo td3_dr` is TD3 with this file): the training
# env draws w uniformly in the env's own disturbance bound, the same box RDDPG's adversary acts in.
# Needs an env with the disturbance channel. As in rl-zoo3, these env_kwargs apply to training only: the
# evaluation env is nominal unless `--eval-env-kwargs` says otherwise (see docs/guide/zoo.md).
# QuadTrack-v0 holds the learning-to-fly recipe, the same as td3.yml's and rddpg.yml's wherever the
# algorithms share a setting (docs/guide/learning_to_fly.md has its ablation); the paper's table as printed is
# hyperparams/paper/td3_dr.yml (--conf-file).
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
    # TD3-DR's own setting, its training disturbance: w uniform in the env's own bound (0.1 N per axis,
    # the box RDDPG's adversary acts in; disturbance_bound is left at the env's default on purpose)
    disturbance: 'uniform'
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
  # decayed linearly to 0 (as td3.yml)
  learning_rate: lin_1e-3
  batch_size: 256
  gamma: 0.99
  noise_type: 'normal'
  # Deviation: exploration 0.1 instead of 0.2 (as td3.yml)
  noise_std: 0.1
  learning_starts: 15000
  # Deviation: 0.1 updates per env step, the actor every second one (as td3.yml)
  # 0.1 updates per env step as gradient_steps / (train_freq * n_envs) = 2 / (1 * 20): SB3 counts train_freq
  # in steps of all the envs together
  train_freq: 1
  gradient_steps: 2
  policy_delay: 2
  # Adam's fused kernel, as the robust algorithms' policies use by default (the same update to float
  # rounding, about a quarter less time per gradient step here: benchmarks/fused_adam.py)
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
