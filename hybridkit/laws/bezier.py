"""Bezier polynomials in a phase variable s in [0, 1], the references of HZD-style laws
(Westervelt, Grizzle et al., Feedback Control of Dynamic Bipedal Robot Locomotion, 2007,
section 6.3): h(s) = sum_k alpha_k C(M, k) s^k (1 - s)^(M - k), with h(0) = alpha_0,
h(1) = alpha_M, and its first two derivatives in s."""

from __future__ import annotations

from math import comb

import numpy as np

__all__ = ["bezier"]


def bezier(alpha: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(h, dh/ds, d2h/ds2) at s of the Bezier polynomials whose coefficients are the rows of
    ``alpha`` (shape (outputs, M + 1), M >= 1); each of shape (outputs,)."""
    alpha = np.atleast_2d(np.asarray(alpha, dtype=float))
    order = alpha.shape[1] - 1

    def basis(m: int) -> np.ndarray:
        if m < 0:
            return np.zeros(0)
        return np.array([comb(m, k) * s ** k * (1.0 - s) ** (m - k) for k in range(m + 1)])

    h = alpha @ basis(order)
    first = np.diff(alpha, axis=1)                  # M (alpha_{k+1} - alpha_k), degree M - 1
    dh = order * first @ basis(order - 1) if order >= 1 else np.zeros(len(alpha))
    second = np.diff(alpha, n=2, axis=1)
    d2h = (order * (order - 1) * second @ basis(order - 2) if order >= 2
           else np.zeros(len(alpha)))
    return h, dh, d2h
