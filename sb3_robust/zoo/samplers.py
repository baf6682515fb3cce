"""Optuna search spaces for the robust algorithms, and the converters that reload a trial (``--trial-id``).

Every algorithm is tuned over the same shared space (critic learning rate, batch size, network width, the
user's exploration noise), so that a comparison between tuned algorithms stays fair; each adds only what
is its own (eta, the adversary's noise and learning rate...). The paper's values (table "Algorithm
parameters") lie inside every range.

A sampler stores *raw* parameters on the trial (``batch_size_pow``, ``net_width``...) and returns
constructor keywords; its converter maps the same raw parameters to the hyperparameters of the yml files,
which is what rl-zoo3 merges when ``--trial-id`` reloads a trial. The sampler is built on its converter,
so the two cannot drift apart.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
import optuna
from stable_baselines3.common.noise import NormalActionNoise

__all__ = [
    "BATCH_SIZE_POW_RANGE",
    "ETA_RANGE",
    "LEARNING_RATE_RANGE",
    "NET_WIDTHS",
    "NOISE_STD_RANGE",
    "convert_armdp_params",
    "convert_rarl_params",
    "convert_rddpg_params",
    "convert_rdpg_params",
    "convert_td3_params",
    "sample_armdp_params",
    "sample_rarl_params",
    "sample_rddpg_params",
    "sample_rdpg_params",
    "sample_td3_params",
]

# Learning rates, log-uniform: two decades around the paper's 1e-4 (actors) and 1e-3 (critic).
LEARNING_RATE_RANGE = (1e-5, 3e-3)
# Batch sizes 2**6 = 64 to 2**9 = 512 around the paper's 256.
BATCH_SIZE_POW_RANGE = (6, 9)
# Hidden width of the two-layer MLPs (actor, adversary and critics alike).
NET_WIDTHS = (64, 128, 256, 400)
# Exploration standard deviation in normalized action units ([-1, 1], as SB3's action_noise); paper: 0.2.
NOISE_STD_RANGE = (0.05, 0.5)
# eta enters the game cost as eta^2 ||w||^2, so its effect is multiplicative: sample it log-uniformly.
# One decade either side of the paper's 10. At eta = 1 the penalty of a force at the 0.1 N bound of
# QuadTrack's adversary, eta^2 w^2 = 0.01 per component, is negligible next to c_user: the adversary
# saturates its bound, the game is the box-bounded worst case, and a smaller eta changes nothing more.
# At eta = 100 the penalty (100 per component at the bound, as much as a large tracking error) dominates:
# the adversary's best force shrinks like 1/eta^2 and RDDPG becomes TD3 on the nominal env.
# LinearGame-v0's attenuation level (1.443, below which no saddle point exists) lies inside the range,
# so the tuner also sees the degenerate side.
ETA_RANGE = (1.0, 100.0)
# Probability (PR-MDP) or weight (NR-MDP) of the adversary's action; the paper fixes 0.1.
ALPHA_RANGE = (0.01, 0.3)


def _require(params: dict[str, Any], keys: Iterable[str], what: str) -> None:
    missing = [key for key in keys if key not in params]
    if missing:
        raise ValueError(
            f"the trial's parameters {sorted(params)} lack {missing} needed by the {what} converter: "
            "was the trial sampled for another algorithm? Pass the --study-name of a study of this algorithm"
        )


def _suggest_shared(trial: optuna.Trial) -> None:
    """The space every algorithm shares (Optuna records the values on the trial).

    ``learning_rate`` is the class's own argument: actor and critic for TD3, the user's actor for RDDPG.
    """
    trial.suggest_float("learning_rate", *LEARNING_RATE_RANGE, log=True)
    trial.suggest_int("batch_size_pow", *BATCH_SIZE_POW_RANGE)
    trial.suggest_categorical("net_width", NET_WIDTHS)
    trial.suggest_float("noise_std", *NOISE_STD_RANGE)


def convert_td3_params(params: dict[str, Any]) -> dict[str, Any]:
    """Raw trial parameters of the shared space -> TD3 hyperparameters (the yml's keys)."""
    _require(params, ("learning_rate", "batch_size_pow", "net_width", "noise_std"), "TD3")
    width = int(params["net_width"])
    return {
        "learning_rate": float(params["learning_rate"]),
        "batch_size": 2 ** int(params["batch_size_pow"]),
        "policy_kwargs": {"net_arch": [width, width]},
        # rl-zoo3 turns these two into a NormalActionNoise once it knows the action dimension.
        "noise_type": "normal",
        "noise_std": float(params["noise_std"]),
    }


def _to_constructor(hyperparams: dict[str, Any], n_actions: int) -> dict[str, Any]:
    """Replace the yml-level ``noise_type``/``noise_std`` by the ``action_noise`` object the class takes."""
    kwargs = dict(hyperparams)
    if kwargs.pop("noise_type", None) == "normal":
        sigma = kwargs.pop("noise_std")
        kwargs["action_noise"] = NormalActionNoise(mean=np.zeros(n_actions), sigma=sigma * np.ones(n_actions))
    return kwargs


def _make_sampler(
    suggest_own: Callable[[optuna.Trial], None], convert: Callable[[dict[str, Any]], dict[str, Any]]
) -> Callable[[optuna.Trial, int, int, dict], dict[str, Any]]:
    def sampler(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
        _suggest_shared(trial)
        suggest_own(trial)
        return _to_constructor(convert(trial.params), n_actions)

    sampler.__doc__ = f"Optuna sampler built on :func:`{convert.__name__}` (rl-zoo3's sampler signature)."
    return sampler


def _no_own_parameters(trial: optuna.Trial) -> None:
    """TD3 (with or without domain randomisation) has only the shared space."""


sample_td3_params = _make_sampler(_no_own_parameters, convert_td3_params)


# ---- The two-player algorithms (RDDPG, RDPG, RARL, PR-MDP, NR-MDP) share one interface ----
# ``learning_rate`` is the user actor's alone (the paper's alpha_actor); the critics and the adversary
# have their own rates (alpha_critic, beta_actor). Both noise arguments take a float standard deviation.


def _suggest_two_player(trial: optuna.Trial) -> None:
    trial.suggest_float("critic_learning_rate", *LEARNING_RATE_RANGE, log=True)
    trial.suggest_float("adversary_learning_rate", *LEARNING_RATE_RANGE, log=True)
    trial.suggest_float("adversary_noise_std", *NOISE_STD_RANGE)


_TWO_PLAYER_KEYS = ("critic_learning_rate", "adversary_learning_rate", "adversary_noise_std")


def _convert_two_player(params: dict[str, Any], extra: tuple[str, ...], what: str) -> dict[str, Any]:
    _require(params, _TWO_PLAYER_KEYS + extra, what)
    hyperparams = convert_td3_params(params)
    del hyperparams["noise_type"]
    hyperparams.update(
        action_noise=hyperparams.pop("noise_std"),
        critic_learning_rate=float(params["critic_learning_rate"]),
        adversary_learning_rate=float(params["adversary_learning_rate"]),
        adversary_noise=float(params["adversary_noise_std"]),
    )
    hyperparams.update({key: float(params[key]) for key in extra})
    return hyperparams


def _suggest_game(trial: optuna.Trial) -> None:
    _suggest_two_player(trial)
    trial.suggest_float("eta", *ETA_RANGE, log=True)


def convert_rddpg_params(params: dict[str, Any]) -> dict[str, Any]:
    """Raw trial parameters -> RDDPG (and RDPG) hyperparameters."""
    return _convert_two_player(params, ("eta",), "RDDPG")


sample_rddpg_params = _make_sampler(_suggest_game, convert_rddpg_params)
# RDPG takes the same arguments as RDDPG (it is RDDPG without the twin critics, smoothing and delay).
convert_rdpg_params = convert_rddpg_params
sample_rdpg_params = _make_sampler(_suggest_game, convert_rdpg_params)


def convert_rarl_params(params: dict[str, Any]) -> dict[str, Any]:
    """Raw trial parameters -> RARL hyperparameters (the phase lengths stay those of the yml)."""
    return _convert_two_player(params, (), "RARL")


sample_rarl_params = _make_sampler(_suggest_two_player, convert_rarl_params)


def _suggest_armdp(trial: optuna.Trial) -> None:
    _suggest_two_player(trial)
    trial.suggest_float("alpha", *ALPHA_RANGE, log=True)


def convert_armdp_params(params: dict[str, Any]) -> dict[str, Any]:
    """Raw trial parameters -> PR-MDP / NR-MDP hyperparameters (alpha: replacement probability / weight)."""
    return _convert_two_player(params, ("alpha",), "PR-MDP/NR-MDP")


sample_armdp_params = _make_sampler(_suggest_armdp, convert_armdp_params)


# ---- The exploration space: eta and the two players' exploration scales, the yml's recipe for the rest ----
# ``--search-space exploration`` (sb3_robust.zoo.cli) tunes only what the game adds on top of a recipe that
# flies: every other hyperparameter stays the yml's, since rl-zoo3 updates the yml's with the sampled ones.


def convert_exploration_params(params: dict[str, Any]) -> dict[str, Any]:
    """Raw trial parameters of the exploration space -> the two-player algorithms' hyperparameters."""
    _require(params, ("noise_std", "adversary_noise_std"), "exploration-space")
    hyperparams = {
        "action_noise": float(params["noise_std"]),
        "adversary_noise": float(params["adversary_noise_std"]),
    }
    if "eta" in params:
        hyperparams["eta"] = float(params["eta"])
    return hyperparams


def sample_game_exploration(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict
) -> dict[str, Any]:
    """RDDPG and RDPG: eta (log-uniform) and both exploration standard deviations."""
    trial.suggest_float("eta", *ETA_RANGE, log=True)
    trial.suggest_float("noise_std", *NOISE_STD_RANGE)
    trial.suggest_float("adversary_noise_std", *NOISE_STD_RANGE)
    return convert_exploration_params(trial.params)


def sample_two_player_exploration(
    trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict
) -> dict[str, Any]:
    """RARL, PR-MDP and NR-MDP: both exploration standard deviations."""
    trial.suggest_float("noise_std", *NOISE_STD_RANGE)
    trial.suggest_float("adversary_noise_std", *NOISE_STD_RANGE)
    return convert_exploration_params(trial.params)
