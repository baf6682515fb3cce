r"""Player bookkeeping every two-player off-policy algorithm shares, whatever the adversary acts on.

:class:`TwoPlayerMixin` knows that there is a user actor ``policy.actor``, an adversary actor
``policy.adversary`` and a critic ``policy.critic``, each with its own optimizer, but nothing about *where*
the adversary acts. It provides:

* three learning rates: ``learning_rate`` (user), ``adversary_learning_rate`` and ``critic_learning_rate``,
  each a float or a schedule, validated by :meth:`_init_players` and applied by
  :meth:`_update_learning_rates` (logged as ``train/...``);
* the ``adversary`` / ``adversary_target`` aliases and their save/load (the adversary's optimizer included);
* the adversary's exploration noise: vectorized over the envs on ``learn`` and reset per finished episode,
  like SB3's ``action_noise``.

:class:`~sb3_robust.common.off_policy.AdversarialOffPolicyMixin` builds on it for an adversary that acts
through the disturbance channel (RDDPG, RDPG, RARL); the action-robust PR-MDP and NR-MDP build on it for an
adversary that acts on the user's own action channel, which any Box env has.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.noise import ActionNoise, VectorizedActionNoise
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.common.utils import FloatSchedule, update_learning_rate

__all__ = [
    "TwoPlayerMixin",
    "check_count",
    "check_int",
    "check_learning_rate",
    "check_train_freq",
    "check_training_sizes",
]


def check_learning_rate(value: float | Schedule, name: str) -> float | Schedule:
    """Accept a positive finite float or a callable schedule; raise ``ValueError`` otherwise."""
    if callable(value):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise ValueError(f"{name} must be a float or a schedule (callable of progress), got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name}={value}: learning rates must be finite and > 0")
    return float(value)


def check_train_freq(value: Any) -> None:
    """``train_freq``: a positive integer, or ``(n, "step" | "episode")`` with ``n >= 1``."""
    if isinstance(value, (tuple, list)) and len(value) == 2 and value[1] in ("step", "episode"):
        check_int(value[0], "train_freq[0]", 1)
    elif not isinstance(value, (tuple, list)):
        check_int(value, "train_freq", 1)
    else:
        raise ValueError(f"train_freq={value!r} must be an integer >= 1 or (n, 'step' | 'episode')")


def check_training_sizes(batch_size: Any, buffer_size: Any, learning_starts: Any, train_freq: Any) -> None:
    """Reject sizes with which an off-policy algorithm would never train (or train on NaN losses)."""
    check_int(batch_size, "batch_size", 1)
    check_int(buffer_size, "buffer_size", 1)
    check_int(learning_starts, "learning_starts", 0)
    check_train_freq(train_freq)


def check_count(value: Any, name: str, minimum: int = 0) -> int:
    """A whole number ``>= minimum``, such as env steps (``1e5`` from a yml counts; a bool does not)."""
    numeric = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    if not numeric or not math.isfinite(value) or int(value) != value or value < minimum:
        raise ValueError(f"{name} must be a whole number >= {minimum}, got {value!r}")
    return int(value)


def check_int(value: Any, name: str, minimum: int) -> int:
    """Accept an integer ``>= minimum`` (not a bool); raise ``ValueError`` naming the argument otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name}={value!r} must be an integer >= {minimum}")
    return int(value)


