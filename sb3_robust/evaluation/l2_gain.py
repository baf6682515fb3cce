r"""Empirical L2 gain of a closed loop, and the analytic H-infinity norm of a linear one.

From an equilibrium start, a disturbance :math:`w_{0:T}` drives the closed loop and produces the output
:math:`z_{0:T}`, whose squared norm is the user cost without the failure penalty,
:math:`\lVert z_k\rVert^2 = c_\text{user}(x_k, u_k) - c_\text{tr}`. The empirical gain is

.. math::

    \hat\gamma = \sqrt{\frac{\sum_k \lVert z_k\rVert^2}{\sum_k \lVert w_k\rVert^2}}.

For a stable linear closed loop :math:`x_{k+1} = A x_k + B w_k`, :math:`z_k = C x_k + D w_k` it is at
most the H-infinity norm :math:`\lVert T\rVert_\infty = \sup_\omega \sigma_\max(C(e^{j\omega}I-A)^{-1}B+D)`.
Under a sinusoid :math:`w_k = a\,e_i\cos(2\pi f k\,\Delta t)` on axis :math:`i`, the ratio measured over a
window of whole periods after the transient tends to :math:`\lVert T(e^{j2\pi f\Delta t})e_i\rVert`, the
learned analogue of a Bode magnitude plot; the maximum over the axes is a lower bound on
:math:`\sigma_\max` (equal to it for a single-input channel). The worst-case attacker of
:mod:`sb3_robust.evaluation.attacks` gives a second, direction-free estimate. Compare either with the
training's :math:`\eta`: a closed loop that meets the :math:`H_\infty` design has :math:`\hat\gamma\le\eta`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import scipy.optimize

from sb3_robust.evaluation.protocol import PolicyLike, policy_action

__all__ = [
    "frequency_response_gain",
    "hinf_norm",
    "l2_gain",
    "measure_l2_gain",
    "output_from_cost",
    "sinusoid_sweep",
]


def l2_gain(z: np.ndarray, w: np.ndarray) -> float:
    """``sqrt(sum ||z_k||^2 / sum ||w_k||^2)`` for sequences of shape ``(T,)`` or ``(T, dim)``."""
    energy_w = float(np.sum(np.square(np.asarray(w, dtype=np.float64))))
    if not energy_w > 0:
        raise ValueError("the disturbance has zero energy: the L2 gain is undefined; use a non-zero w")
    return float(np.sqrt(np.sum(np.square(np.asarray(z, dtype=np.float64))) / energy_w))


def frequency_response_gain(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | None, omegas: np.ndarray
) -> np.ndarray:
    """``sigma_max(C (e^{j omega} I - A)^{-1} B + D)`` at each ``omega`` (rad per step)."""
    A, B, C = (np.atleast_2d(np.asarray(m, dtype=np.float64)) for m in (A, B, C))
    D = np.zeros((C.shape[0], B.shape[1])) if D is None else np.atleast_2d(np.asarray(D, dtype=np.float64))
    eye = np.eye(A.shape[0])
    out = np.empty(len(np.atleast_1d(omegas)))
    for i, omega in enumerate(np.atleast_1d(omegas)):
        T = C @ np.linalg.solve(np.exp(1j * omega) * eye - A, B) + D
        out[i] = np.linalg.svd(T, compute_uv=False)[0]
    return out


def hinf_norm(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray | None = None, n_grid: int = 2048
) -> tuple[float, float]:
    """The H-infinity norm of the discrete system ``(A, B, C, D)`` and its peak frequency (rad/step).

    A grid over ``[0, pi]`` finds the peak's neighbourhood; a bounded scalar search refines it. Returns
    ``(inf, nan)`` when ``A`` has an eigenvalue on or outside the unit circle.
    """
    if np.max(np.abs(np.linalg.eigvals(np.atleast_2d(A)))) >= 1:
        return float("inf"), float("nan")
    omegas = np.linspace(0.0, np.pi, int(n_grid))
    gains = frequency_response_gain(A, B, C, D, omegas)
    k = int(np.argmax(gains))
    lo, hi = omegas[max(k - 1, 0)], omegas[min(k + 1, len(omegas) - 1)]
    res = scipy.optimize.minimize_scalar(
        lambda om: -frequency_response_gain(A, B, C, D, np.array([om]))[0],
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-10},
    )
    if -res.fun > gains[k]:
        return float(-res.fun), float(res.x)
    return float(gains[k]), float(omegas[k])


def output_from_cost(
    penalty_keys: Sequence[str] = ("cost_penalty", "c_tr", "penalty"),
) -> Callable[[float, dict[str, Any]], float]:
    """``||z_k||^2 = -reward - penalty`` (the user cost without the failure penalty) from the step's info."""

    def z_squared(reward: float, info: dict[str, Any]) -> float:
        penalty = sum(float(info.get(key, 0.0)) for key in penalty_keys)
        return max(-float(reward) - penalty, 0.0)

    return z_squared


