r"""``LinearGame-v0``: a linear-quadratic zero-sum game with a known saddle point.

The yardstick for the robust algorithms. The dynamics and the user's cost are

.. math::

    x_{k+1} = A x_k + B u_k + D w_k, \qquad c_\text{user}(x_k, u_k) = x_k^\top Q x_k + u_k^\top R u_k,

and the game cost is :math:`c = c_\text{user} - \eta^2 \lVert w_k\rVert^2` (added by the algorithm,
never by the environment: the reward is :math:`-c_\text{user}`). With discount :math:`\gamma` the value
is :math:`V(x) = x^\top P x`, where :math:`P` solves the game algebraic Riccati equation

.. math::

    P = Q + \gamma A^\top P A - \gamma^2 A^\top P G\,(\tilde R + \gamma G^\top P G)^{-1} G^\top P A,
    \qquad G = [B\;D],\quad \tilde R = \operatorname{diag}(R, -\eta^2 I),

and the saddle-point policies are linear, :math:`[u; w] = -(\tilde R + \gamma G^\top P G)^{-1}\gamma
G^\top P A\,x`. The saddle point exists when the adversary's problem is concave,
:math:`\eta^2 I - \gamma D^\top P D \succ 0`. :meth:`LinearGameEnv.saddle_point` solves the equation
with :func:`scipy.linalg.solve_discrete_are` on the discount-scaled system
(:math:`\sqrt\gamma A, \sqrt\gamma G`) and checks the result against the fixed-point iteration
:func:`riccati_fixed_point`.

=================  ===============================================================================
Observation        ``x`` in ``R^n``, ``Box(-inf, inf)``
Action             ``u`` in ``Box(-u_max, u_max)^m``, out-of-range values clipped
Disturbance        ``w`` in ``Box(-w_max, w_max)^d`` through the disturbance channel
Reward             ``-(x'Qx + u'Ru)``; ``info`` holds ``cost_state`` and ``cost_action``
Start              ``x_0 ~ U(-x0_scale, x0_scale)^n`` (or ``options["state"]``)
Termination        never (``terminated`` is always False)
Truncation         after ``max_episode_steps`` (default 100) by gymnasium's ``TimeLimit``
=================  ===============================================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import scipy.linalg
from gymnasium import spaces

from gym_quad_adv.checks import check_options

__all__ = ["DEFAULT_ETA", "LinearGameEnv", "SaddlePoint", "linear_policy_value", "riccati_fixed_point"]

# Defaults: a slightly unstable scalar plant where the adversary matters. At eta = 1.5 and gamma = 0.99
# the saddle point is K_user = -1.002, K_adversary = 0.445, P = 2.05, and the plain LQR user
# (eta -> inf, K = -0.657) costs 1.58 J* against the saddle adversary: an algorithm that ignores the
# adversary fails the yardstick. The adversary's curvature eta^2 - gamma D'PD is only 0.22, so its
# gradient steps are sensitive: the test that the adversary's learning is stable.
DEFAULT_A = np.array([[1.05]])
DEFAULT_B = np.array([[1.0]])
DEFAULT_D = np.array([[1.0]])
DEFAULT_Q = np.array([[1.0]])
DEFAULT_R = np.array([[1.0]])
DEFAULT_ETA = 1.5


@dataclass(frozen=True)
class SaddlePoint:
    """The analytic solution: ``u = K_user @ x``, ``w = K_adversary @ x``, value ``V(x) = x' P x``."""

    K_user: np.ndarray
    K_adversary: np.ndarray
    P: np.ndarray
    eta: float
    gamma: float

    def q_value(self, x: np.ndarray, u: np.ndarray, w: np.ndarray, game: LinearGameEnv) -> np.ndarray:
        """The saddle-point ``Q(x, u, w) = c(x, u, w) + gamma V(Ax + Bu + Dw)`` for batches of rows."""
        x, u, w = np.atleast_2d(x), np.atleast_2d(u), np.atleast_2d(w)
        x_next = x @ game.A.T + u @ game.B.T + w @ game.D.T
        cost = (
            np.einsum("bi,ij,bj->b", x, game.Q, x)
            + np.einsum("bi,ij,bj->b", u, game.R, u)
            - self.eta**2 * np.sum(w * w, axis=1)
        )
        return cost + self.gamma * np.einsum("bi,ij,bj->b", x_next, self.P, x_next)


def _gains(A, G, R_tilde, P, gamma):
    return -np.linalg.solve(R_tilde + gamma * G.T @ P @ G, gamma * G.T @ P @ A)


