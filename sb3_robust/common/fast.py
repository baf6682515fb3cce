"""Shared fast paths of the two-player algorithms: the same numbers as the straightforward code, less work.

Each helper removes work that stock SB3 does and then throws away, without changing what is computed:

* :func:`default_optimizer_kwargs`: PyTorch's fused Adam, one kernel per step instead of about ten per
  parameter tensor (the same update rule; results agree to float rounding);
* :func:`frozen`: no gradients of the critic's weights during an actor step (stock TD3 computes them, and
  ``critic.optimizer.zero_grad()`` discards them before they are used); the actors' gradients are bitwise
  unchanged;
* :func:`polyak_update_all`: every soft target update in two ``torch._foreach`` calls, bitwise equal to
  SB3's per-tensor ``polyak_update``;
* :func:`predict_players`: ``u = pi(x)`` and ``w = mu(x)`` from one observation conversion and one
  no-grad block, equal to ``policy.predict`` and ``policy.predict_disturbance``.

``docs/guide/performance.md`` measures what they buy; ``tests/test_training_fast_path.py`` checks that they
change no number.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import numpy as np
import torch as th
from torch import nn

__all__ = ["default_optimizer_kwargs", "frozen", "noisy_action", "polyak_update_all", "predict_players"]


def default_optimizer_kwargs(
    optimizer_class: type[th.optim.Optimizer], optimizer_kwargs: dict[str, Any] | None
) -> dict[str, Any]:
    """The optimizer's keyword arguments, with ``fused=True`` for Adam and AdamW unless the caller chose.

    The fused kernel applies the same Adam update in one pass over each tensor; its results agree with
    the for-loop implementation to float rounding. Pass ``fused=False`` (or ``foreach``) to opt out.
    """
    kwargs = dict(optimizer_kwargs or {})
    if optimizer_class in (th.optim.Adam, th.optim.AdamW) and not {"fused", "foreach"} & kwargs.keys():
        kwargs["fused"] = True
    return kwargs


@contextmanager
def frozen(module: nn.Module) -> Iterator[None]:
    """Turn off ``requires_grad`` of the module's parameters inside the block (restored on exit).

    Gradients still flow *through* the module to its inputs (the actions), so an actor loss built on the
    critic inside the block gives the actor the same gradients, without the critic's weight gradients.
    """
    params = [p for p in module.parameters() if p.requires_grad]
    for param in params:
        param.requires_grad_(False)
    try:
        yield
    finally:
        for param in params:
            param.requires_grad_(True)


def polyak_update_all(pairs: Iterable[tuple[Iterable[th.Tensor], Iterable[th.Tensor]]], tau: float) -> None:
    """``target <- (1 - tau) target + tau param`` for every ``(params, target_params)`` pair, at once.

    The same two operations per tensor as SB3's ``polyak_update`` (``mul_`` then ``add`` with
    ``alpha=tau``), so the targets are bitwise the same, in two calls instead of two per tensor.
    """
    sources: list[th.Tensor] = []
    targets: list[th.Tensor] = []
    for params, target_params in pairs:
        params, target_params = list(params), list(target_params)
        if len(params) != len(target_params):
            raise ValueError(f"{len(params)} parameters but {len(target_params)} target parameters")
        sources += params
        targets += target_params
    if not targets:
        return
    with th.no_grad():
        th._foreach_mul_(targets, 1 - tau)
        th._foreach_add_(targets, sources, alpha=tau)


def predict_players(
    policy: Any, observation: np.ndarray, actors: Sequence[str] = ("actor", "adversary")
) -> tuple[np.ndarray, ...]:
    """Both players' deterministic actions in their spaces' units, as ``predict`` would return them.

    One ``obs_to_tensor`` and one ``no_grad`` block for both actors instead of two ``predict`` calls; the
    same forward passes and the same rescaling (``unscale_action`` of each actor's space), so the same
    numbers. ``observation`` is a batch of shape ``(n_envs, *obs_shape)``.

    :param policy: an :class:`~sb3_robust.common.policies.AdversarialTD3Policy` (or subclass).
    :param observation: the vectorized observation.
    :param actors: names of the policy's actor modules to evaluate.
    :return: one array of shape ``(n_envs, *space.shape)`` per actor.
    """
    policy.set_training_mode(False)  # as BasePolicy.predict does
    obs, _ = policy.obs_to_tensor(observation)
    with th.no_grad():
        outputs = [getattr(policy, name)(obs) for name in actors]
    results = []
    for name, output in zip(actors, outputs, strict=True):
        actor = getattr(policy, name)
        action = output.cpu().numpy().reshape((-1, *actor.action_space.shape))
        results.append(actor.unscale_action(action))  # TD3 actors squash with tanh
    return tuple(results)


def noisy_action(
    policy: Any, unscaled_action: np.ndarray, noise: Any | None
) -> tuple[np.ndarray, np.ndarray]:
    """SB3's exploration step for a Box action, as in ``OffPolicyAlgorithm._sample_action``.

    :param policy: the policy whose ``scale_action`` / ``unscale_action`` define the box.
    :param unscaled_action: the deterministic action in the env's units.
    :param noise: an ``ActionNoise`` added in normalized units, or ``None``.
    :return: the action for ``env.step`` and the normalized action for the replay buffer.
    """
    scaled_action = policy.scale_action(unscaled_action)
    if noise is not None:
        scaled_action = np.clip(scaled_action + noise(), -1, 1)
    return policy.unscale_action(scaled_action), scaled_action
