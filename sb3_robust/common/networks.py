"""The two-player policies' networks: SB3's TD3 actor and critic, with a forward pass of less Python.

:class:`FastActor` and :class:`FastContinuousCritic` are SB3's :class:`~stable_baselines3.td3.policies.Actor`
and :class:`~stable_baselines3.common.policies.ContinuousCritic` (subclasses: the same modules, parameters,
``state_dict``, saving and loading), and their forward passes run the same operations on the same tensors,
so they give the same numbers bit for bit (``tests/test_networks.py``). Each ReLU right after a linear
layer runs in place (:func:`~sb3_robust.common.fast.relu_in_place`). What they skip is Python:

* the hidden layers run through :func:`~sb3_robust.common.fast.run_sequential` (one ``F.linear`` or
  activation call per layer, instead of a module call each);
* a flat ``Box`` observation through SB3's ``FlattenExtractor`` is its own feature vector: ``preprocess_obs``
  (``obs.float()``) and ``nn.Flatten`` return a float32 2-D batch unchanged, so they are not called.

A training step at width 256 makes about 80 module calls; these save about 0.5 ms of a 19 ms step on
this project's 2-core machine (``docs/guide/performance.md``). Anything unusual (hooks, another features
extractor, image or dict observations, an observation that requires grad) takes SB3's own code.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel, ContinuousCritic
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.td3.policies import Actor
from torch import nn

from sb3_robust.common.fast import has_hooks, relu_in_place, run_sequential

__all__ = ["FastActor", "FastContinuousCritic"]


def _flat_box(model: BaseModel) -> tuple[bool, nn.Module, nn.Module | None]:
    """Whether ``model``'s observations are a flat ``Box`` read through a plain ``FlattenExtractor``,
    with the extractor and its ``nn.Flatten`` (looked up once: ``nn.Module.__getattr__`` is slow)."""
    cached = model.__dict__.get("_sb3_robust_flat_box")
    extractor = model._modules["features_extractor"]
    if cached is None or cached[1] is not extractor:
        space = model.observation_space
        flat = isinstance(space, spaces.Box) and len(space.shape) == 1 and type(extractor) is FlattenExtractor
        cached = (flat, extractor, extractor._modules.get("flatten") if flat else None)
        model.__dict__["_sb3_robust_flat_box"] = cached
    return cached


def _features(model: BaseModel, obs: th.Tensor) -> th.Tensor | None:
    """``obs`` itself where SB3's ``extract_features`` would return it unchanged, else ``None``."""
    flat, extractor, flatten = _flat_box(model)
    if (
        flat
        and type(obs) is th.Tensor
        and obs.dtype == th.float32
        and obs.dim() == 2
        and not obs.requires_grad
        and not has_hooks(extractor)
        and not has_hooks(flatten)
    ):
        return obs
    return None


class FastActor(Actor):
    """SB3's TD3 ``Actor`` (deterministic, tanh-squashed); the same numbers with less Python per call.

    Built with SB3's arguments; each ReLU right after a linear layer runs in place (:func:`relu_in_place`).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        relu_in_place(self)

    def forward(self, obs: th.Tensor) -> th.Tensor:
        features = _features(self, obs)
        if features is None:
            features = self.extract_features(obs, self.features_extractor)
        return run_sequential(self._modules["mu"], features)


class FastContinuousCritic(ContinuousCritic):
    """SB3's ``ContinuousCritic`` (``n_critics`` heads ``Q_i(x, a)``); the same numbers with less Python.

    Built with SB3's arguments; each ReLU right after a linear layer runs in place (:func:`relu_in_place`).
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        relu_in_place(self)

    def _input(self, obs: th.Tensor, actions: th.Tensor | Sequence[th.Tensor], grad: bool) -> th.Tensor:
        features = _features(self, obs)
        if features is None:
            # SB3: the critic's loss trains a features extractor only if the actor does not share it
            with th.set_grad_enabled(grad):
                features = self.extract_features(obs, self.features_extractor)
        parts = [actions] if isinstance(actions, th.Tensor) else list(actions)
        return th.cat([features, *parts], dim=1)

    def forward(self, obs: th.Tensor, actions: th.Tensor | Sequence[th.Tensor]) -> tuple[th.Tensor, ...]:
        """Every head's ``Q_i(x, a)``; ``actions`` may come in parts (``(u, w)``), joined in one ``cat``."""
        x = self._input(obs, actions, grad=not self.share_features_extractor)
        return tuple(run_sequential(q_net, x) for q_net in self.q_networks)

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor | Sequence[th.Tensor]) -> th.Tensor:
        """The first head's ``Q_1(x, a)``, features without gradient (as SB3's); ``actions`` as in forward."""
        return run_sequential(self.q_networks[0], self._input(obs, actions, grad=False))
