# RDPG on the paper's game (python -m sb3_robust.train --algo rdpg --env QuadTrack-v0 --conf-file
# hyperparams/game/rdpg.yml): hyperparams/game/rddpg.yml's game and schedule (the same reward, eta, bound,
# rates, budget and freeze) on RDPG's update, for the issue on robustness's fair comparison: an algorithm
# whose training the game changes is retrained under the same game. Only what RDPG lacks is dropped (TD3's
# twin critics, target smoothing and delay). Measured in docs/guide/robustness.md.
QuadTrack-v0:
  n_timesteps: !!float 4.5e5
  policy: 'MlpPolicy'
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  # RDDPG's game yml's settings (hyperparams/game/rddpg.yml has the reasons): the adversary trained at
  # 0.15 N, 1.5 times the tests' 0.1 N, in a 1 m training ball
  env_kwargs:
    max_position_error: 1.0
    disturbance_bound: 0.15
  # the paper's game at eta_paper = eta / sqrt(s) = 10, as hyperparams/game/rddpg.yml
  env_wrapper:
    - gym_quad_adv.training.FlightReward:
        bonus: 2.0
        cost_scale: 0.25
        position_weight: 2.0
        shape: linear
  callback:
    - sb3_robust.common.callbacks.FreezeAdversary:
        until: 100000
    - sb3_robust.evaluation.callbacks.PaperEvalCallback:
        eval_freq: 25000
        n_episodes: 50
        asynchronous: true
  learning_rate: lin_3e-4
  adversary_learning_rate: lin_1e-4
  critic_learning_rate: lin_1e-3
  eta: 5.0
  batch_size: 256
  gamma: 0.99
  action_noise: 0.1
  adversary_noise: 0.1
  learning_starts: 15000
  train_freq: 1
  gradient_steps: 2
  policy_kwargs: "dict(net_arch=[64, 64], activation_fn=nn.Tanh)"