class TwoPlayerMixin:
    """User, adversary and critic bookkeeping for an SB3 off-policy algorithm (see the module docstring).

    Goes before the SB3 algorithm in the bases. The host's ``__init__`` calls :meth:`_init_players`
    between SB3's ``__init__`` (with ``_init_setup_model=False``) and ``_setup_model``.
    """

    adversary_noise: ActionNoise | None
    #: Use the shared fast paths of :mod:`sb3_robust.common.fast` (the same numbers, less work). Set
    #: ``model.fast = False`` for the straightforward reference code (see ``docs/guide/performance.md``).
    fast: bool = True

    def _init_players(
        self,
        adversary_noise: ActionNoise | float | None,
        adversary_learning_rate: float | Schedule,
        critic_learning_rate: float | Schedule,
    ) -> None:
        """Validate the three learning rates and keep the adversary's noise argument (made in setup)."""
        self.adversary_learning_rate = check_learning_rate(adversary_learning_rate, "adversary_learning_rate")
        self.critic_learning_rate = check_learning_rate(critic_learning_rate, "critic_learning_rate")
        check_learning_rate(self.learning_rate, "learning_rate")  # type: ignore[attr-defined]
        check_training_sizes(
            self.batch_size,  # type: ignore[attr-defined]
            self.buffer_size,  # type: ignore[attr-defined]
            self.learning_starts,  # type: ignore[attr-defined]
            self.train_freq,  # type: ignore[attr-defined]
        )
        self.adversary_noise = adversary_noise  # type: ignore[assignment]  # made an ActionNoise in setup

    def _setup_lr_schedule(self) -> None:
        super()._setup_lr_schedule()  # type: ignore[misc]
        self.adversary_lr_schedule = FloatSchedule(self.adversary_learning_rate)
        self.critic_lr_schedule = FloatSchedule(self.critic_learning_rate)

    def _create_aliases(self) -> None:
        super()._create_aliases()  # type: ignore[misc]
        self.adversary = self.policy.adversary  # type: ignore[attr-defined]
        self.adversary_target = self.policy.adversary_target  # type: ignore[attr-defined]

    def _update_learning_rates(self, log: bool = True) -> None:
        """Set each player's and the critic's learning rate from its schedule (logged as train/...)."""
        progress = self._current_progress_remaining  # type: ignore[attr-defined]
        for key, optimizer, schedule in (
            ("learning_rate", self.actor.optimizer, self.lr_schedule),  # type: ignore[attr-defined]
            ("adversary_learning_rate", self.adversary.optimizer, self.adversary_lr_schedule),
            ("critic_learning_rate", self.critic.optimizer, self.critic_lr_schedule),  # type: ignore[attr-defined]
        ):
            rate = schedule(progress)
            update_learning_rate(optimizer, rate)
            if log:
                self.logger.record(f"train/{key}", rate)  # type: ignore[attr-defined]

    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        result = super()._setup_learn(*args, **kwargs)  # type: ignore[misc]
        if (
            self.adversary_noise is not None
            and self.env.num_envs > 1  # type: ignore[attr-defined]
            and not isinstance(self.adversary_noise, VectorizedActionNoise)
        ):
            self.adversary_noise = VectorizedActionNoise(self.adversary_noise, self.env.num_envs)  # type: ignore[attr-defined]
        return result

    def _store_transition(
        self,
        replay_buffer: Any,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        self._check_losses()
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)  # type: ignore[misc]
        if self.adversary_noise is not None:
            for i, done in enumerate(dones):
                if done:
                    vectorized = isinstance(self.adversary_noise, VectorizedActionNoise)
                    self.adversary_noise.reset(**({"indices": [i]} if vectorized else {}))

    @classmethod
    def load(cls, path: Any, *args: Any, **kwargs: Any) -> Any:
        """SB3's ``load``, after checking that the zip holds this algorithm's model (else it names it)."""
        from sb3_robust.common.saved_zip import check_zip_algorithm

        if isinstance(path, (str, Path)):
            check_zip_algorithm(path, cls.__name__)
        return super().load(path, *args, **kwargs)  # type: ignore[misc]

    _LOSSES = ("train/critic_loss", "train/actor_loss", "train/adversary_loss")

    def _check_losses(self) -> None:
        """Stop learning with an error naming the loss when the last ``train()`` logged a NaN or inf one
        (a model that never trained must not be saved as if it had)."""
        logger = getattr(self, "_logger", None)  # set by learn()
        recorded = logger.name_to_value if logger is not None else {}
        for key in self._LOSSES:
            value = recorded.get(key)
            if value is not None and not math.isfinite(value):
                raise ValueError(
                    f"{key} is {value} after {self.num_timesteps} steps: training diverged, so it stops "  # type: ignore[attr-defined]
                    "here and no final model is saved; lower the learning rates or check the rewards"
                )

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "adversary", "adversary_target"]  # type: ignore[misc]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, torch_vars = super()._get_torch_save_params()  # type: ignore[misc]
        return [*state_dicts, "adversary.optimizer"], torch_vars
