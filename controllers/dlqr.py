"""Discrete LQR on the linearised Poincare map (paper eq. 27), by python-control's ``dlqr``."""

from __future__ import annotations

import control
import numpy as np

from hybridkit.errors import quoted

from .base import DesignError, ParameterError, StateFeedback

__all__ = ["DLQR"]


def _weight(value, size: int | None, name: str, *, positive: bool) -> np.ndarray:
    """A scalar (times identity), a diagonal (list) or a full symmetric matrix of finite
    numbers, positive semi-definite (Q) or positive definite (``positive``: R); ``size`` None
    leaves the size unchecked. ParameterError otherwise."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        arr = None
    if arr is None or isinstance(value, bool) or arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ParameterError(name, f"expected finite numbers (a number, a list of diagonal "
                             f"entries or a matrix), got {quoted(value)}")
    if arr.ndim == 0:
        matrix = float(arr) * np.eye(size or 1)
    elif arr.ndim == 1 and size in (None, len(arr)):
        matrix = np.diag(arr)
    elif arr.ndim == 2 and arr.shape[0] == arr.shape[1] and size in (None, len(arr)):
        matrix = arr
    else:
        n = size or "n"
        raise ParameterError(name, f"expected a number, {n} diagonal entries or a {n}x{n} "
                             f"matrix, got shape {arr.shape}")
    if not np.allclose(matrix, matrix.T):
        raise ParameterError(name, "expected a symmetric matrix")
    least = float(np.linalg.eigvalsh(matrix).min())
    if positive and not least > 0:
        raise ParameterError(name, f"expected positive weights (positive definite), got least "
                             f"eigenvalue {least:g}")
    if not positive and least < -1e-12 * max(1.0, float(np.abs(matrix).max())):
        raise ParameterError(name, f"expected non-negative weights (positive semi-definite), "
                             f"got least eigenvalue {least:g}")
    return matrix


class DLQR(StateFeedback):
    """u = u* - K dx minimising sum dx' Q dx + du' R du. Parameters: ``Q`` (finite,
    non-negative), ``R`` (finite, positive)."""

    PARAMETERS = ("Q", "R")

    @classmethod
    def check_params(cls, params, n=None, m=None):
        _weight(params.get("Q", 1.0), n, "Q", positive=False)
        _weight(params.get("R", 1e-4), m, "R", positive=True)

    def design(self, A, B):
        n, m = B.shape
        q = _weight(self.params.get("Q", 1.0), n, "Q", positive=False)
        r = _weight(self.params.get("R", 1e-4), m, "R", positive=True)
        try:
            k, s, e = control.dlqr(A, B, q, r)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise DesignError(f"dlqr failed: {exc}") from None
        self.K, self.S, self.E = np.asarray(k), np.asarray(s), np.asarray(e)
        if np.max(np.abs(np.linalg.eigvals(A - B @ self.K))) >= 1.0:
            raise DesignError("dlqr: the closed loop is not stable")
