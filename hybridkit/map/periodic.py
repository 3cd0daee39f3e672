"""Period-p gaits: fixed points of the p-step map x -> P(... P(x, u_1) ..., u_p).

A passive walker on a steeper slope loses its period-one gait through an eigenvalue at -1
(period doubling) and walks a period-two gait instead (DESIGN.md section 3: a gait file with
``"period": 2`` holds the first step's section state ``x`` and the controls of each step in
turn, ``u`` of length ``period * n_controls``). Here: the linearisation of the p-step map
(chained exact one-step Jacobians), Newton's method on its fixed point with minimum-norm
steps, and starts that follow the map until it settles on an attracting cycle.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError
from ..results import FixedPoint
from .linearize import linearize
from .newton import damped_newton
from .poincare import PoincareMap, PoincareResult
from .starts import random_start

__all__ = [
    "PeriodicLinearMap",
    "follow",
    "linearize_period",
    "periodic_start",
    "solve_periodic",
    "step_controls",
]

SETTLE_STEPS = 60
"""Steps of the map a start follows before Newton's method (an attracting cycle draws it in)."""
DISTINCT = 1e-6
"""Least relative distance between the section states of a period-p orbit's steps: closer, and
the orbit has a shorter period (Newton found the period-one gait again)."""


@dataclass(frozen=True)
class PeriodicLinearMap:
    """dx(k+p) = A dx(k) + B du of the p-step map; ``results`` are the p simulated steps."""

    A: np.ndarray
    B: np.ndarray
    results: tuple[PoincareResult, ...]

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)


def step_controls(pmap: PoincareMap, u: np.ndarray, period: int) -> np.ndarray:
    """The controls of a period as rows, one per step: shape (period, n_controls)."""
    u = np.asarray(u, dtype=float)
    if u.shape != (period * pmap.n_controls,):
        raise ValueError(f"u: expected {period} x {pmap.n_controls} controls, got shape {u.shape}")
    return u.reshape(period, pmap.n_controls)


def linearize_period(pmap: PoincareMap, x: np.ndarray, u: np.ndarray,
                     period: int) -> PeriodicLinearMap:
    """Exact (A, B) of the p-step map: A = A_p ... A_1, B's block k = A_p ... A_(k+1) B_k."""
    rows = step_controls(pmap, u, period)
    n, nu = len(x), pmap.n_controls
    a, b = np.eye(n), np.zeros((n, period * nu))
    results = []
    xk = np.asarray(x, dtype=float)
    for k in range(period):
        lin = linearize(pmap, xk, rows[k])            # raises SimulationError if the step fails
        a, b = lin.A @ a, lin.A @ b
        b[:, k * nu:(k + 1) * nu] += lin.B
        results.append(lin.result)
        xk = lin.result.x_next
    return PeriodicLinearMap(a, b, tuple(results))


def follow(pmap: PoincareMap, x: np.ndarray, u: np.ndarray, steps: int) -> np.ndarray | None:
    """The section state after ``steps`` steps with the one-step controls ``u``, or None if a
    step fails."""
    for _ in range(steps):
        r = pmap(x, u)
        if not r.ok:
            return None
        x = r.x_next
    return x


def periodic_start(pmap: PoincareMap, rng: np.random.Generator, period: int,
                   speed: float | None, candidates: int = 20):
    """A random start (:func:`~hybridkit.map.starts.random_start`) that has followed the map
    for ``SETTLE_STEPS`` steps without failing, with its controls repeated ``period`` times."""
    for _ in range(candidates):
        x, u = random_start(pmap, rng, speed, pool=1)
        settled = follow(pmap, x, u, SETTLE_STEPS)
        if settled is not None:
            return settled, np.tile(u, period)
    raise SimulationError(f"{pmap.system.path}: no random start walked {SETTLE_STEPS} steps "
                          f"in {candidates} tries")


def _residual(pmap, x, rows, speed):
    """P^p(x, u) - x (and the speed gap), or None if a step fails."""
    xk = x
    for row in rows:
        r = pmap(xk, row)
        if not r.ok:
            return None
        xk = r.x_next
    res = xk - x
    return res if speed is None else np.concatenate((res, [pmap.speed(x) - speed]))


def solve_periodic(pmap: PoincareMap, x0: np.ndarray, u0: np.ndarray, period: int, *,
                   speed: float | None = None, iterations: int = 30,
                   target: float = 1e-11) -> FixedPoint:
    """Newton's method on P^p(x, u) = x (and speed(x) = ``speed``) from (x0, u0).

    Steps are minimum-norm solutions in (x, u), halved (up to five times) until every step
    completes and the residual falls; the iteration stops when no halving helps. Success needs
    the residual at most 1e-8 and an orbit of minimal period ``period`` (its steps' section
    states distinct). The result's ``iterations`` counts the Newton steps taken.
    """
    t_start = time.perf_counter()
    x, u = np.asarray(x0, dtype=float).copy(), np.asarray(u0, dtype=float).copy()
    nu = pmap.n_controls
    kinematics, section_map = pmap.simulator.kinematics, pmap.section_map
    res = _residual(pmap, x, step_controls(pmap, u, period), speed)
    if res is None:
        raise SimulationError(f"{pmap.system.path}: the start of the period-{period} solve "
                              "does not complete its steps")
    n = len(x)

    def jacobian(z):
        lin = linearize_period(pmap, z[:n], z[n:], period)
        jac = np.hstack((lin.A - np.eye(n), lin.B))
        if speed is not None:
            speed_row = kinematics.com_speed_gradient(section_map, z[:n])[1]
            jac = np.vstack((jac, np.concatenate((speed_row, np.zeros(period * nu)))))
        return jac

    z, _, done = damped_newton(
        lambda z: _residual(pmap, z[:n], step_controls(pmap, z[n:], period), speed),
        jacobian, np.concatenate((x, u)), iterations, target, res)
    x, u = z[:n], z[n:]
    states = _orbit(pmap, x, u, period)
    residual = float(np.linalg.norm(states[-1] - x))
    result = pmap(x, step_controls(pmap, u, period)[0])
    shorter = [d for d in range(1, period) if period % d == 0
               and np.linalg.norm(states[d] - x) <= DISTINCT * np.linalg.norm(x)]
    success = residual <= 1e-8 and not shorter
    message = ("converged" if success else
               f"the orbit repeats after {shorter[0]} step(s), not {period}" if shorter else
               f"Newton stopped at residual {residual:.2e}")
    return FixedPoint(x, u, residual, result, success, message, done,
                      time.perf_counter() - t_start, 1)


def _orbit(pmap, x, u, period):
    """Section states x_0 .. x_p of the orbit (NaN after a failed step)."""
    states = [x]
    for row in step_controls(pmap, u, period):
        r = pmap(states[-1], row)
        states.append(r.x_next if r.ok else np.full(len(x), np.nan))
    return states

