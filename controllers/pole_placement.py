"""Pole placement on the linearised Poincare map (paper eq. 26, section 4.1).

Poles spread evenly in [0, r] (``radius``) or given explicitly (``poles``). Distinct poles are
placed with python-control's ``place`` (SciPy's ``place_poles``). ``radius: 0`` asks for
deadbeat control, eight poles at zero, which ``place`` refuses when rank(B) < n; it is solved
here exactly: with rank(B) = n, K = B^+ A gives A - B K = 0; otherwise, in the orthogonal
coordinates where B = [B1; 0], the closed loop [[F11, F12], [A21, A22]] is made nilpotent of
index two by F11 = -A21^+ A22 A21, F12 = -A21^+ A22^2 (which needs A21 of full row rank, i.e.
the pair reachable in two steps).
"""

from __future__ import annotations

import control
import numpy as np

from .base import DesignError, StateFeedback, check_radius, uncontrollable_modes

__all__ = ["PolePlacement", "deadbeat_gain"]


def deadbeat_gain(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """K with A - B K nilpotent of index <= 2 (see the module docstring)."""
    n = A.shape[0]
    u_b, s_b, vt_b = np.linalg.svd(B)
    rank = int(np.sum(s_b > s_b[0] * 1e-10))
    if rank == n:
        return np.linalg.pinv(B) @ A
    t = u_b                                            # orthogonal: t.T @ B = [B1; 0]
    a = t.T @ A @ t
    b1 = (t.T @ B)[:rank]
    a21, a22 = a[rank:, :rank], a[rank:, rank:]
    if np.linalg.matrix_rank(a21) < n - rank:
        raise DesignError(f"deadbeat: the pair (A, B) is not reachable in two steps (rank(B) = "
                          f"{rank}, n = {n}); use a radius > 0")
    a21_pinv = np.linalg.pinv(a21)
    f11 = -a21_pinv @ a22 @ a21
    f12 = -a21_pinv @ a22 @ a22
    top = np.hstack((a[:rank, :rank] - f11, a[:rank, rank:] - f12))
    k_t = np.linalg.lstsq(b1, top, rcond=None)[0]      # b1 K' = top (minimum norm)
    return k_t @ t.T


class PolePlacement(StateFeedback):
    """u = u* - K dx with eig(A - B K) at the requested poles.

    Parameters: ``radius`` r (poles evenly spread in [0, r]) or ``poles`` (a list).
    """

    def design(self, A, B):
        n = A.shape[0]
        poles = self.params.get("poles")
        if poles is None:
            radius = float(self.params.get("radius", 0.2))
            if radius < 0 or radius >= 1:
                raise DesignError(f"radius: expected 0 <= r < 1, got {radius:g}")
            poles = np.linspace(0.0, radius, n)
        poles = np.sort(np.asarray(poles, dtype=float))
        if len(poles) != n:
            raise DesignError(f"poles: expected {n}, got {len(poles)}")
        bad = uncontrollable_modes(A, B)
        if bad:
            raise DesignError("the linearised map is not controllable: PBH rank of "
                              f"[A - lambda I, B] < n at lambda = {', '.join(f'{b:.4g}' for b in bad)}")
        self.poles = poles
        if np.all(poles == 0.0):
            self.K = deadbeat_gain(A, B)
            closed = A - B @ self.K
            if np.linalg.norm(np.linalg.matrix_power(closed, n)) > 1e-8 * max(1.0, np.linalg.norm(A)) ** n:
                raise DesignError("deadbeat design failed: (A - B K)^n is not zero")
            return
        try:
            self.K = np.asarray(control.place(A, B, poles))
        except ValueError as exc:
            raise DesignError(f"pole placement failed: {exc}") from None
        check_radius(self, float(np.max(np.abs(poles))), tol=1e-6)
