r"""Training callbacks for the two-player algorithms.

:class:`EtaSchedule` anneals the attenuation level :math:`\eta` of the game cost
:math:`c = c_\text{user} - \eta^2\lVert w\rVert^2` from a large value down to the target one, as the
classical :math:`\gamma`-iteration of :math:`H_\infty` synthesis lowers :math:`\gamma` step by step. A
large :math:`\eta` makes every force expensive for the adversary, so early in training it barely pushes
and the user learns to fly; the game then hardens to the target :math:`\eta`. The replay buffer forms the
game cost at sample time with the current :math:`\eta` (:class:`~sb3_robust.common.buffers.GameReplayBuffer`),
so every stored transition is relabelled at once and the critics always learn one consistent game.

:class:`FreezeAdversary` holds the adversary's learning rate at 0 for the first steps of training. A
freshly initialised adversary pushes with forces near zero (about a tenth of the bound for the default
networks), so the user learns to fly first against a nearly idle, slightly noisy opponent, and the
critics learn on the very forces the adversary then plays. (Scaling the applied force down instead would
leave the critics without data at the forces the adversary's own update asks them about.)

:class:`AverageUserIterates` deploys the uniform average of the user's late iterates instead of its last
one (stochastic weight averaging, :class:`torch.optim.swa_utils.AveragedModel`): in a min-max game the
last iterate of gradient play can cycle around the saddle point while the average of the iterates
approaches it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from torch.optim.swa_utils import AveragedModel

from sb3_robust.common.buffers import check_eta
from sb3_robust.common.two_player import check_count

__all__ = ["AverageUserIterates", "EtaSchedule", "FreezeAdversary", "FrozenUntil"]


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
            if value is not None:  # finite, but eta^2 may still overflow: the same error, named here
                check_eta(value, f"EtaSchedule: {name}")
        self.initial, self.final = float(initial), final
        self.start = check_count(start, "EtaSchedule: start")
        self.length = check_count(length, "EtaSchedule: length")

    def value(self, step: int) -> float:
        r""":math:`\eta` at env step ``step``."""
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


class FrozenUntil:
    """A learning-rate schedule that is 0 while the remaining progress exceeds ``threshold``.

    A plain class, so that a model saved with it pickles (a closure over the model would not).
    """

    def __init__(self, schedule: Callable[[float], float], threshold: float) -> None:
        self.schedule, self.threshold = schedule, float(threshold)

    def __call__(self, progress_remaining: float) -> float:
        return 0.0 if progress_remaining > self.threshold else self.schedule(progress_remaining)


class FreezeAdversary(BaseCallback):
    """Keep the adversary's learning rate at 0 until ``until`` env steps, then follow its own schedule.

    The adversary still acts (its initial ``mu(x)`` plus its exploration noise), the critics still learn
    ``Q(x, u, w)`` on those forces, and the user and critics train as usual. Only the adversary's steps
    are held back, so its schedule (``adversary_learning_rate``) applies unchanged from ``until`` on.

    With ``idle_start`` (the default) the adversary's output layer is zeroed when training starts from
    step 0, in the online and the target network, so that ``mu(x) = 0`` exactly: until it learns, the
    forces are its zero-mean exploration noise alone, not a fixed state-dependent push that the user
    would learn to lean against (a freshly initialised network pushes with about a tenth of the bound).

    :param until: env steps with a frozen adversary.
    :param idle_start: start the adversary at ``mu(x) = 0``.
    """

    def __init__(self, until: int = 100_000, idle_start: bool = True) -> None:
        super().__init__()
        self.idle_start = bool(idle_start)
        self.until = check_count(until, "FreezeAdversary: until")

    def _init_callback(self) -> None:
        schedule = getattr(self.model, "adversary_lr_schedule", None)
        if schedule is None:
            raise ValueError(
                "FreezeAdversary needs a two-player algorithm with an adversary, "
                f"got {type(self.model).__name__}"
            )
        if isinstance(schedule, FrozenUntil):
            schedule = schedule.schedule  # a resumed run: wrap the original once
        if self.idle_start and self.num_timesteps == 0:
            for network in (self.model.adversary, self.model.adversary_target):
                last = [m for m in network.modules() if isinstance(m, th.nn.Linear)][-1]
                with th.no_grad():
                    last.weight.zero_()
                    last.bias.zero_()
        # SB3's schedules take the remaining progress, 1 - num_timesteps / total_timesteps
        total = max(1, int(self.model._total_timesteps))
        self.model.adversary_lr_schedule = FrozenUntil(schedule, 1.0 - self.until / total)

    def _on_step(self) -> bool:
        return True


class AverageUserIterates(BaseCallback):
    """At the end of training, replace the user's actor by the uniform average of its late iterates.

    From ``start`` env steps on, the user's actor is added to a uniform running average every ``every``
    env steps (:class:`torch.optim.swa_utils.AveragedModel`: ``theta_avg = (1 / K) sum_k theta_k``). When
    training ends, the average is loaded into the actor and its target, so the final model that rl-zoo3
    saves (and ``predict`` uses) is the average. The critics, the adversary and training itself are
    unchanged (the run trains bit for bit as without it). An in-training evaluation sees the iterate of
    its step: when the budget ends on an evaluation step, as with the yml's 25 000-step evaluations, the
    curve's last point is the last iterate, and the average is judged on the saved final model. A resumed
    run averages from where it resumes.

    :param start: env steps before the first iterate enters the average (for example half the budget).
    :param every: env steps between two iterates added to the average.
    """

    def __init__(self, start: int, every: int = 1000) -> None:
        super().__init__()
        self.start = check_count(start, "AverageUserIterates: start")
        self.every = check_count(every, "AverageUserIterates: every", minimum=1)
        self.average: AveragedModel | None = None
        self._next = self.start

    def _init_callback(self) -> None:
        if not hasattr(self.model, "actor") or not hasattr(self.model, "actor_target"):
            name = type(self.model).__name__
            raise ValueError(
                f"AverageUserIterates needs an algorithm with an actor (TD3's family), got {name}"
            )
        self._next = max(self.start, self.num_timesteps)

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            if self.average is None:
                self.average = AveragedModel(self.model.actor)  # a copy; its first update is this iterate
            self.average.update_parameters(self.model.actor)
            while self._next <= self.num_timesteps:
                self._next += self.every
        return True

    def _on_training_end(self) -> None:
        if self.average is None:
            return  # training ended before ``start``: the last iterate stays
        averaged = self.average.module.state_dict()
        self.model.actor.load_state_dict(averaged)
        self.model.actor_target.load_state_dict(averaged)
        if self.verbose:
            count = int(self.average.n_averaged)
            print(f"AverageUserIterates: the user's actor is the average of {count} iterates")