def riccati_fixed_point(
    A: np.ndarray,
    B: np.ndarray,
    D: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    eta: float,
    gamma: float,
    tol: float = 1e-12,
    max_iter: int = 100_000,
) -> np.ndarray:
    """Value iteration on ``P`` (the game Riccati map applied from ``P = 0`` until it stops moving)."""
    G = np.hstack([B, D])
    R_tilde = scipy.linalg.block_diag(R, -(eta**2) * np.eye(D.shape[1]))
    P = np.zeros_like(Q, dtype=float)
    for _ in range(max_iter):
        K = _gains(A, G, R_tilde, P, gamma)
        P_next = Q + gamma * A.T @ P @ A + gamma * A.T @ P @ G @ K
        P_next = 0.5 * (P_next + P_next.T)
        if not np.all(np.isfinite(P_next)) or np.max(np.abs(P_next)) > 1e12:
            raise ValueError(
                f"the game Riccati iteration diverges at eta={eta}: eta is below the attenuation level"
            )
        if np.max(np.abs(P_next - P)) < tol * max(1.0, np.max(np.abs(P))):
            return P_next
        P = P_next
    raise ValueError("the game Riccati iteration did not converge")


def linear_policy_value(
    game: LinearGameEnv, K_user: np.ndarray, K_adversary: np.ndarray, eta: float, gamma: float
) -> np.ndarray:
    """``P`` with ``J(x0) = x0' P x0`` for the linear policies ``u = K_user x``, ``w = K_adversary x``.

    Solves the discounted Lyapunov equation ``P = Q_cl + gamma A_cl' P A_cl``; raises ``ValueError``
    if the discounted closed loop is unstable (the cost is infinite).
    """
    A_cl = game.A + game.B @ K_user + game.D @ K_adversary
    Q_cl = game.Q + K_user.T @ game.R @ K_user - eta**2 * K_adversary.T @ K_adversary
    if np.max(np.abs(np.linalg.eigvals(np.sqrt(gamma) * A_cl))) >= 1:
        raise ValueError("the discounted closed loop is unstable: the policies' cost is infinite")
    return scipy.linalg.solve_discrete_lyapunov(np.sqrt(gamma) * A_cl.T, Q_cl)


