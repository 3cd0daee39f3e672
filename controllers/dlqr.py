"""Discrete LQR on the linearised Poincare map (paper eq. 27), by python-control's ``dlqr``."""

from __future__ import annotations

import control
import numpy as np

from .base import DesignError, StateFeedback

__all__ = ["DLQR"]


def _weight(value, size: int, name: str) -> np.ndarray:
    """A scalar (times identity), a diagonal (list) or a full matrix."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        return float(arr) * np.eye(size)
    if arr.ndim == 1 and len(arr) == size:
        return np.diag(arr)
    if arr.shape == (size, size):
        return arr
    raise DesignError(f"{name}: expected a number, {size} diagonal entries or a {size}x{size} "
                      f"matrix, got shape {arr.shape}")


class DLQR(StateFeedback):
    """u = u* - K dx minimising sum dx' Q dx + du' R du. Parameters: ``Q``, ``R``."""

    def design(self, A, B):
        n, m = B.shape
        q = _weight(self.params.get("Q", 1.0), n, "Q")
        r = _weight(self.params.get("R", 1e-4), m, "R")
        try:
            k, s, e = control.dlqr(A, B, q, r)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise DesignError(f"dlqr failed: {exc}") from None
        self.K, self.S, self.E = np.asarray(k), np.asarray(s), np.asarray(e)
        if np.max(np.abs(np.linalg.eigvals(A - B @ self.K))) >= 1.0:
            raise DesignError("dlqr: the closed loop is not stable")
