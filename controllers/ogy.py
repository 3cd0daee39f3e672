"""Generalised OGY (invariant manifold) control, linear (eq. 30) and nonlinear (eq. 33).

The manifold is h = C dx = 0 with C (m x n), m = number of controls <= n. The linear law
du = -(CB)^-1 CA dx gives the closed loop (I - B (CB)^-1 C) A = Pi A, where Pi projects onto
ker C along range B. Pi A has rank n - m, so m of its eigenvalues are zero and the other
n - m are those of M = (G V)^-1 G A V, V a basis of ker C and G (n - m x n) a basis of the
left null space of B. Requiring M = L, a chosen (n - m) x (n - m) matrix with eigenvalues in
[-r, r], is *linear* in V: G A V - G V L = 0. This module solves it exactly: every solution V
(a subspace of dimension (n - m) n - (n - m)^2) gives a C = basis of V-perp whose closed loop
has spectral radius max |eig(L)| <= r. The paper optimises C numerically and does not say
which C it kept; here a spec names the rule (``select``) that picks among ``candidates``
random members of the family: ``index`` (the i-th draw), ``min_gain``, ``max_gain`` or
``median_gain`` (by ||K||). With more controls than states (m > n) CB is singular: a clear
DesignError.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import null_space

from hybridkit.errors import quoted

from .base import DesignError, ParameterError, StateFeedback, number

__all__ = ["LinearOGY", "NonlinearOGY", "ogy_candidates"]


def ogy_candidates(A: np.ndarray, B: np.ndarray, radius: float, count: int, seed: int = 0):
    """``count`` manifold matrices C with spectral radius of Pi A equal to ``radius``.

    The free eigenvalues are r and values drawn uniformly in [-r, r].
    """
    n, m = B.shape
    if m > n:
        raise DesignError(f"generalised OGY needs no more controls than states (m = {m} > n = {n}: "
                          "CB is singular); use pole placement or DLQR")
    rank = np.linalg.matrix_rank(B)
    if rank < m:
        raise DesignError(f"generalised OGY: B has rank {rank} < m = {m}, so CB is singular")
    d = n - m
    rng = np.random.default_rng(seed)
    g = null_space(B.T).T                                   # (d, n), g @ B = 0
    out = []
    for _ in range(count):
        eig = np.r_[radius, rng.uniform(-radius, radius, d - 1)] if d > 0 else np.zeros(0)
        lam = np.diag(eig)
        # vec(G A V - G V L) = (I kron GA - L^T kron G) vec(V) = 0 (column-major vec)
        system = np.kron(np.eye(d), g @ A) - np.kron(lam.T, g)
        family = null_space(system)
        for _attempt in range(20):
            v = (family @ rng.normal(size=family.shape[1])).reshape((n, d), order="F")
            if np.linalg.matrix_rank(g @ v) == d:
                break
        else:
            raise DesignError("generalised OGY: no invariant manifold with the requested poles")
        c = null_space(v.T).T                               # (m, n), C V = 0
        out.append(c)
    return out


def _gain(A, B, C):
    cb = C @ B
    if np.linalg.cond(cb) > 1e12:
        raise DesignError("generalised OGY: CB is singular for this manifold")
    return np.linalg.solve(cb, C @ A)


def _check_matrix(value, name: str, shape: tuple | None) -> None:
    """A matrix of finite numbers (of ``shape`` when given); ParameterError otherwise."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        arr = None
    if arr is None or isinstance(value, bool) or arr.ndim != 2 or not np.all(np.isfinite(arr)):
        raise ParameterError(name, f"expected a matrix of finite numbers, got {quoted(value)}")
    if shape is not None and arr.shape != shape:
        raise ParameterError(name, f"expected shape {shape}, got {arr.shape}")


class LinearOGY(StateFeedback):
    """du = -(CB)^-1 CA dx (eq. 30). Parameters: ``radius`` r, ``candidates`` (default 9),
    ``select`` (``index`` | ``min_gain`` | ``max_gain`` | ``median_gain``), ``index``,
    ``seed``; or an explicit ``C`` (m x n)."""

    PARAMETERS = ("radius", "candidates", "select", "index", "seed", "C")
    SELECT = ("index", "min_gain", "max_gain", "median_gain")

    @classmethod
    def check_params(cls, params, n=None, m=None):
        if "C" in params:
            _check_matrix(params["C"], "C", None if n is None or m is None else (m, n))
        number(params, "radius", 0.2, low=0.0, high=1.0)
        count = number(params, "candidates", 9, integer=True, low=1)
        if params.get("select", "index") not in cls.SELECT:
            raise ParameterError("select", f"expected one of {', '.join(cls.SELECT)}, got "
                                 f"{quoted(params['select'])}")
        number(params, "index", 0, integer=True, low=0, high=count)
        number(params, "seed", 0, integer=True, low=0)

    def design(self, A, B):
        if "C" in self.params:
            self.C = np.asarray(self.params["C"], dtype=float)
            self.K = _gain(A, B, self.C)
            self.radius = float(np.max(np.abs(np.linalg.eigvals(A - B @ self.K))))
            return
        radius = float(self.params.get("radius", 0.2))
        count = self.params.get("candidates", 9)
        cs = ogy_candidates(A, B, radius, count, self.params.get("seed", 0))
        gains = [_gain(A, B, c) for c in cs]
        norms = np.array([np.linalg.norm(k) for k in gains])
        rule = self.params.get("select", "index")
        order = np.argsort(norms)
        pick = {"index": self.params.get("index", 0), "min_gain": order[0],
                "max_gain": order[-1], "median_gain": order[len(order) // 2]}
        self.candidates = list(zip(cs, gains))
        self.C, self.K = cs[pick[rule]], gains[pick[rule]]
        rho = float(np.max(np.abs(np.linalg.eigvals(A - B @ self.K))))
        if rho > radius + 1e-6 * max(1.0, np.linalg.norm(A)):
            raise DesignError(f"generalised OGY: achieved radius {rho:.4g} > requested {radius:g}")
        self.radius = rho

    def describe(self):
        out = super().describe()
        out["achieved_radius"] = self.radius
        return out


class NonlinearOGY(LinearOGY):
    """Eq. 33: du(k) = -(CB)^-1 [CA dx(k) + C rho(k-1)], with the last step's modelling error
    rho(k-1) = dx(k) - A dx(k-1) - B du(k-1) and rho(-1) = 0. ``condition_35()`` reports
    ||rho(k+1) - rho(k)|| / ||rho(k)|| per step (the law is effective if it stays below 1)."""

    def reset(self):
        super().reset()
        self.rho = []

    def control(self, k, x):
        dx = x - self.x_star
        if not self.history:
            rho = np.zeros_like(dx)
            self.rho = []
        else:
            x_prev, u_prev = self.history[-1]
            rho = dx - self.A @ (x_prev - self.x_star) - self.B @ (u_prev - self.u_star)
            self.rho.append(rho)
        cb = self.C @ self.B
        du = -np.linalg.solve(cb, self.C @ self.A @ dx + self.C @ rho)
        return self.u_star + du

    def condition_35(self) -> list[float]:
        rho = getattr(self, "rho", [])
        return [float(np.linalg.norm(b - a) / np.linalg.norm(a)) if np.linalg.norm(a) > 0 else 0.0
                for a, b in zip(rho[:-1], rho[1:])]

    def closed_loop_matrix(self):
        return self.A - self.B @ self.K      # its linear part

    def describe(self):
        out = super().describe()
        ratios = self.condition_35()
        if ratios:
            out["condition_35"] = {"ratios": ratios, "satisfied": bool(max(ratios) < 1.0)}
        return out


