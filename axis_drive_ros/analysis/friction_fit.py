# Copyright 2026 axis_drive_ros developers
# SPDX-License-Identifier: Apache-2.0
"""Stribeck friction from a recording: a bounded nonlinear fit of the rotor balance.

The rotor balance of analysis/identify.py with the friction of the paper's Fig. 3
(model/friction.py) at the motor shaft, integrated over each step ``[t_k, t_k+1]``::

    int i dt = J dw + B dtheta + Tc sign(w) dt + Ts int g(w / ws) dt + T0 dt     (per Kt)
    g(r) = sqrt(2 e) exp(-r^2) r

``Ts`` is the hump's height (breakaway minus Coulomb torque), ``ws`` the Stribeck
velocity at the motor shaft; ``int g dt`` by the trapezoidal rule on the samples.  Given
``ws`` the balance is linear in the other five; ``ws`` enters nonlinearly.  The fit
starts from the best ``ws`` of a grid (the other five by linear least squares at each:
variable projection), then :func:`scipy.optimize.least_squares` (trust region
reflective) moves all six within bounds (``J, B, Tc, Ts >= 0``, ``ws`` between the
slowest and the fastest speed used).

The model is evaluated only through :meth:`RotorBalance.evaluate`, a function of a
batch of candidate parameter rows (``N x 6 -> N x steps``): the Jacobian is one call of
``1 + 6`` rows (forward differences).  The output-error fit that simulates each
candidate on the batch scheduler (analysis/output_error.py) is the same :func:`solve`
with another ``evaluate``.

Confidence intervals: the Gauss-Newton (linearised) approximation at the solution,
``cov = s^2 (A^T A)^-1`` with ``A`` the residuals' Jacobian and ``s^2`` the residual
variance over ``steps - 6`` degrees of freedom: it assumes white residuals and a model
linear enough over the interval; bias from the samples (the ~1 % of ``J``, see
identify.py) is not in it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

SQRT_2E = math.sqrt(2.0 * math.e)
NAMES = ('J', 'B', 'Tc', 'Ts', 'ws', 'T0')
WS = NAMES.index('ws')
GRID_POINTS = 48
REVERSAL_GUARD_S = 0.01
"""Steps this close to a reversal are left out: around it the friction changes sign within
a step (and a real slideway's presliding is in no model here)."""
MIN_MOVING_FRACTION = 0.01
"""Steps slower than this fraction of the fastest speed are left out (at rest, sign(w) and
the friction are unknown)."""
MIN_HUMP_STEPS = 20
HUMP_F_CRITICAL = 30.0
"""The hump (2 more parameters) must lower the residual sum of squares by this F value
against the balance without it, or it is not seen in the data."""


def hump(speed: np.ndarray, ws) -> np.ndarray:
    """``g(w / ws) = sqrt(2e) exp(-(w/ws)^2) w / ws`` (Fig. 3, model/friction.py)."""
    r = speed / ws
    return SQRT_2E * np.exp(-r * r) * r


def friction_steps(speed: np.ndarray, dt: float, floor: float | None = None) -> np.ndarray:
    """Steps ``k -> k+1`` faster than ``floor`` at both ends, one sign, away from reversals.

    ``floor``: rad/s, default :data:`MIN_MOVING_FRACTION` of the fastest speed.
    """
    if floor is None:
        floor = MIN_MOVING_FRACTION * float(np.max(np.abs(speed)))
    sign = np.sign(speed)
    used = (np.abs(speed[1:]) > floor) & (np.abs(speed[:-1]) > floor) & (sign[1:] == sign[:-1])
    guard = max(1, round(REVERSAL_GUARD_S / dt))
    reversals = np.flatnonzero(sign[1:] * sign[:-1] <= 0)
    return used & (_windowed(reversals, len(used), guard) == 0)


def _windowed(marks: np.ndarray, n: int, guard: int) -> np.ndarray:
    """How many of ``marks`` lie within ``guard`` steps of each of ``n`` steps."""
    count = np.zeros(n + 1, dtype=int)
    np.add.at(count, np.clip(marks - guard, 0, n), 1)
    np.add.at(count, np.clip(marks + guard + 1, 0, n), -1)
    return np.cumsum(count)[:n]


class RotorBalance:
    """The rotor balance with Stribeck friction over the steps ``used`` (per unit Kt).

    ``target`` is the measured ``int i dt`` of each step used; :meth:`evaluate` the
    model's for candidate rows of :data:`NAMES`.
    """

    def __init__(self, dt: float, current, speed, angle, used: np.ndarray):
        self.dt = dt
        w0, w1 = speed[:-1][used], speed[1:][used]
        self.w0, self.w1 = w0, w1
        self.linear = np.column_stack([np.diff(speed)[used], np.diff(angle)[used],
                                       np.sign(w1) * dt, np.full(len(w1), dt)])
        self.target = 0.5 * (current[1:] + current[:-1])[used] * dt
        self.speed = w1

    def hump_column(self, ws) -> np.ndarray:
        """``int g(w / ws) dt`` over each step used, trapezoidal; ``ws`` (N,) -> (N, steps)."""
        ws = np.asarray(ws, dtype=float)[..., None]
        return 0.5 * (hump(self.w0, ws) + hump(self.w1, ws)) * self.dt

    def evaluate(self, rows: np.ndarray) -> np.ndarray:
        """The model's ``int i dt`` per step for each row ``(J, B, Tc, Ts, ws, T0)``."""
        rows = np.atleast_2d(rows)
        lin = rows[:, [0, 1, 2, 5]] @ self.linear.T
        return lin + rows[:, 3:4] * self.hump_column(rows[:, WS])

    def profile(self, ws: float) -> tuple[np.ndarray, float]:
        """The best row at a fixed ``ws`` (linear least squares) and its residual SS."""
        a = np.column_stack([self.linear[:, :3], self.hump_column([ws])[0], self.linear[:, 3]])
        x, *_ = np.linalg.lstsq(a, self.target, rcond=None)
        r = a @ x - self.target
        return np.insert(x, WS, ws), float(r @ r)

    def scales(self, x: np.ndarray) -> np.ndarray:
        """Each parameter's typical size: the value that explains all of the target alone."""
        size = np.linalg.norm(self.target)
        columns = [*self.linear[:, :3].T, self.hump_column([x[WS]])[0], self.linear[:, 3]]
        norms = np.array([np.linalg.norm(c) for c in columns])
        with np.errstate(divide='ignore'):
            typical = np.where(norms > 0, size / norms, 1.0)
        return np.insert(typical, WS, x[WS])

    def without_hump(self) -> float:
        """Residual SS of the balance without the hump (``Ts = 0``)."""
        x, *_ = np.linalg.lstsq(self.linear, self.target, rcond=None)
        r = self.linear @ x - self.target
        return float(r @ r)


def batch_jacobian(evaluate: Callable[[np.ndarray], np.ndarray], x: np.ndarray,
                   upper: np.ndarray, scale: np.ndarray, step: float | None = None) -> np.ndarray:
    """``d evaluate / d x`` by forward differences: one call of ``1 + len(x)`` rows.

    The step is ``step`` (default ``sqrt(eps)``) of ``max(|x|, scale)`` (a parameter near
    0 still moves the model above rounding); one that would cross the upper bound is
    taken backwards.
    """
    h = (step or np.sqrt(np.finfo(float).eps)) * np.maximum(np.abs(x), scale)
    h = np.where(x + h > upper, -h, h)
    rows = np.vstack([x, x + np.diag(h)])
    y = evaluate(rows)
    return ((y[1:] - y[0]) / h[:, None]).T


@dataclass
class NonlinearFit:
    """The bounded fit: the row, its covariance, residuals and what it ran on."""

    x: np.ndarray
    covariance: np.ndarray
    residual_rms: float
    fitted: np.ndarray
    target: np.ndarray
    speed: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    f_hump: float
    evaluations: int
    status: str

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    def at_bound(self, name: str) -> bool:
        """Whether ``name`` ended on one of its bounds (a finite one)."""
        j = NAMES.index(name)
        x, width = self.x[j], self.upper[j] - self.lower[j]
        for bound in (self.lower[j], self.upper[j]):
            if math.isfinite(bound):
                tol = 1e-3 * width if math.isfinite(width) else 1e-9 * max(abs(x), abs(bound))
                if abs(x - bound) <= tol:
                    return True
        return False


@dataclass
class Solution:
    """What :func:`solve` found: the row, its covariance, the residuals."""

    x: np.ndarray
    covariance: np.ndarray
    ss: float
    residual: np.ndarray
    dof: int
    evaluations: int
    status: str


def solve(evaluate: Callable[[np.ndarray], np.ndarray], target: np.ndarray,
          start: np.ndarray, lower: np.ndarray, upper: np.ndarray, scale: np.ndarray,
          step: float | None = None) -> Solution:
    """Bounded least squares of ``evaluate(row) - target`` from ``start``, its intervals.

    The Jacobian is :func:`batch_jacobian`'s (relative step ``step``, default
    ``sqrt(eps)``); the covariance the Gauss-Newton ``s^2 (A^T A)^-1`` at the solution.
    """
    from scipy.optimize import least_squares
    result = least_squares(lambda x: evaluate(x[None])[0] - target, start,
                           jac=lambda x: batch_jacobian(evaluate, x, upper, scale, step),
                           bounds=(lower, upper), x_scale='jac', method='trf')
    dof = max(len(target) - len(start), 1)
    ss = float(result.fun @ result.fun)
    a = result.jac
    try:
        covariance = ss / dof * np.linalg.inv(a.T @ a)
    except np.linalg.LinAlgError:
        covariance = np.full((len(start), len(start)), np.inf)
    return Solution(result.x, covariance, ss, result.fun, dof, result.nfev, result.message)


def fit(model: RotorBalance, ws_range: tuple[float, float],
        evaluate: Callable[[np.ndarray], np.ndarray] | None = None) -> NonlinearFit:
    """Fit :data:`NAMES` to ``model.target``; ``evaluate`` defaults to the closed form."""
    evaluate = evaluate or model.evaluate
    lo, hi = ws_range
    grid = np.geomspace(lo, hi, GRID_POINTS)
    start, _ = min((model.profile(ws) for ws in grid), key=lambda p: p[1])
    lower = np.array([0.0, 0.0, 0.0, 0.0, lo, -np.inf])
    upper = np.array([np.inf, np.inf, np.inf, np.inf, hi, np.inf])
    start = np.clip(start, lower, upper)
    target = model.target
    found = solve(evaluate, target, start, lower, upper, model.scales(start))
    free = model.without_hump()
    ss, dof = found.ss, found.dof
    f_hump = ((free - ss) / 2) / (ss / dof) if ss > 0 else math.inf
    return NonlinearFit(found.x, found.covariance, math.sqrt(ss / dof), target + found.residual,
                        target, model.speed, lower, upper, f_hump, found.evaluations,
                        found.status)
