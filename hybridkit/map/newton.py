"""Damped Newton iteration with minimum-norm steps, for fixed points of Poincare maps."""

from __future__ import annotations

import numpy as np

__all__ = ["damped_newton"]


def damped_newton(residual, jacobian, z: np.ndarray, iterations: int, target: float,
                  res: np.ndarray | None = None):
    """Newton's method on residual(z) = 0, z = (x, u) with more unknowns than equations.

    Each step is the minimum-norm least-squares solution of jacobian(z) dz = -residual(z),
    halved (up to five times) until the residual's norm falls; ``residual`` returns None where
    it cannot be evaluated (a step that fails). The iteration stops below ``target`` or when no
    halving helps, so the result is never worse than the start. ``res`` is residual(z) if
    already known. Returns (z, residual at z or None, Newton steps taken).
    """
    res = residual(z) if res is None else res
    done = 0
    for _ in range(iterations):
        if res is None or np.linalg.norm(res) < target:
            break
        step = np.linalg.lstsq(jacobian(z), -res, rcond=None)[0]
        for _halving in range(6):
            res_new = residual(z + step)
            if res_new is not None and np.linalg.norm(res_new) < np.linalg.norm(res):
                z, res = z + step, res_new
                done += 1
                break
            step = 0.5 * step
        else:
            break
    return z, res, done
