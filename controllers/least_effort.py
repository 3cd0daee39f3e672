"""Pole placement with the least expected effort: the eigenvectors that eq. 26 leaves free.

With rank(B) = m < n the poles fix the gain only up to the closed-loop eigenvectors. For each
real pole lambda_i, (A - lambda_i I) v_i = B w_i with K v_i = w_i, so (v_i, w_i) lies in the
null space of [A - lambda_i I, -B] (dimension m), and K = W V^-1 with V = [v_i], W = [w_i].
Among these gains this picks the one that minimises the linear model's expected cost

    J(K) = E sum_k (dx_k' Q dx_k + du_k' R du_k) = tr(S Sigma),  du_k = -K dx_k,
    S = A_cl' S A_cl + Q + K' R K,  A_cl = A - B K,

over starts dx_0 of covariance Sigma (rad^2, (rad/s)^2; R on N m, so J is in (N m)^2 when
Q = 0). Its exact gradient (the adjoint of the Lyapunov sums) is
dJ/dK = 2 (R K - B' S A_cl) P with P = A_cl P A_cl' + Sigma, pulled back to the null-space
coordinates through dK = (dW - K dV) V^-1. Both sums are summed by doubling
(A_cl^(2^j) squared until the increment is below eps): the optimum is nearly defective,
cond(V) ~ 1e8, where a closed form through V^-1 would lose eps cond(V)^2 of accuracy.

J is not convex in the eigenvectors: a multi-start (python-control's robust placement first,
then seeded random starts) screens the starts briefly and refines the best.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg import LinAlgWarning, null_space
from scipy.optimize import linear_sum_assignment, minimize

__all__ = ["LeastEffortPlacement", "least_effort_gain", "expected_cost", "lyapunov_sum"]

SCREEN_ITERATIONS = 100      # BFGS iterations per start before the best few are refined
REFINE_ITERATIONS = 5000
REFINED_STARTS = 2


@dataclass(frozen=True)
class LeastEffortPlacement:
    """The gain K, its closed-loop eigenvectors V (A - B K = V diag(poles) V^-1) and J."""

    K: np.ndarray
    V: np.ndarray
    cost: float


def _eigenvector_bases(A, B, poles):
    n = A.shape[0]
    return [null_space(np.hstack((A - lam * np.eye(n), -B))) for lam in poles]


def _split(z, bases):
    """Null-space coordinates -> (V, W): column i of [V; W] is bases[i] @ z_i."""
    cols, start = [], 0
    for basis in bases:
        size = basis.shape[1]
        cols.append(basis @ z[start:start + size])
        start += size
    vw = np.column_stack(cols)
    n = len(bases)
    return vw[:n], vw[n:]


def _gain(z, bases):
    """(K, V, V^-1) of the null-space coordinates z."""
    V, W = _split(z, bases)
    V_inv = np.linalg.inv(V)
    return W @ V_inv, V, V_inv


DOUBLINGS = 64               # A_cl^(2^64): any spectral radius below 1 - 1e-15 has converged


def lyapunov_sum(A, M):
    """sum_k A^k M A'^k by doubling; inf when it does not converge (spectral radius >= 1)."""
    total, power = M.copy(), A.copy()
    with np.errstate(over="ignore", invalid="ignore"):     # a diverging sum ends as inf
        for _ in range(DOUBLINGS):
            increment = power @ total @ power.T
            total = total + increment
            size = np.linalg.norm(total)
            if not np.isfinite(size):
                break
            if np.linalg.norm(increment) <= np.finfo(float).eps * size:
                return total
            power = power @ power
    return np.full_like(M, np.inf)


def expected_cost(A, B, K, sigma, Q, R):
    """J(K) = tr(S Sigma) and dJ/dK (module docstring); J = inf when A - B K is not Schur."""
    closed = A - B @ K
    S = lyapunov_sum(closed.T, Q + K.T @ R @ K)
    P = lyapunov_sum(closed, sigma)
    J = float(np.trace(S @ sigma))
    if not np.isfinite(J):
        return np.inf, None
    return J, 2.0 * (R @ K - B.T @ S @ closed) @ P


def _log_cost_and_gradient(z, A, B, bases, sigma, Q, R):
    """log J and its gradient in the null-space coordinates (pulled back through K = W V^-1)."""
    try:
        K, _, V_inv = _gain(z, bases)
    except np.linalg.LinAlgError:
        return np.inf, np.zeros_like(z)
    J, dJ_dK = expected_cost(A, B, K, sigma, Q, R)
    if not np.isfinite(J) or J <= 0.0:
        return np.inf, np.zeros_like(z)
    H = dJ_dK @ V_inv.T
    grad = np.concatenate([basis.T @ np.concatenate((-K.T @ H[:, i], H[:, i]))
                           for i, basis in enumerate(bases)])
    return np.log(J), grad / J


def _coordinates_of(K, A, B, poles, bases):
    """Null-space coordinates of a gain that already places ``poles`` (each eigenvector matched
    to its pole by least total distance)."""
    eigenvalues, vectors = np.linalg.eig(A - B @ K)
    _, match = linear_sum_assignment(np.abs(np.subtract.outer(poles, eigenvalues)))
    z = []
    for i, basis in zip(match, bases):
        v = vectors[:, i].real
        z.append(np.linalg.lstsq(basis, np.concatenate((v, K @ v)), rcond=None)[0])
    return np.concatenate(z)


def least_effort_gain(A, B, poles, sigma, Q=None, R=None, *, starts=6, seed=0, initial=None):
    """K with eig(A - B K) = ``poles`` (real) minimising J (module docstring).

    ``initial`` is a gain that already places the poles (e.g. ``control.place``'s); it is
    the first start, so the result costs no more than it. ``starts`` (>= 1) counts all starts.
    """
    if starts < 1:
        raise ValueError(f"starts: expected at least 1, got {starts}")
    n, m = B.shape
    poles = np.asarray(poles, dtype=float)
    Q = np.zeros((n, n)) if Q is None else np.asarray(Q, dtype=float)
    R = np.eye(m) if R is None else np.asarray(R, dtype=float)
    bases = _eigenvector_bases(A, B, poles)
    size = sum(b.shape[1] for b in bases)
    rng = np.random.default_rng(seed)
    first = [] if initial is None else [_coordinates_of(initial, A, B, poles, bases)]
    guesses = first + [rng.standard_normal(size) for _ in range(starts - len(first))]

    def run(z, iterations):
        return minimize(_log_cost_and_gradient, z, args=(A, B, bases, sigma, Q, R), jac=True,
                        method="BFGS", options={"maxiter": iterations, "gtol": 1e-9})

    with warnings.catch_warnings():
        # random starts can make V nearly singular; such a start simply costs a lot
        warnings.simplefilter("ignore", LinAlgWarning)
        screened = sorted((run(z, SCREEN_ITERATIONS) for z in guesses), key=lambda r: r.fun)
        refined = [run(r.x, REFINE_ITERATIONS) for r in screened[:REFINED_STARTS]]
    best = min(refined, key=lambda r: r.fun)
    K, V, _ = _gain(best.x, bases)
    return LeastEffortPlacement(K, V, expected_cost(A, B, K, sigma, Q, R)[0])
