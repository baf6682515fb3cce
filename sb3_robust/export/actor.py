"""The deterministic actor of a saved model, as one self-contained torch module.

:class:`DeployedActor` is what both exporters write: the observation statistics the model was trained
with (rl-zoo3's ``VecNormalize``), the actor's own ``Linear`` layers and activations (SB3's TD3 ``Actor``:
``mu``, ending in ``tanh``), and the rescaling of that ``tanh`` onto the action's box. Its output is what
``model.predict(obs, deterministic=True)`` returns (``predict_disturbance`` for the adversary).
"""

from __future__ import annotations

import copy
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.td3.policies import Actor
from torch import nn

from sb3_robust.common.saved_zip import zip_algorithms

__all__ = [
    "ADVERSARY_ALGORITHMS",
    "EXPORTABLE_ALGORITHMS",
    "SUPPORTED_ACTIVATIONS",
    "DeployedActor",
    "LoadedModel",
    "deployed_actor",
    "load_model",
    "resolve_algorithm",
]

#: the algorithms whose zips the exporter reads: every one has SB3's TD3 ``Actor`` as its user actor
EXPORTABLE_ALGORITHMS = ("td3", "td3_dr", "rarl", "prmdp", "nrmdp", "rddpg", "rdpg")
#: the class whose policy module each one's zip records (``sb3_robust.common.saved_zip``)
_CLASS_OF = {
    "td3": "TD3",
    "td3_dr": "TD3",
    "rarl": "RARL",
    "prmdp": "PRMDP",
    "nrmdp": "NRMDP",
    "rddpg": "RDDPG",
    "rdpg": "RDPG",
}
#: those with an adversary actor (``policy.adversary``), which ``adversary=True`` exports
ADVERSARY_ALGORITHMS = ("rarl", "prmdp", "nrmdp", "rddpg", "rdpg")
#: the hidden activations both exporters implement (the output is always TD3's ``tanh``)
SUPPORTED_ACTIVATIONS: tuple[type[nn.Module], ...] = (nn.ReLU, nn.Tanh, nn.LeakyReLU, nn.ELU)
_SUPPORTED_TEXT = (
    "SB3's MlpPolicy actor of TD3, DDPG and this package's algorithms: a FlattenExtractor on a 1-D Box "
    "observation, then Linear layers with ReLU, Tanh, LeakyReLU or ELU, and TD3's tanh output"
)


@dataclass(frozen=True)
class LoadedModel:
    """A loaded zip: its algorithm, the model, and the ``VecNormalize`` of its rl-zoo3 run (or None)."""

    algo: str
    model: BaseAlgorithm
    vec_normalize: Any = None
    source: str = ""


