# RDDPG on the paper's game (python -m sb3_robust.train --algo rddpg --env QuadTrack-v0 --conf-file
# hyperparams/game/rddpg.yml): hyperparams/rddpg.yml's recipe with the game cost c_user - eta^2 |w|^2 in
# linear form at the paper's eta = 10, instead of the recipe's bounded exp shaping (whose J <= 0 holds for
# every pair of policies, so the H-infinity certificate says nothing). Measured in docs/guide/robustness.md.
# hyperparams/game/rdpg.yml and hyperparams/game/rarl.yml play the same game on the same schedule.
QuadTrack-v0:
  # Deviation: 450 000 steps (the paper's table and the recipe: 300 000; the rates decay to 0 over them).
  # The budget lever of docs/guide/robustness.md: 4 of 5 seeds fly every wind episode (3 of 5 at 300 000)
  n_timesteps: !!float 4.5e5
  policy: 'MlpPolicy'
  # Trains on a batch of 20 drones stepped together on the numpy backend (QuadTrackVecEnv, its channel
  # batched); one batched drone trains bit for bit as one numpy env (docs/guide/performance.md)
  n_envs: 20
  vec_env_class: gym_quad_adv.vector_env.QuadTrackVecEnv
  # Training-side options only (gym_quad_adv.training); the evaluation is the paper's env and cost.
  env_kwargs:
    max_position_error: 1.0
    # Deviation: the adversary trained at 0.15 N, 1.5 times the tests' 0.1 N (the paper trains and tests
    # at one bound): under the fresh attacker at 0.1 N the seeds fail 0, 0, 0, 0 and 5 % at 300 000 steps,
    # against 95, 0, 0, 0 and 0 % at 0.1 N (docs/guide/robustness.md, "Levers")
    disturbance_bound: 0.15
  env_wrapper:
    # The paper's game up to a positive scale and a constant: r = b - s (c_user + (k / s) ||e_p||^2) while
    # flying, 0 on the failing step, and the buffer adds eta^2 |w|^2, so the learner maximises
    #   b / (1 - gamma) - s [sum_k gamma^k (c_user' - (eta^2 / s) |w|^2) + gamma^T b / (s (1 - gamma))],
    # the paper's discounted game cost at eta_paper = eta / sqrt(s) = 5 / 0.5 = 10 (the paper's table), with
    # a failure penalty zeta' = b / (s (1 - gamma)) = 800 at the failing step T (the paper's 1000 is
    # bonus 2.5) and c_user' = c_user + 8 ||e_p||^2, the paper's cost at alpha = 18 instead of 10
    # (docs/guide/robustness.md has the argument and the ablation of each setting).
    # Deviation: position_weight 2 (alpha 18): at alpha 10 (position_weight 0) seed 1 lost its tracking
    # before its adversary learned (nominal 289 at 75 000 steps, 1653 at 100 000).
    - gym_quad_adv.training.FlightReward:
        bonus: 2.0
        cost_scale: 0.25
        position_weight: 2.0
        shape: linear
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
  # Deviation: the user's actor at 3e-4 (the paper: 1e-4 for both actors; the recipe: 1e-3, the critics'
  # rate), decayed linearly to 0. At lin_1e-3 seed 2 lost the game (100 % failures from 200 000 steps on)
  # and 2 of 5 seeds flew every wind episode; at lin_3e-4 no seed fails the protocol, 3 of 5 fly every wind
  # episode and 4 of 5 survive the fresh attacker at 0.1 N (docs/guide/robustness.md, "Levers")
  learning_rate: lin_3e-4
  # Deviation: the adversary at the paper's actor rate, a tenth of the user's (the user's at the critics'
  # rate as in the recipe): the slower player, so that the user is not chasing a moving push (at lin_1e-3
  # the probe's cost drifted from 145 to 277 after its best checkpoint, docs/guide/robustness.md)
  adversary_learning_rate: lin_1e-4
  critic_learning_rate: lin_1e-3
  # eta = 5 on the scaled cost: the paper's eta = 10 (see env_wrapper)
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