class LinearGameEnv(gym.Env):
    """Discrete linear system ``x' = Ax + Bu + Dw`` with cost ``x'Qx + u'Ru`` (see the module docstring).

    :param A: state matrix ``(n, n)``.
    :param B: control matrix ``(n, m)``.
    :param D: disturbance matrix ``(n, d)``.
    :param Q: state weight ``(n, n)``, symmetric positive semi-definite.
    :param R: control weight ``(m, m)``, symmetric positive definite.
    :param u_max: bound of the user's action box.
    :param x0_scale: initial states are drawn from ``U(-x0_scale, x0_scale)^n``.
    :param state_limit: states are clipped to ``[-state_limit, state_limit]`` to keep values finite.

    It does not render (``render_modes`` is empty): its state is a vector of numbers with no geometry to
    draw, and its behaviour is read better from the gains and costs against the analytic saddle point
    (``docs/guide/linear_game.md``) than from frames.
    """

    metadata = {"render_modes": []}  # noqa: RUF012

    def __init__(
        self,
        A: Any = None,
        B: Any = None,
        D: Any = None,
        Q: Any = None,
        R: Any = None,
        u_max: float = 5.0,
        x0_scale: float = 1.0,
        state_limit: float = 100.0,
    ) -> None:
        self.A = np.asarray(DEFAULT_A if A is None else A, dtype=np.float64)
        self.B = np.asarray(DEFAULT_B if B is None else B, dtype=np.float64)
        self.D = np.asarray(DEFAULT_D if D is None else D, dtype=np.float64)
        self.Q = np.asarray(DEFAULT_Q if Q is None else Q, dtype=np.float64)
        self.R = np.asarray(DEFAULT_R if R is None else R, dtype=np.float64)
        self._validate()
        if not (u_max > 0 and x0_scale >= 0 and state_limit > 0):
            raise ValueError("u_max and state_limit must be > 0 and x0_scale >= 0")
        n, m = self.B.shape
        self.disturbance_dim = self.D.shape[1]
        self.x0_scale = float(x0_scale)
        self.state_limit = float(state_limit)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n,), dtype=np.float32)
        self.action_space = spaces.Box(-u_max, u_max, shape=(m,), dtype=np.float32)
        self._w = np.zeros(self.disturbance_dim)
        self.state = np.zeros(n)

    def _validate(self) -> None:
        for name in ("A", "B", "D", "Q", "R"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise ValueError(f"LinearGame: matrix {name} contains NaN or infinite values")
        n = self.A.shape[0]
        checks = {
            "A": self.A.shape == (n, n),
            "B": self.B.ndim == 2 and self.B.shape[0] == n,
            "D": self.D.ndim == 2 and self.D.shape[0] == n,
            "Q": self.Q.shape == (n, n) and np.allclose(self.Q, self.Q.T),
            "R": self.R.shape == (self.B.shape[1],) * 2 and np.allclose(self.R, self.R.T),
        }
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"LinearGame: matrix {name} has the wrong shape or is not symmetric")
        if np.min(np.linalg.eigvalsh(self.R)) <= 0 or np.min(np.linalg.eigvalsh(self.Q)) < 0:
            raise ValueError("LinearGame: R must be positive definite and Q positive semi-definite")

    # --- the external-input hook used by gym_quad_adv.wrappers.DisturbanceChannel ----------------
    def set_disturbance(self, w: np.ndarray) -> None:
        self._w = np.asarray(w, dtype=np.float64).reshape(self.disturbance_dim)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        check_options(options, example="{'state': [0.5]}")
        options = options or {}
        if set(options) - {"state"}:
            raise ValueError(
                f"unknown reset option(s) {sorted(set(options) - {'state'})}; LinearGame accepts ['state']"
            )
        state = None
        if "state" in options:
            state = np.asarray(options["state"], dtype=np.float64)
            if state.size != self.A.shape[0] or not np.all(np.isfinite(state)):
                raise ValueError(
                    f"reset option 'state' must be a finite vector of {self.A.shape[0]} values, "
                    f"got {options['state']!r}"
                )
        super().reset(seed=seed)
        if state is not None:
            self.state = state.reshape(self.A.shape[0])
        else:
            self.state = self.np_random.uniform(-self.x0_scale, self.x0_scale, size=self.A.shape[0])
        self._w = np.zeros(self.disturbance_dim)
        return self.state.astype(np.float32), {}

    def step(self, action: np.ndarray):
        u = np.asarray(action, dtype=np.float64).reshape(self.B.shape[1])
        if not np.all(np.isfinite(u)):
            raise ValueError(f"action contains NaN or infinite values: {u}")
        u = np.clip(u, self.action_space.low, self.action_space.high)
        x = self.state
        cost_state = float(x @ self.Q @ x)
        cost_action = float(u @ self.R @ u)
        self.state = np.clip(self.A @ x + self.B @ u + self.D @ self._w, -self.state_limit, self.state_limit)
        info = {"cost_state": cost_state, "cost_action": cost_action, "cost_user": cost_state + cost_action}
        return self.state.astype(np.float32), -(cost_state + cost_action), False, False, info

    # --- the analytic yardstick ---------------------------------------------------------------------
    def saddle_point(self, eta: float, gamma: float = 0.99) -> SaddlePoint:
        """Solve the discounted game Riccati equation for the given ``eta`` and ``gamma``."""
        if not (eta > 0 and 0 < gamma <= 1):
            raise ValueError(f"need eta > 0 and 0 < gamma <= 1, got eta={eta}, gamma={gamma}")
        G = np.hstack([self.B, self.D])
        R_tilde = scipy.linalg.block_diag(self.R, -(eta**2) * np.eye(self.disturbance_dim))
        try:
            P = scipy.linalg.solve_discrete_are(np.sqrt(gamma) * self.A, np.sqrt(gamma) * G, self.Q, R_tilde)
        except (np.linalg.LinAlgError, ValueError):
            P = riccati_fixed_point(self.A, self.B, self.D, self.Q, self.R, eta, gamma)
        P = 0.5 * (P + P.T)
        concavity = eta**2 * np.eye(self.disturbance_dim) - gamma * self.D.T @ P @ self.D
        if np.min(np.linalg.eigvalsh(P)) < -1e-9 or np.min(np.linalg.eigvalsh(concavity)) <= 0:
            raise ValueError(
                f"no saddle point at eta={eta}: eta^2 I - gamma D'PD is not positive definite "
                "(eta is below the game's attenuation level); increase eta"
            )
        K = _gains(self.A, G, R_tilde, P, gamma)
        m = self.B.shape[1]
        return SaddlePoint(K_user=K[:m], K_adversary=K[m:], P=P, eta=float(eta), gamma=float(gamma))