class DeployedActor(nn.Module):
    """``observation -> action``: normalization (optional), the actor's layers, the box's rescaling.

    :param mu: the actor's ``nn.Sequential`` of ``Linear`` layers and activations, ending in ``Tanh``
        (copied: the model's own network is left untouched).
    :param low: the action box's lower bound (what ``unscale_action`` maps ``tanh = -1`` to).
    :param high: its upper bound.
    :param obs_mean: ``VecNormalize``'s running mean, or None when the model saw raw observations.
    :param obs_var: its running variance.
    :param epsilon: its ``epsilon`` (added to the variance).
    :param clip_obs: its ``clip_obs``.
    """

    def __init__(
        self,
        mu: nn.Sequential,
        low: np.ndarray,
        high: np.ndarray,
        obs_mean: np.ndarray | None = None,
        obs_var: np.ndarray | None = None,
        epsilon: float = 1e-8,
        clip_obs: float = 10.0,
    ) -> None:
        super().__init__()
        self.mu = copy.deepcopy(mu).to("cpu").eval()
        self.normalize = obs_mean is not None
        self.clip_obs = float(clip_obs)
        # float32 buffers: the exported graph and the C file compute in float32, as the actor does
        self.register_buffer("low", th.as_tensor(np.asarray(low, dtype=np.float32)))
        self.register_buffer("high", th.as_tensor(np.asarray(high, dtype=np.float32)))
        if obs_mean is not None:
            std = np.sqrt(np.asarray(obs_var, dtype=np.float64) + float(epsilon))
            self.register_buffer("obs_mean", th.as_tensor(np.asarray(obs_mean, dtype=np.float32)))
            self.register_buffer("obs_std", th.as_tensor(std.astype(np.float32)))
        self.eval()  # a deployed network never trains (and the exporter warns on a module in training mode)

    @property
    def obs_dim(self) -> int:
        return int(self.linear_layers[0].in_features)

    @property
    def action_dim(self) -> int:
        return int(self.linear_layers[-1].out_features)

    @property
    def linear_layers(self) -> list[nn.Linear]:
        return [layer for layer in self.mu if isinstance(layer, nn.Linear)]

    def forward(self, observation: th.Tensor) -> th.Tensor:
        x = observation
        if self.normalize:  # VecNormalize.normalize_obs
            x = th.clamp((x - self.obs_mean) / self.obs_std, -self.clip_obs, self.clip_obs)
        squashed = self.mu(x)
        # BasePolicy.unscale_action, in its order of operations: low + 0.5 (a + 1) (high - low)
        return self.low + 0.5 * (squashed + 1.0) * (self.high - self.low)

    def multiply_adds(self) -> int:
        """Multiply-adds of one forward pass (the Linear layers')."""
        return sum(layer.in_features * layer.out_features for layer in self.linear_layers)

    def parameter_count(self) -> int:
        """The floats the exported files hold: weights, biases, and the normalization and box constants."""
        return sum(int(t.numel()) for t in (*self.parameters(), *self.buffers()))


def resolve_algorithm(path: Path, algo: str | None = None) -> tuple[str, str]:
    """``(name to load with, label)`` of a zip: ``algo`` if given, else its rl-zoo3 folder, else its policy.

    PR-MDP and NR-MDP share their policy class, as RDDPG and RDPG do, so either name loads the same
    networks; the rl-zoo3 folder (``<algo>/<env>_<n>/<env>.zip``) tells them apart, and without one the
    label names both.
    """
    if algo is not None:
        name = algo.lower()
        if name not in EXPORTABLE_ALGORITHMS:
            raise ValueError(
                f"unknown algorithm {algo!r}; the exporter knows {', '.join(EXPORTABLE_ALGORITHMS)}"
            )
        return name, name
    held = zip_algorithms(path)
    if held is None:
        raise ValueError(
            f"{path} holds a model of an algorithm the exporter does not know ({_policy_module(path)}); it "
            f"knows {', '.join(EXPORTABLE_ALGORITHMS)}: give one as algo:{path} if the zip is one of them"
        )
    folder = path.parts[-3].lower() if len(path.parts) >= 3 else ""
    if _CLASS_OF.get(folder) in held:
        return folder, folder
    return held[0].lower(), " or ".join(name.lower() for name in held)


def _policy_module(path: Path) -> str:
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
        return f"policy class {data['policy_class']['__module__']}"
    except (OSError, KeyError, TypeError, ValueError, zipfile.BadZipFile):
        return "not a Stable-Baselines3 model zip"


def load_model(spec: str | Path, env_id: str = "QuadTrack-v0") -> LoadedModel:
    """Load ``[algo:]path.zip`` on the CPU with the benchmark's loader (its space check and statistics).

    The observation statistics come only from the model's own rl-zoo3 run
    (``<run>/<env_id>/vecnormalize.pkl`` beside its ``config.yml``), as for the benchmark.
    """
    import gymnasium as gym

    import gym_quad_adv  # noqa: F401  (registers the environments)
    from sb3_robust.evaluation.policy_specs import NormalizedPolicy, load_policy

    text = str(spec)
    algo, colon, rest = text.partition(":")
    path, given = (Path(rest), algo) if colon and not Path(text).exists() else (Path(text), None)
    if not path.is_file():
        raise FileNotFoundError(f"model zip {path} does not exist")
    name, label = resolve_algorithm(path, given)
    env = gym.make(env_id)
    try:
        [policy] = load_policy(f"{name}:{path}", env)
    finally:
        env.close()
    if isinstance(policy, NormalizedPolicy):
        return LoadedModel(label, policy.model, policy.vec_normalize, str(path))
    return LoadedModel(label, policy, None, str(path))  # type: ignore[arg-type]


