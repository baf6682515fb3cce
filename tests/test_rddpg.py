"""RDDPG / RDPG: run, save/load, predict, determinism, modes, the game cost and bad arguments."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import Logger, configure
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import gym_quad_adv  # noqa: F401  (registers LinearGame-v0)
from gym_quad_adv.linear_game import LinearGameEnv
from sb3_robust import RDDPG, RDPG
from sb3_robust.common.buffers import GameReplayBuffer

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too

SMALL = dict(
    learning_starts=20,
    batch_size=16,
    buffer_size=2_000,
    eta=1.5,
    policy_kwargs=dict(net_arch=[8, 8]),
)


def make_env(bound: float = 1.0) -> gym.Env:
    return gym.make("LinearGame-v0", max_episode_steps=20, disturbance_bound=bound)


class RecordingLogger(Logger):
    """An SB3 logger that keeps every recorded key."""

    def __init__(self) -> None:
        super().__init__(folder=None, output_formats=[])
        self.seen: dict[str, float] = {}

    def record(self, key, value, exclude=None) -> None:
        self.seen[key] = value
        super().record(key, value, exclude)


@pytest.mark.parametrize("algo", [RDDPG, RDPG])
def test_run_logs_the_game(algo: type[RDDPG]) -> None:
    model = algo("MlpPolicy", make_env(), seed=0, **SMALL)
    logger = RecordingLogger()
    model.set_logger(logger)
    model.learn(120, log_interval=1, progress_bar=True)
    for key in (
        "train/critic_loss",
        "train/actor_loss",
        "train/adversary_loss",
        "train/learning_rate",
        "train/adversary_learning_rate",
        "train/critic_learning_rate",
        "rollout/mean_abs_w",
        "rollout/game_cost",
    ):
        assert key in logger.seen, key
    assert logger.seen["train/learning_rate"] == 1e-4 and logger.seen["train/critic_learning_rate"] == 1e-3
    assert 0 < logger.seen["rollout/mean_abs_w"] <= 1.0  # within the disturbance bound


def test_rollout_game_statistics_equal_the_hand_computed_sums() -> None:
    venv = make_vec_env(lambda: make_env(bound=0.5), n_envs=2)
    model = RDDPG("MlpPolicy", venv, seed=0, **{**SMALL, "eta": 2.0})
    model._last_obs = model._last_original_obs = venv.reset()
    model._reset_game_stats()
    # env 0 reports the force it applied; env 1 does not, so the requested one counts
    buffer_action = np.array([[0.1, 0.9], [-0.3, -0.4]], dtype=np.float32)  # normalized [u, w]
    infos = [{"disturbance": np.array([0.3])}, {}]
    reward = np.array([-1.5, -0.25], dtype=np.float32)
    model._store_transition(model.replay_buffer, buffer_action, venv.reset(), reward, np.zeros(2), infos)
    w = np.array([0.3, -0.4 * 0.5])  # the requested -0.4 of the +-0.5 box
    user_cost = -reward.astype(np.float64)
    abs_w, game_cost, user_sum, count = model._game_stats
    assert abs_w == pytest.approx(np.abs(w).sum()) and count == 2
    assert user_sum == pytest.approx(user_cost.sum())
    assert game_cost == pytest.approx(np.sum(user_cost - 4.0 * w**2))
    venv.close()


def test_rollout_user_cost_is_the_envs_c_user_not_the_shaped_reward() -> None:
    """Under FlightReward the training reward is shaped; rollout/user_cost is still info's c_user."""
    from stable_baselines3.common.callbacks import BaseCallback

    from gym_quad_adv.training import FlightReward

    class RecordSteps(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.costs: list[float] = []
            self.rewards: list[float] = []

        def _on_step(self) -> bool:
            self.costs += [info["cost_user"] for info in self.locals["infos"]]
            self.rewards += [float(r) for r in self.locals["rewards"]]
            return True

    env = FlightReward(gym.make("QuadTrack-v0", trajectory="hover"), bonus=0.5, cost_scale=2.0)
    model = RDDPG("MlpPolicy", env, seed=0, **{**SMALL, "learning_starts": 1_000})  # no update: cheap
    steps, logger = RecordSteps(), RecordingLogger()
    model.set_logger(logger)
    model.learn(40, callback=steps, log_interval=None)  # no dump during learn: all 40 steps count
    model.dump_logs()
    assert len(steps.costs) == 40
    assert logger.seen["rollout/user_cost"] == pytest.approx(np.mean(steps.costs), rel=1e-12)
    assert not np.isclose(np.mean(steps.costs), -np.mean(steps.rewards))  # the shaped reward differs


def test_rdpg_is_the_single_critic_undelayed_form() -> None:
    rdpg, rddpg = RDPG("MlpPolicy", make_env(), **SMALL), RDDPG("MlpPolicy", make_env(), **SMALL)
    assert len(rdpg.critic.q_networks) == 1 and len(rddpg.critic.q_networks) == 2
    assert rdpg.policy_delay == 1 and rdpg.target_policy_noise == 0 and rdpg.adversary_target_noise == 0
    assert (
        rddpg.policy_delay == 2 and rddpg.target_policy_noise == 0.2 and rddpg.adversary_target_noise == 0.2
    )
    # The paper's defaults
    paper = RDDPG("MlpPolicy", make_env())
    assert (paper.learning_rate, paper.adversary_learning_rate, paper.critic_learning_rate) == (
        1e-4,
        1e-4,
        1e-3,
    )
    assert (paper.batch_size, paper.gamma, paper.eta) == (256, 0.99, 10.0)
    assert np.allclose(rddpg.action_noise._sigma, 0.2) and np.allclose(rddpg.adversary_noise._sigma, 0.2)


def test_networks_and_bounds() -> None:
    model = RDDPG("MlpPolicy", make_env(bound=0.3), **SMALL)
    obs = np.linspace(-50, 50, 11, dtype=np.float32).reshape(-1, 1)
    w = model.predict_disturbance(obs)
    assert w.shape == (11, 1) and np.all(np.abs(w) <= 0.3 + 1e-6)  # tanh-bounded, rescaled to the box
    critic_in = model.critic.q_networks[0][0].in_features
    assert critic_in == 1 + 1 + 1  # Q(x, u, w)
    assert model.adversary is not model.adversary_target
    assert model.adversary.action_space == model.disturbance_space


def test_predict_returns_u_only_and_deploys_on_a_plain_env() -> None:
    model = RDDPG("MlpPolicy", make_env(), **SMALL)
    single, _ = model.predict(np.array([0.3], dtype=np.float32))
    batch, _ = model.predict(np.zeros((5, 1), dtype=np.float32))
    assert single.shape == (1,) and batch.shape == (5, 1)
    assert model.predict_disturbance(np.array([0.3], dtype=np.float32)).shape == (1,)
    plain = LinearGameEnv()  # no channel: u alone
    obs, _ = plain.reset(seed=0)
    for _ in range(3):
        obs, *_ = plain.step(model.predict(obs, deterministic=True)[0])


def all_state(model: RDDPG) -> dict[str, th.Tensor]:
    state = {f"policy.{k}": v.clone() for k, v in model.policy.state_dict().items()}
    for name in ("actor", "adversary", "critic"):
        for i, group in enumerate(getattr(model, name).optimizer.state_dict()["state"].values()):
            for key, value in group.items():
                state[f"{name}.optimizer.{i}.{key}"] = th.as_tensor(value).clone()
    return state


def test_save_load_round_trip(tmp_path) -> None:
    model = RDDPG("MlpPolicy", make_env(bound=0.5), seed=1, **SMALL)
    model.learn(80)
    path = tmp_path / "rddpg.zip"
    model.save(path)
    loaded = RDDPG.load(path, env=None)
    before, after = all_state(model), all_state(loaded)
    assert before.keys() == after.keys()
    assert any(k.startswith("policy.adversary_target.") for k in before)
    assert any(k.startswith("adversary.optimizer.") for k in before)
    for key in before:
        assert th.equal(before[key], after[key]), key
    assert loaded.disturbance_space == model.disturbance_space and loaded.eta == model.eta
    obs = np.array([[0.4], [-0.2]], dtype=np.float32)
    assert np.array_equal(loaded.predict_disturbance(obs), model.predict_disturbance(obs))
    # Continue training with an env, and refuse an env whose disturbance box differs
    RDDPG.load(path, env=make_env(bound=0.5)).learn(30)
    with pytest.raises(ValueError, match="disturbance_space"):
        RDDPG.load(path, env=make_env(bound=0.7))
    # get_parameters / set_parameters round trip onto a fresh model
    fresh = RDDPG("MlpPolicy", make_env(bound=0.5), seed=2, **SMALL)
    fresh.set_parameters(model.get_parameters())
    assert all(th.equal(all_state(fresh)[k], v) for k, v in before.items())


def test_replay_buffer_round_trip(tmp_path) -> None:
    model = RDDPG("MlpPolicy", make_env(), **SMALL)
    model.learn(50)
    model.save_replay_buffer(tmp_path / "buffer.pkl")
    other = RDDPG("MlpPolicy", make_env(), **{**SMALL, "eta": 3.0})
    other.load_replay_buffer(tmp_path / "buffer.pkl")
    assert isinstance(other.replay_buffer, GameReplayBuffer)
    assert np.array_equal(other.replay_buffer.actions, model.replay_buffer.actions)  # [u, w]
    assert other.replay_buffer.eta == 3.0  # the model owns eta


def test_same_seed_same_parameters() -> None:
    def trained(seed: int) -> dict[str, th.Tensor]:
        model = RDDPG("MlpPolicy", make_env(), seed=seed, **SMALL)
        model.learn(100)
        return all_state(model)

    first, second, other = trained(3), trained(3), trained(4)
    assert all(th.equal(first[k], second[k]) for k in first)
    assert not all(th.equal(first[k], other[k]) for k in first)


def test_train_and_eval_mode() -> None:
    model = RDDPG("MlpPolicy", make_env(), **SMALL)
    model.policy.set_training_mode(True)
    assert model.actor.training and model.adversary.training and model.critic.training
    model.policy.set_training_mode(False)
    assert not (model.actor.training or model.adversary.training or model.critic.training)
    assert not (
        model.actor_target.training or model.adversary_target.training or model.critic_target.training
    )


def test_the_buffer_stores_each_envs_applied_w_and_the_request_where_none_is_reported() -> None:
    box = spaces.Box(-2.0, 2.0, shape=(2,), dtype=np.float32)
    buffer = GameReplayBuffer(
        10, spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (1,)), disturbance_space=box, eta=1.0, n_envs=3
    )
    requested = np.array([[0.1, 0.9, 0.9], [0.2, -0.5, 0.25], [0.3, 0.9, 0.9]])
    infos = [{"disturbance": np.array([0.5, -1.0])}, {}, {"disturbance": [2.0, 0.0]}]
    buffer.add(np.zeros((3, 1)), np.zeros((3, 1)), requested, np.zeros(3), np.zeros(3), infos)
    np.testing.assert_allclose(buffer.actions[0, :, 0], [0.1, 0.2, 0.3], rtol=1e-6)  # u untouched
    np.testing.assert_allclose(buffer.actions[0, :, 1:], [[0.25, -0.5], [-0.5, 0.25], [1.0, 0.0]])


