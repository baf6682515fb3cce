r"""Training callbacks for the two-player algorithms.

:class:`EtaSchedule` anneals the attenuation level :math:`\eta` of the game cost
:math:`c = c_\text{user} - \eta^2\lVert w\rVert^2` from a large value down to the target one, as the
classical :math:`\gamma`-iteration of :math:`H_\infty` synthesis lowers :math:`\gamma` step by step. A
large :math:`\eta` makes every force expensive for the adversary, so early in training it barely pushes
and the user learns to fly; the game then hardens to the target :math:`\eta`. The replay buffer forms the
game cost at sample time with the current :math:`\eta` (:class:`~sb3_robust.common.buffers.GameReplayBuffer`),
so every stored transition is relabelled at once and the critics always learn one consistent game.
"""

from __future__ import annotations

import math

from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["EtaSchedule"]


class EtaSchedule(BaseCallback):
    r"""Lower ``model.eta`` from ``initial`` to the model's own ``eta`` over training steps.

    :math:`\eta(t)` is ``initial`` until ``start`` steps, then moves geometrically (linearly in
    :math:`\log\eta`) to ``final`` over ``length`` steps, and stays there. ``final=None`` takes the
    model's ``eta`` when training starts (the yml's ``eta``), so the schedule ends on the game asked for.

    :param initial: :math:`\eta` at the start (``> 0``).
    :param start: steps at ``initial``.
    :param length: steps from ``initial`` to ``final``.
    :param final: :math:`\eta` at the end; ``None``: the model's ``eta``.
    """

    def __init__(
        self, initial: float = 100.0, start: int = 0, length: int = 100_000, final: float | None = None
    ) -> None:
        super().__init__()
        for name, value in (("initial", initial), ("final", final)):
            if value is not None and not (
                isinstance(value, (int, float)) and math.isfinite(value) and value > 0
            ):
                raise ValueError(f"EtaSchedule: {name} must be a finite eta > 0, got {value!r}")
        for name, value in (("start", start), ("length", length)):
            if isinstance(value, bool) or int(value) != value or value < 0:
                raise ValueError(f"EtaSchedule: {name} must be a number of steps >= 0, got {value!r}")
        self.initial, self.final = float(initial), final
        self.start, self.length = int(start), int(length)

    def value(self, step: int) -> float:
        """:math:`\eta` at env step ``step``."""
        assert self.final is not None
        if step <= self.start:
            return self.initial
        fraction = 1.0 if self.length == 0 else min(1.0, (step - self.start) / self.length)
        return math.exp((1 - fraction) * math.log(self.initial) + fraction * math.log(self.final))

    def _init_callback(self) -> None:
        if not hasattr(self.model, "eta") or not hasattr(self.model, "replay_buffer"):
            raise ValueError(
                f"EtaSchedule needs a two-player algorithm with eta, got {type(self.model).__name__}"
            )
        if self.final is None:
            self.final = float(self.model.eta)
        self._set(self.value(self.num_timesteps))

    def _set(self, eta: float) -> None:
        self.model.eta = eta
        if self.model.replay_buffer is not None:
            self.model.replay_buffer.eta = eta  # the buffer forms the game cost at sample time

    def _on_step(self) -> bool:
        self._set(self.value(self.num_timesteps))
        return True

    def _on_rollout_end(self) -> None:
        self.logger.record("train/eta", self.model.eta)
