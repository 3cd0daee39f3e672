"""Discrete time-delayed feedback (Pyragas/Ushio): u(k) = u* + K (x(k) - x(k-1)).

With z(k) = [dx(k), dx(k-1)] the closed loop is z(k+1) = [[A + B K, -B K], [I, 0]] z(k).
Ushio's theorem: if A has an odd number of real eigenvalues > 1, no K makes this stable
(``tdfc_verdict`` in hybridkit.gait.metrics). The design minimises the closed-loop spectral
radius over K (Nelder-Mead from a few starts) and reports what it reached; it does not
claim stability it did not get. x(-1) = x(0) at the first step.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize

from hybridkit.errors import quoted

from .base import Controller, ParameterError, number

__all__ = ["DelayedFeedback"]


def delayed_closed_loop(A, B, K):
    n = A.shape[0]
    return np.block([[A + B @ K, -B @ K], [np.eye(n), np.zeros((n, n))]])


def _check_gain(value, size: int | None) -> None:
    """K: finite numbers, m n of them (as a matrix or a flat list) when ``size`` is given."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        arr = None
    if arr is None or isinstance(value, bool) or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError("K", f"expected a matrix of finite numbers, got {quoted(value)}")
    if size is not None and arr.size != size:
        raise ParameterError("K", f"expected {size} numbers (m x n), got {arr.size}")


class DelayedFeedback(Controller):
    """Parameters: ``K`` (m x n, optional), else ``starts`` and ``seed`` of the search."""

    PARAMETERS = ("K", "starts", "seed")

    @classmethod
    def check_params(cls, params, n=None, m=None):
        if "K" in params:
            _check_gain(params["K"], None if n is None or m is None else m * n)
        number(params, "starts", 4, integer=True, low=1)
        number(params, "seed", 0, integer=True, low=0)

    def design(self, A, B):
        n, m = A.shape[0], B.shape[1]
        if "K" in self.params:
            self.K = np.asarray(self.params["K"], dtype=float).reshape(m, n)
        else:
            rng = np.random.default_rng(self.params.get("seed", 0))
            best = None
            for _ in range(self.params.get("starts", 4)):
                k0 = rng.normal(scale=0.1 / max(1.0, np.linalg.norm(B)), size=m * n)
                res = minimize(lambda k: np.max(np.abs(np.linalg.eigvals(
                    delayed_closed_loop(A, B, k.reshape(m, n))))), k0, method="Nelder-Mead",
                    options={"maxiter": 4000, "xatol": 1e-8, "fatol": 1e-10})
                if best is None or res.fun < best.fun:
                    best = res
            self.K = best.x.reshape(m, n)
        self.spectral_radius = float(np.max(np.abs(np.linalg.eigvals(
            delayed_closed_loop(A, B, self.K)))))

    def control(self, k, x):
        x_prev = self.history[-1][0] if self.history else x
        return self.u_star + self.K @ (x - x_prev)

    def closed_loop_matrix(self):
        return delayed_closed_loop(self.A, self.B, self.K)

    def describe(self):
        return {"class": type(self).__name__, "params": self.params,
                "closed_loop_spectral_radius": self.spectral_radius,
                "stable_linear_model": self.spectral_radius < 1.0}