def deployed_actor(loaded: LoadedModel, adversary: bool = False) -> DeployedActor:
    """The user actor (or the adversary) of ``loaded`` as a :class:`DeployedActor`, if supported."""
    policy = loaded.model.policy
    if adversary and not hasattr(policy, "adversary"):
        raise ValueError(
            f"{loaded.algo or type(loaded.model).__name__} has no adversary: --adversary exports the "
            f"adversary of {', '.join(ADVERSARY_ALGORITHMS)}"
        )
    actor = policy.adversary if adversary else getattr(policy, "actor", None)
    _check_supported(actor, loaded.model.observation_space)
    assert isinstance(actor, Actor)
    box = actor.action_space  # the adversary's is the channel's disturbance_space, in newtons
    stats = _observation_statistics(loaded.vec_normalize)
    return DeployedActor(actor.mu, box.low, box.high, **stats)


def _check_supported(actor: Any, observation_space: spaces.Space) -> None:
    """Only what both exporters reproduce exactly; anything else is named against the supported form."""
    if not isinstance(actor, Actor):
        found = f"a {type(actor).__name__} actor" if actor is not None else "no deterministic actor"
        raise ValueError(
            f"the exporter does not support this policy ({found}); it supports {_SUPPORTED_TEXT}"
        )
    extractor = actor.features_extractor
    if not isinstance(extractor, FlattenExtractor):
        raise ValueError(
            f"the exporter does not support the {type(extractor).__name__} features extractor; it supports "
            f"{_SUPPORTED_TEXT}"
        )
    if (
        not isinstance(observation_space, spaces.Box)
        or len(observation_space.shape) != 1
        or is_image_space(observation_space)
    ):
        raise ValueError(
            f"the exporter does not support the observation space {observation_space}; it supports "
            f"{_SUPPORTED_TEXT}"
        )
    layers = list(actor.mu)
    # exact types: a subclass (ReLU6 is a Hardtanh) may compute something else
    unsupported = [
        type(layer).__name__ for layer in layers if type(layer) not in (nn.Linear, *SUPPORTED_ACTIVATIONS)
    ]
    if unsupported or not layers or not isinstance(layers[-1], nn.Tanh):
        what = f"layers {sorted(set(unsupported))}" if unsupported else "an actor without TD3's tanh output"
        raise ValueError(f"the exporter does not support {what}; it supports {_SUPPORTED_TEXT}")
    weights = th.cat([p.detach().flatten() for p in actor.mu.parameters()])
    if not bool(th.isfinite(weights).all()):
        raise ValueError(
            "the actor's weights hold NaN or infinite values: the model is broken, export another"
        )


def _observation_statistics(vec_normalize: Any) -> dict[str, Any]:
    """``DeployedActor``'s normalization keywords from a ``VecNormalize`` (none when it has none)."""
    if vec_normalize is None or not getattr(vec_normalize, "norm_obs", False):
        return {}
    rms = vec_normalize.obs_rms
    if isinstance(rms, dict):  # VecNormalize on a Dict observation keeps one per key
        raise ValueError(f"the exporter does not support Dict observations; it supports {_SUPPORTED_TEXT}")
    return {
        "obs_mean": rms.mean,
        "obs_var": rms.var,
        "epsilon": vec_normalize.epsilon,
        "clip_obs": vec_normalize.clip_obs,
    }
