"""Pole placement with the least expected effort: the eigenvectors that eq. 26 leaves free.

With rank(B) = m < n the poles fix the gain only up to the closed-loop eigenvectors. For each
real pole lambda_i, (A - lambda_i I) v_i = B w_i with K v_i = w_i, so (v_i, w_i) lies in the
null space of [A - lambda_i I, -B] (dimension m), and K = W V^-1 with V = [v_i], W = [w_i].
Among these gains this picks the one that minimises the linear model's expected cost

    J(K) = E sum_k (dx_k' Q dx_k + du_k' R du_k) = tr(S Sigma),  du_k = -K dx_k,
    S = A_cl' S A_cl + Q + K' R K,  A_cl = A - B K,

over starts dx_0 of covariance Sigma. Its exact gradient (the adjoint of the Lyapunov sums)
is dJ/dK = 2 (R K - B' S A_cl) P with P = A_cl P A_cl' + Sigma, pulled back to the null-space
coordinates through dK = (dW - K dV) V^-1.

J is not convex in the eigenvectors: a multi-start (python-control's robust placement first,
then seeded random starts) screens the starts briefly and refines the best.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from scipy.linalg import LinAlgWarning, null_space, solve_discrete_lyapunov
from scipy.optimize import minimize

__all__ = ["LeastEffortPlacement", "least_effort_gain", "expected_cost"]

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
    V, W = _split(z, bases)
    V_inv = np.linalg.inv(V)
    return W @ V_inv, V_inv


def expected_cost(A, B, K, sigma, Q, R):
    """J(K) = tr(S Sigma) and dJ/dK (module docstring); inf when A - B K is not Schur."""
    closed = A - B @ K
    if np.max(np.abs(np.linalg.eigvals(closed))) >= 1.0:
        return np.inf, None
    S = solve_discrete_lyapunov(closed.T, Q + K.T @ R @ K)
    P = solve_discrete_lyapunov(closed, sigma)
    return float(np.trace(S @ sigma)), 2.0 * (R @ K - B.T @ S @ closed) @ P


def _log_cost_and_gradient(z, A, B, poles, bases, sigma, Q, R):
    """log J and its gradient in the null-space coordinates.

    With A_cl = V diag(lambda) V^-1 both Lyapunov sums are closed-form: P = V X V',
    X = (V^-1 Sigma V^-T) / (1 - lambda_i lambda_j), and S = V^-T Y V^-1,
    Y = (V' (Q + K' R K) V) / (1 - lambda_i lambda_j) (elementwise division)."""
    try:
        K, V_inv = _gain(z, bases)
    except np.linalg.LinAlgError:
        return np.inf, np.zeros_like(z)
    V = np.linalg.inv(V_inv)
    sums = 1.0 / (1.0 - np.outer(poles, poles))
    P = V @ ((V_inv @ sigma @ V_inv.T) * sums) @ V.T
    S = V_inv.T @ ((V.T @ (Q + K.T @ R @ K) @ V) * sums) @ V_inv
    J = float(np.trace(S @ sigma))
    if not np.isfinite(J) or J <= 0.0:
        return np.inf, np.zeros_like(z)
    H = 2.0 * (R @ K - B.T @ S @ (A - B @ K)) @ P @ V_inv.T
    grad = np.concatenate([basis.T @ np.concatenate((-K.T @ H[:, i], H[:, i]))
                           for i, basis in enumerate(bases)])
    return np.log(J), grad / J


def _coordinates_of(K, A, B, poles, bases):
    """Null-space coordinates of a gain that already places ``poles`` (eigenvectors matched)."""
    eigenvalues, vectors = np.linalg.eig(A - B @ K)
    z = []
    for lam, basis in zip(poles, bases):
        i = int(np.argmin(np.abs(eigenvalues - lam)))
        v = vectors[:, i].real
        z.append(np.linalg.lstsq(basis, np.concatenate((v, K @ v)), rcond=None)[0])
        eigenvalues[i] = np.inf
    return np.concatenate(z)


def least_effort_gain(A, B, poles, sigma, Q=None, R=None, *, starts=6, seed=0, initial=None):
    """K with eig(A - B K) = ``poles`` (real) minimising J (module docstring).

    ``initial`` is a gain that already places the poles (e.g. ``control.place``'s); it is
    the first start, so the result costs no more than it. ``starts`` counts all starts.
    """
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
        return minimize(_log_cost_and_gradient, z, args=(A, B, poles, bases, sigma, Q, R), jac=True,
                        method="BFGS", options={"maxiter": iterations, "gtol": 1e-9})

    with warnings.catch_warnings():
        # random starts can make V nearly singular; such a start simply costs a lot
        warnings.simplefilter("ignore", LinAlgWarning)
        screened = sorted((run(z, SCREEN_ITERATIONS) for z in guesses), key=lambda r: r.fun)
        refined = [run(r.x, REFINE_ITERATIONS) for r in screened[:REFINED_STARTS]]
    best = min(refined, key=lambda r: r.fun)
    K, V_inv = _gain(best.x, bases)
    return LeastEffortPlacement(K, np.linalg.inv(V_inv), expected_cost(A, B, K, sigma, Q, R)[0])