def test_game_cost_in_physical_units_under_vecnormalize() -> None:
    """c = -clip((r + eta^2 ||w||^2) / sqrt(var + eps)): both terms scaled by the same factor."""
    box = spaces.Box(-2.0, 2.0, shape=(2,), dtype=np.float32)
    buffer = GameReplayBuffer(
        10, spaces.Box(-1, 1, (1,)), spaces.Box(-1, 1, (1,)), disturbance_space=box, eta=1.5, device="cpu"
    )
    w = np.array([[0.5, -1.0]])
    reward = np.array([-3.0])
    # The applied w comes from info["disturbance"]; the requested (normalized) one here is different
    buffer.add(
        np.zeros((1, 1)),
        np.zeros((1, 1)),
        np.array([[0.1, 0.9, 0.9]]),
        reward,
        np.zeros(1),
        [{"disturbance": w[0]}],
    )
    assert np.allclose(buffer.actions[0, 0, 1:], w[0] / 2.0)
    physical = -buffer.sample(4).rewards.numpy()  # the game cost c
    assert np.allclose(physical, 3.0 - 1.5**2 * 1.25)
    venv = VecNormalize(DummyVecEnv([make_env]), norm_obs=False, norm_reward=True, clip_reward=100.0)
    venv.ret_rms.var = np.array(4.0)
    scaled = -buffer.sample(4, env=venv).rewards.numpy()
    assert np.allclose(scaled, (3.0 - 1.5**2 * 1.25) / np.sqrt(4.0 + venv.epsilon), rtol=1e-5)