def measure_l2_gain(
    policy: PolicyLike,
    env: gym.Env,
    *,
    disturbance: np.ndarray | None = None,
    adversary: PolicyLike | None = None,
    horizon: int | None = None,
    reset_options: dict[str, Any] | None = None,
    seed: int = 0,
    discard: int = 0,
    z_squared: Callable[[float, dict[str, Any]], float] | None = None,
) -> dict[str, float]:
    """Run one episode from ``reset_options`` (an equilibrium start) and return its empirical L2 gain.

    Give either ``disturbance`` (a ``(T, d)`` sequence replayed through the channel) or ``adversary``
    (``w = adversary(obs)``). The gain is measured over steps ``discard .. T-1`` (to drop a transient).

    :return: ``{"gain", "energy_z", "energy_w", "steps", "failed"}``.
    """
    if (disturbance is None) == (adversary is None):
        raise ValueError("give exactly one of disturbance= (a sequence) or adversary= (a policy)")
    z_squared = z_squared or output_from_cost()
    options = dict(reset_options or {})
    if disturbance is not None:
        disturbance = np.asarray(disturbance, dtype=np.float64)
        options["disturbance_sequence"] = disturbance
        horizon = len(disturbance) if horizon is None else horizon
    if horizon is None:
        raise ValueError("pass horizon= the number of steps when the disturbance comes from an adversary")
    obs, _ = env.reset(seed=int(seed), options=options)
    zs, ws, failed = [], [], False
    for _ in range(int(horizon)):
        u = policy_action(policy, obs)
        action = (
            u if adversary is None else np.concatenate([u.ravel(), policy_action(adversary, obs).ravel()])
        )
        obs, reward, terminated, truncated, info = env.step(action)
        zs.append(z_squared(reward, info))
        ws.append(np.asarray(info["disturbance"], dtype=np.float64))
        if terminated:
            failed = True
            break
        if truncated and len(zs) < int(horizon):
            raise ValueError(
                f"the episode was truncated after {len(zs)} of the {int(horizon)} steps the gain needs; "
                "make the env with a longer episode (max_episode_steps= or episode_steps=)"
            )
    z2, w = np.asarray(zs)[discard:], np.asarray(ws)[discard:]
    energy_z, energy_w = float(np.sum(z2)), float(np.sum(w * w))
    gain = float(np.sqrt(energy_z / energy_w)) if energy_w > 0 else float("nan")
    return {"gain": gain, "energy_z": energy_z, "energy_w": energy_w, "steps": len(zs), "failed": failed}


def sinusoid_sweep(
    policy: PolicyLike,
    env: gym.Env,
    frequencies: Sequence[float],
    amplitude: float,
    *,
    dt: float,
    periods: int = 8,
    min_steps: int = 96,
    transient: int = 48,
    axes: Sequence[int] | None = None,
    reset_options: dict[str, Any] | None = None,
    seed: int = 0,
    z_squared: Callable[[float, dict[str, Any]], float] | None = None,
) -> list[dict[str, float]]:
    """Gain against frequency: ``w = amplitude * e_i * cos(2 pi f k dt)``, one run per frequency and axis.

    Each run lasts ``transient`` steps plus a window of at least ``min_steps`` steps that holds a whole
    number of periods (at least ``periods``); the gain is measured over that window. The episode must
    last that long (set the env's ``max_episode_steps``). A run that fails (``terminated``) reports its
    gain over the steps it flew and ``failed=True``.

    :return: one row per frequency: ``frequency`` (Hz), ``gain`` (maximum over the axes), ``axis`` (the
        maximising one), ``failed`` (any axis failed) and ``gain_axis<i>`` for each axis.
    """
    if not amplitude > 0:
        raise ValueError(f"amplitude must be > 0, got {amplitude!r}")
    dim = env.get_wrapper_attr("disturbance_space").shape[0]
    axes = list(range(dim)) if axes is None else [int(a) for a in axes]
    rows = []
    for f in frequencies:
        f = float(f)
        if f < 0 or f > 0.5 / dt:
            raise ValueError(f"frequency {f} Hz is outside [0, Nyquist = {0.5 / dt} Hz]")
        if f > 0:
            steps_per_period = 1.0 / (f * dt)
            n_periods = max(int(periods), int(np.ceil(min_steps / steps_per_period)))
            window = round(n_periods * steps_per_period)
        else:
            window = int(min_steps)
        k = np.arange(int(transient) + window)
        row: dict[str, float] = {"frequency": f}
        best, best_axis, any_failed = -1.0, -1, False
        for axis in axes:
            w = np.zeros((len(k), dim))
            w[:, axis] = amplitude * np.cos(2 * np.pi * f * k * dt)
            res = measure_l2_gain(
                policy,
                env,
                disturbance=w,
                reset_options=reset_options,
                seed=seed,
                discard=int(transient),
                z_squared=z_squared,
            )
            row[f"gain_axis{axis}"] = res["gain"]
            any_failed |= res["failed"]
            if res["gain"] > best:
                best, best_axis = res["gain"], axis
        row.update({"gain": best, "axis": best_axis, "failed": any_failed})
        rows.append(row)
    return rows
