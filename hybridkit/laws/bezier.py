"""Bezier polynomials in a phase variable s (normally in [0, 1]; a configuration phase may
pass its ends, where the polynomial continues), the references of HZD-style laws
(Westervelt, Grizzle et al., Feedback Control of Dynamic Bipedal Robot Locomotion, 2007,
section 6.3): h(s) = sum_k alpha_k C(M, k) s^k (1 - s)^(M - k), with h(0) = alpha_0,
h(1) = alpha_M, and its derivatives in s."""

from __future__ import annotations

from math import comb, perm

import numpy as np

__all__ = ["BezierCurves", "bernstein", "bezier", "elevate"]


def bernstein(m: int, s: float) -> np.ndarray:
    """The Bernstein polynomials of degree m at s, shape (m + 1,)."""
    k = np.arange(m + 1)
    return np.array([comb(m, j) for j in k], dtype=float) * s ** k * (1.0 - s) ** (m - k)


def bezier(alpha: np.ndarray, s: float, derivatives: int = 2) -> tuple[np.ndarray, ...]:
    """(h, dh/ds, ..., d^k h/ds^k) at s, k = ``derivatives``, of the Bezier polynomials whose
    coefficients are the rows of ``alpha`` (shape (outputs, M + 1), M >= 1); each of shape
    (outputs,). The k-th derivative is M! / (M - k)! times the polynomial of degree M - k on
    the k-th differences of the coefficients."""
    alpha = np.atleast_2d(np.asarray(alpha, dtype=float))
    order = alpha.shape[1] - 1
    return tuple(perm(order, k) * np.diff(alpha, n=k, axis=1) @ bernstein(order - k, s)
                 if k <= order else np.zeros(len(alpha)) for k in range(derivatives + 1))


def elevate(alpha: np.ndarray, degree: int) -> np.ndarray:
    """The coefficients of the same polynomial at a higher ``degree`` (degree elevation:
    alpha'_i = i / (M + 1) alpha_(i-1) + (1 - i / (M + 1)) alpha_i, repeated)."""
    alpha = np.asarray(alpha, dtype=float)
    while len(alpha) - 1 < degree:
        m1 = len(alpha)
        i = np.arange(m1 + 1) / m1
        alpha = i * np.concatenate(([0.0], alpha)) + (1.0 - i) * np.concatenate((alpha, [0.0]))
    return alpha


class BezierCurves:
    """Several outputs' Bezier polynomials (degrees may differ; each raised to the largest,
    :func:`elevate`) and their derivatives, evaluated together: converted once to the power
    basis, h^(k)(s) = P_k [1, s, ..., s^M] (the hot path of a law evaluates them per call)."""

    def __init__(self, alphas, derivatives: int = 3):
        degree = max(len(a) - 1 for a in alphas)
        alpha = np.array([elevate(a, degree) for a in alphas])
        power = np.zeros((degree + 1, degree + 1))     # Bernstein j -> its power coefficients
        for j in range(degree + 1):
            for i in range(j, degree + 1):
                power[j, i] = comb(degree, j) * comb(degree - j, i - j) * (-1) ** (i - j)
        coefficients = alpha @ power
        stacked = []
        for k in range(derivatives + 1):               # d^k/ds^k s^i = i! / (i - k)! s^(i - k)
            shifted = np.zeros_like(coefficients)
            for i in range(k, degree + 1):
                shifted[:, i - k] = perm(i, k) * coefficients[:, i]
            stacked.append(shifted)
        self.degree = degree
        self._stacked = np.vstack(stacked)
        self._outputs = len(alpha)
        self._exponents = np.arange(degree + 1)

    def __call__(self, s: float, derivatives: int = 2) -> np.ndarray:
        """h, dh/ds, ..., d^k h/ds^k at s as rows, k = ``derivatives`` (at most the
        construction's): shape (k + 1, outputs)."""
        rows = (derivatives + 1) * self._outputs
        return (self._stacked[:rows] @ s ** self._exponents).reshape(derivatives + 1,
                                                                     self._outputs)