def test_subproc_and_vecnormalize_with_two_envs() -> None:
    venv = make_vec_env(
        "gym_quad_adv:LinearGame-v0",
        n_envs=2,
        vec_env_cls=SubprocVecEnv,
        env_kwargs=dict(max_episode_steps=20),
    )
    venv = VecNormalize(venv)
    try:
        model = RDDPG("MlpPolicy", venv, seed=0, **SMALL)
        logger = RecordingLogger()
        model.set_logger(logger)
        model.learn(120, log_interval=1)
        assert model.num_timesteps >= 120 and model.replay_buffer.n_envs == 2
        stored_w = model.replay_buffer.actions[: model.replay_buffer.pos, :, 1]
        assert np.all(np.abs(stored_w) <= 1) and np.std(stored_w) > 0
        assert np.isfinite(logger.seen["train/critic_loss"])
    finally:
        venv.close()


class DiscreteChannel(gym.Wrapper):
    disturbance_space = spaces.Discrete(3)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(eta=0.0), "eta"),
        (dict(eta=-1.0), "eta"),
        (dict(action_noise=-0.1), "action_noise"),
        (dict(adversary_noise=-0.1), "adversary_noise"),
        (dict(adversary_noise=NormalActionNoise(np.zeros(1), -np.ones(1))), "adversary_noise"),
        (dict(target_policy_noise=-0.1), "target_policy_noise"),
        (dict(adversary_target_noise_clip=-1.0), "adversary_target_noise_clip"),
        (dict(target_aggregation="mean"), "target_aggregation"),
        (dict(adversary_learning_rate=0.0), "adversary_learning_rate"),
        (dict(critic_learning_rate=-1e-3), "critic_learning_rate"),
    ],
)
def test_bad_arguments(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        model = RDDPG("MlpPolicy", make_env(), **kwargs)
        model.learn(1)


def test_env_without_the_channel_names_the_contract() -> None:
    with pytest.raises(ValueError, match="disturbance channel"):
        RDDPG("MlpPolicy", gym.make("Pendulum-v1"))
    with pytest.raises(ValueError, match=r"not a gymnasium\.spaces\.Box"):
        RDDPG("MlpPolicy", DiscreteChannel(gym.make("Pendulum-v1")))


def test_logger_configures_tensorboard_keys(tmp_path) -> None:
    model = RDDPG("MlpPolicy", make_env(), **SMALL)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    model.learn(60, log_interval=1)
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"train/critic_loss", "train/adversary_loss", "rollout/mean_abs_w", "rollout/game_cost"} <= set(
        header
    )
