"""Shared fast paths of the two-player algorithms: the same numbers as the straightforward code, less work.

Each helper removes work that stock SB3 does and then throws away, without changing what is computed:

* :func:`default_optimizer_kwargs`: PyTorch's fused Adam, one kernel per step instead of about ten per
  parameter tensor (the same update rule; results agree to float rounding);
* :func:`frozen`: no gradients of the critic's weights during an actor step (stock TD3 computes them, and
  ``critic.optimizer.zero_grad()`` discards them before they are used); the actors' gradients are bitwise
  unchanged;
* :func:`polyak_update_all`: every soft target update in two ``torch._foreach`` calls, bitwise equal to
  SB3's per-tensor ``polyak_update``, on parameter lists gathered once per network
  (:func:`parameters_of`: walking a module tree for its parameters costs as much as the update);
* :func:`adam_step`: a fused Adam's ``step()`` as its one kernel call, without ``torch.optim``'s
  per-call Python, and its step counters advanced by one ``add_`` (the same kernel on the same tensors,
  so bitwise the same update);
* :func:`relu_in_place`: each ReLU that follows a linear layer overwrites that layer's output instead of
  allocating a second activation tensor (the linear layer's backward needs its input, not its output), so
  a forward pass allocates and touches half the memory; ``max(0, z)`` is the same number either way;
* :func:`run_sequential`: an ``nn.Sequential`` of linear layers and activations as one loop of functional
  calls (``F.linear``, ``relu``, ``tanh``), the same operations without a module call per layer;
* :func:`clear_grads`: ``optimizer.zero_grad()`` (``set_to_none``) without its per-call overhead;
* :func:`mean_of`: a logged mean of loss tensors over the gradient steps, no op when there is one step;
* :func:`min_over_heads` and :func:`mse_over_heads`: TD3's clipped double Q and the twin critics' loss in
  one op per head (exactly ``cat`` + ``amin`` and ``sum`` of the losses);
* :func:`predict_players`: ``u = pi(x)`` and ``w = mu(x)`` from one observation conversion and one
  no-grad block, equal to ``policy.predict`` and ``policy.predict_disturbance``.

``docs/guide/performance.md`` measures what they buy; ``tests/test_training_fast_path.py`` and
``tests/test_networks.py`` check that they change no number.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from itertools import pairwise
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from torch import nn
from torch.nn import functional as F
from torch.nn.modules import module as _module
from torch.optim.optimizer import _global_optimizer_post_hooks, _global_optimizer_pre_hooks

__all__ = [
    "adam_step",
    "clear_grads",
    "default_optimizer_kwargs",
    "frozen",
    "has_hooks",
    "mean_of",
    "min_over_heads",
    "mse_over_heads",
    "noisy_action",
    "parameters_of",
    "polyak_update_all",
    "predict_players",
    "relu_in_place",
    "run_sequential",
]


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


def parameters_of(module: nn.Module) -> list[th.Tensor]:
    """``list(module.parameters())``, gathered once per module: a built network's parameters are fixed.

    Loading weights (``load_state_dict``, SB3's ``set_parameters``) copies into the same tensors, so the
    list stays valid; a module that gains parameters after its first call is not supported.
    """
    cached = module.__dict__.get("_sb3_robust_parameters")
    if cached is None:
        cached = module.__dict__["_sb3_robust_parameters"] = list(module.parameters())
    return cached


def _fused_adam_kernel(optimizer: th.optim.Optimizer) -> Any:
    """``torch._fused_adam_`` / ``_fused_adamw_`` if :func:`adam_step` may call it for ``optimizer``."""
    if type(optimizer) not in (th.optim.Adam, th.optim.AdamW):
        return None
    for group in optimizer.param_groups:
        if not group.get("fused") or group.get("capturable") or group.get("differentiable"):
            return None
        if isinstance(group["lr"], th.Tensor) or isinstance(group["betas"][0], th.Tensor):
            return None
        if any(p.device.type != "cpu" or p.dtype != th.float32 or p.is_complex() for p in group["params"]):
            return None
    decoupled = {
        type(optimizer) is th.optim.AdamW or bool(g.get("decoupled_weight_decay"))
        for g in optimizer.param_groups
    }
    if len(decoupled) != 1:  # groups that disagree: step() sorts them out
        return None
    return th._fused_adamw_ if decoupled.pop() else th._fused_adam_


def adam_step(optimizer: th.optim.Optimizer) -> None:
    """``optimizer.step()``; for a fused Adam or AdamW on CPU float32 tensors, its kernel called directly.

    ``torch.optim.Adam.step`` groups the tensors, checks the state and dispatches on the options at every
    call, about 0.15 ms of Python for a small network on CPU, then makes the same two calls as here
    (``_foreach_add_`` on the step counters, then ``torch._fused_adam_``). The state tensors are the
    optimizer's own, so ``state_dict()`` and loading are unchanged. Anything else (another optimizer,
    hooks, CUDA, a tensor learning rate, the first step, which creates the state) takes ``step()``.
    """
    kernel = optimizer.__dict__.get("_sb3_robust_kernel", False)
    if kernel is False:  # the type and the options of a built optimizer do not change
        kernel = optimizer.__dict__["_sb3_robust_kernel"] = _fused_adam_kernel(optimizer)
    if (
        kernel is None
        or optimizer._optimizer_step_pre_hooks  # hooks, AMP's scaling and the global hooks run in step()
        or optimizer._optimizer_step_post_hooks
        or getattr(optimizer, "grad_scale", None) is not None
        or getattr(optimizer, "found_inf", None) is not None
        or _global_optimizer_pre_hooks
        or _global_optimizer_post_hooks
    ):
        optimizer.step()
        return
    state = optimizer.state
    calls = []
    for group in optimizer.param_groups:
        params = [p for p in group["params"] if p.grad is not None]
        if not params:
            continue
        states = [state.get(p) for p in params]
        if not all(states):  # the first step creates the state: let torch do it
            optimizer.step()
            return
        calls.append((group, params, states))
    for index, (group, params, states) in enumerate(calls):
        beta1, beta2 = group["betas"]
        steps = _increment_steps(optimizer, index, states)
        kernel(
            params,
            [p.grad for p in params],
            [s["exp_avg"] for s in states],
            [s["exp_avg_sq"] for s in states],
            [s["max_exp_avg_sq"] for s in states] if group["amsgrad"] else [],
            steps,
            amsgrad=group["amsgrad"],
            lr=group["lr"],
            beta1=beta1,
            beta2=beta2,
            weight_decay=group["weight_decay"],
            eps=group["eps"],
            maximize=group["maximize"],
            grad_scale=None,
            found_inf=None,
        )


def relu_in_place(module: nn.Module) -> int:
    """Make every ``nn.ReLU`` that directly follows an ``nn.Linear`` in an ``nn.Sequential`` in-place.

    SB3's ``create_mlp`` builds ``Linear, ReLU, Linear, ReLU, ...``. Autograd saves a linear layer's
    input and weight, never its output, and ReLU's backward needs only its own result, so the ReLU may
    overwrite the linear layer's output: the same values and gradients, one activation tensor fewer per
    hidden layer. On CPU at width 256 those tensors do not all fit the cache, and every one saved is a
    fresh allocation and a pass over memory not made. Other activations and layouts are left alone.

    :return: the number of ReLU modules made in-place.
    """
    changed = 0
    for sequential in module.modules():
        if not isinstance(sequential, nn.Sequential):
            continue
        for previous, layer in pairwise(sequential):
            if type(layer) is nn.ReLU and type(previous) is nn.Linear and not layer.inplace:
                layer.inplace = True
                changed += 1
    return changed


def _own_hooks(module: nn.Module) -> bool:
    return bool(
        module._forward_hooks
        or module._forward_pre_hooks
        or module._backward_hooks
        or module._backward_pre_hooks
    )


def has_hooks(module: nn.Module) -> bool:
    """Whether calling ``module`` would run a hook: its own forward or backward hooks, or global ones."""
    return _own_hooks(module) or bool(
        _module._global_forward_hooks
        or _module._global_forward_pre_hooks
        or _module._global_backward_hooks
        or _module._global_backward_pre_hooks
    )


_MODULE, _LINEAR, _RELU, _TANH = range(4)
_KINDS = {nn.Linear: _LINEAR, nn.ReLU: _RELU, nn.Tanh: _TANH}


def run_sequential(sequential: nn.Module, x: th.Tensor) -> th.Tensor:
    """``sequential(x)``, the ``nn.Linear``, ``nn.ReLU`` and ``nn.Tanh`` layers called as functions.

    ``nn.Module.__call__`` costs a few microseconds per layer (hook checks, ``forward`` dispatch), and so
    does reading ``layer.weight`` through ``nn.Module.__getattr__``: together as much as a small layer's
    arithmetic. The loop runs each layer's own operation (``F.linear(x, weight, bias)``, ``relu`` or
    ``relu_`` as the layer's ``inplace`` says, ``tanh``) on the same tensors, read from the layer's
    ``_parameters`` at every call, so the result and its gradients are bitwise those of
    ``sequential(x)``. Any other layer, a layer with hooks, or a container that is not exactly
    ``nn.Sequential`` (or has hooks itself) is called as a module.
    """
    if type(sequential) is not nn.Sequential or has_hooks(sequential):
        return sequential(x)
    layers = sequential._modules
    plan = sequential.__dict__.get("_sb3_robust_plan")
    if plan is None or len(plan) != len(layers):  # built once; rebuilt if layers are added or removed
        plan = [(layer, _KINDS.get(type(layer), _MODULE), layer._parameters) for layer in layers.values()]
        sequential.__dict__["_sb3_robust_plan"] = plan
    for layer, kind, parameters in plan:
        if kind == _MODULE or _own_hooks(layer):  # global hooks were ruled out above
            x = layer(x)
        elif kind == _LINEAR:
            x = F.linear(x, parameters["weight"], parameters["bias"])
        elif kind == _RELU:
            x = th.relu_(x) if layer.inplace else th.relu(x)
        else:
            x = th.tanh(x)
    return x


def clear_grads(optimizer: th.optim.Optimizer) -> None:
    """``optimizer.zero_grad(set_to_none=True)``: every parameter's ``grad`` set to ``None``.

    ``Optimizer.zero_grad`` wraps the same loop in profiling and dispatch code, about 25 microseconds a
    call on CPU, several times a training step.
    """
    for group in optimizer.param_groups:
        for param in group["params"]:
            param.grad = None


def mean_of(values: Sequence[th.Tensor]) -> th.Tensor:
    """The mean over the gradient steps of equally shaped tensors (losses kept as tensors).

    A single step (the common ``gradient_steps=1``) returns its tensor as it is: a stack and a mean would
    be two ops for the same numbers.
    """
    if len(values) == 1:
        return values[0]
    return th.stack(list(values)).mean(dim=0)


def min_over_heads(heads: Sequence[th.Tensor], largest: bool = False) -> th.Tensor:
    """``min_i Q_i`` (``max_i`` when ``largest``) of the critic heads' ``(B, 1)`` outputs, pairwise.

    TD3's clipped double Q, exactly ``th.cat(heads, dim=1).amin(dim=1, keepdim=True)``, in one op per
    head instead of a ``cat`` and a reduction.
    """
    pick = th.maximum if largest else th.minimum
    result, *others = heads
    for q in others:
        result = pick(result, q)
    return result


def mse_over_heads(heads: Sequence[th.Tensor], target: th.Tensor) -> th.Tensor:
    """``sum_i mean((Q_i - y)^2)``, the twin critics' loss, without ``sum()``'s first op ``0 + L_1``."""
    first, *others = heads
    loss = F.mse_loss(first, target)
    for q in others:
        loss = loss + F.mse_loss(q, target)
    return loss


def _increment_steps(optimizer: th.optim.Optimizer, index: int, states: list[dict]) -> list[th.Tensor]:
    """Add one to the ``step`` counters of ``states``, as ``torch._foreach_add_(steps, 1)`` would.

    A CPU ``_foreach_add_`` on 0-d tensors loops over them (about 4 microseconds each). The counters are
    made views of one 1-D tensor, once, so a single ``add_`` advances them all; they stay tensors in
    ``optimizer.state`` with their values, so ``step()``, ``state_dict()`` and loading are unchanged
    (a load brings new counters: they are gathered again).
    """
    cache = optimizer.__dict__.setdefault("_sb3_robust_steps", {})
    steps = [state["step"] for state in states]
    cached = cache.get(index)
    stale = cached is None or len(cached[1]) != len(steps)
    if stale or any(a is not b for a, b in zip(cached[1], steps, strict=True)):
        flat = th.stack(steps)  # the current values, in one tensor
        views = list(flat.unbind())
        for state, view in zip(states, views, strict=True):
            state["step"] = view
        cached = cache[index] = (flat, views)
    cached[0].add_(1)
    return cached[1]


@contextmanager
def frozen(module: nn.Module) -> Iterator[None]:
    """Turn off ``requires_grad`` of the module's parameters inside the block (restored on exit).

    Gradients still flow *through* the module to its inputs (the actions), so an actor loss built on the
    critic inside the block gives the actor the same gradients, without the critic's weight gradients.
    """
    params = [p for p in parameters_of(module) if p.requires_grad]
    for param in params:
        param.requires_grad_(False)
    try:
        yield
    finally:
        for param in params:
            param.requires_grad_(True)


_Tensors = nn.Module | Iterable[th.Tensor]


def polyak_update_all(pairs: Iterable[tuple[_Tensors, _Tensors]], tau: float) -> None:
    """``target <- (1 - tau) target + tau param`` for every ``(params, target_params)`` pair, at once.

    The same two operations per tensor as SB3's ``polyak_update`` (``mul_`` then ``add`` with
    ``alpha=tau``), so the targets are bitwise the same, in two calls instead of two per tensor. A pair
    holds two networks (their parameters, via :func:`parameters_of`) or two lists of tensors.
    """
    sources: list[th.Tensor] = []
    targets: list[th.Tensor] = []
    for params, target_params in pairs:
        params = parameters_of(params) if isinstance(params, nn.Module) else list(params)
        target_params = (
            parameters_of(target_params) if isinstance(target_params, nn.Module) else list(target_params)
        )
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
    space = policy.observation_space
    if (
        type(observation) is np.ndarray
        and isinstance(space, spaces.Box)
        and observation.ndim == 2
        and observation.shape[1:] == space.shape
    ):
        # a batch of flat Box observations: obs_to_tensor's copy, checks and device lookup (a walk over
        # the parameters) end in this same as_tensor call; nothing writes to the input in place
        obs = th.as_tensor(observation, device=parameters_of(policy)[0].device)
    else:
        obs, _ = policy.obs_to_tensor(observation)
    networks = [policy._modules[name] for name in actors]  # not getattr: nn.Module.__getattr__ is slow
    with th.no_grad():
        outputs = [actor(obs) for actor in networks]
    results = []
    for actor, output in zip(networks, outputs, strict=True):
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
