"""hyperparams/rddpg.yml, the default, plays the paper's game up to a positive affine map.

The learner's discounted return of an episode, with the yml's FlightReward and the buffer's
eta_r^2 ||w||^2, must equal b / (1 - gamma) - s * (the paper's discounted game cost at eta = eta_r / sqrt(s),
alpha + k / s, and a failure penalty zeta' = b / (s (1 - gamma)) at the failing step), computed here from
the env's own cost terms. The episode is a real one that fails.
"""

import gymnasium as gym
import numpy as np
import yaml

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
from gym_quad_adv.training import FlightReward
from sb3_robust.zoo import hyperparams_dir


def _game_entry(path: str = "rddpg.yml") -> dict:
    with (hyperparams_dir() / path).open() as f:
        return yaml.load(f, Loader=yaml.UnsafeLoader)["QuadTrack-v0"]


def test_the_game_yml_is_the_papers_eta_and_its_stated_penalty():
    entry = _game_entry()
    terms = entry["env_wrapper"][0]["gym_quad_adv.training.FlightReward"]
    s, b, k, gamma = terms["cost_scale"], terms["bonus"], terms["position_weight"], entry["gamma"]
    assert terms["shape"] == "linear"
    assert entry["eta"] / np.sqrt(s) == 10.0  # the paper's eta (its appendix)
    assert np.isclose(b / (s * (1 - gamma)), 800.0)  # the failure penalty the page and the yml state
    assert 10.0 + k / s == 18.0  # alpha of the game played


def test_the_learners_return_is_an_affine_map_of_the_papers_game_cost():
    entry = _game_entry()
    terms = entry["env_wrapper"][0]["gym_quad_adv.training.FlightReward"]
    s, b, k, gamma, eta_r = (terms["cost_scale"], terms["bonus"], terms["position_weight"],
                             entry["gamma"], entry["eta"])  # fmt: skip
    env = FlightReward(gym.make("QuadTrack-v0", max_position_error=1.0), **terms)
    rng = np.random.default_rng(0)
    env.reset(seed=3)
    learner, game, failed_at = 0.0, 0.0, None
    for step in range(480):
        # random motors and a random force through the channel: the drone fails within the 1 m ball
        action = np.concatenate([rng.uniform(-1, 1, 4), rng.uniform(-0.1, 0.1, 3)])
        _, reward, terminated, _, info = env.step(action)
        w = np.asarray(info["disturbance"], dtype=np.float64)  # the force applied, after clipping
        learner += gamma**step * (reward + eta_r**2 * float(w @ w))  # what the game buffer stores
        if terminated:
            failed_at = step
            break
        e_p = np.asarray(info["target_position"]) - np.asarray(info["position"])
        c_user = info["cost_user"] - info["cost_penalty"] + (k / s) * float(e_p @ e_p)
        game += gamma**step * (c_user - (eta_r**2 / s) * float(w @ w))
    assert failed_at is not None and failed_at > 5, "the episode should fly a few steps, then fail"
    zeta = b / (s * (1 - gamma))
    expected = b / (1 - gamma) - s * (game + gamma**failed_at * zeta)
    # on the failing step the learner gets 0 + eta_r^2 |w_T|^2: the page's "failing step's running cost
    # dropped"; the buffer's eta term of that step is the one term outside the identity
    assert np.isclose(learner - gamma**failed_at * eta_r**2 * float(w @ w), expected, rtol=1e-12, atol=1e-9)


# The game and its schedule: what RDPG and RARL share with RDDPG when retrained under the game
_SHARED_GAME_KEYS = (
    "n_timesteps", "n_envs", "vec_env_class", "env_kwargs", "env_wrapper", "callback", "eta",
    "learning_rate", "adversary_learning_rate", "critic_learning_rate", "gamma", "batch_size",
    "learning_starts", "train_freq", "gradient_steps", "action_noise", "adversary_noise", "policy_kwargs",
)  # fmt: skip


def test_rdpg_and_rarl_play_the_default_s_game_on_its_schedule():
    """The fair comparison: an algorithm whose training the game changes is retrained under the same game."""
    game_rddpg = _game_entry()
    for algo in ("rdpg", "rarl"):
        entry = _game_entry(f"{algo}.yml")
        assert {key: entry[key] for key in _SHARED_GAME_KEYS} == {
            key: game_rddpg[key] for key in _SHARED_GAME_KEYS
        }, algo
    # the adversary trained at 1.5 times the tests' 0.1 N, on 450 000 steps, the faster player
    assert game_rddpg["env_kwargs"]["disturbance_bound"] == 0.15
    assert game_rddpg["n_timesteps"] == 450_000
    assert game_rddpg["adversary_learning_rate"] == "lin_1e-3"
