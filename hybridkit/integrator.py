"""scipy's DOP853 with less Python per step (DESIGN.md section 7), bit for bit the same.

Every phase of a step is integrated by the explicit Runge-Kutta method of order 8 (DOP853)
at rtol = atol = 1e-11: about 50 steps of 12 stages per step of the robot. scipy's
``DOP853`` spends about as long around the stages as the right-hand side (a few Pinocchio
microseconds) takes: each evaluation goes through two wrappers and each stage slices its
stage array anew. :class:`LeanDOP853` keeps scipy's method, coefficients, step-size control
and dense output and only reorganises that bookkeeping (views built once, the right-hand
side called directly), so its steps, states and events equal ``DOP853``'s to the last bit
(tests/test_integrator.py).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import DOP853

__all__ = ["LeanDOP853"]

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10
"""scipy's step-size controller (scipy/integrate/_ivp/rk.py): safety factor, least and
largest change of the step size per step."""


class LeanDOP853(DOP853):
    """``scipy.integrate.DOP853`` with a leaner :meth:`_step_impl` (same arithmetic).

    ``fun(t, y)`` must return a new float ndarray of shape (n,) (not a buffer it reuses):
    unlike scipy's it is not passed through ``np.asarray``. Scalar (non-vectorised) use only.
    """

    def __init__(self, fun, t0, y0, t_bound, **options):
        super().__init__(fun, t0, y0, t_bound, **options)
        self._rhs = fun
        k = self.K
        self._stages = [(k[:s].T, a[:s], c)
                        for s, (a, c) in enumerate(zip(self.A[1:], self.C[1:]), start=1)]
        self._solution_stages = k[:-1].T
        self._all_stages = k.T

    def _step_impl(self):
        t, y = self.t, self.y
        rhs, k, stages = self._rhs, self.K, self._stages
        weights, e5, e3 = self.B, self.E5, self.E3
        direction, t_bound, rtol, atol = self.direction, self.t_bound, self.rtol, self.atol
        exponent = self.error_exponent
        dot = np.dot
        min_step = 10 * np.abs(np.nextafter(t, direction * np.inf) - t)
        if self.h_abs > self.max_step:
            h_abs = self.max_step
        elif self.h_abs < min_step:
            h_abs = min_step
        else:
            h_abs = self.h_abs
        abs_y = np.abs(y)
        step_rejected = False
        while True:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP
            h = h_abs * direction
            t_new = t + h
            if direction * (t_new - t_bound) > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = np.abs(h)
            k[0] = self.f                                   # scipy's rk_step
            for s, (stages_t, a, c) in enumerate(stages, start=1):
                k[s] = rhs(t + c * h, y + dot(stages_t, a) * h)
            y_new = y + h * dot(self._solution_stages, weights)
            f_new = rhs(t + h, y_new)
            k[-1] = f_new
            scale = atol + np.maximum(abs_y, np.abs(y_new)) * rtol
            err5 = dot(self._all_stages, e5) / scale        # DOP853._estimate_error_norm
            err3 = dot(self._all_stages, e3) / scale
            err5_norm_2 = math.sqrt(err5.dot(err5)) ** 2
            err3_norm_2 = math.sqrt(err3.dot(err3)) ** 2
            if err5_norm_2 == 0 and err3_norm_2 == 0:
                error_norm = 0.0
            else:
                denom = err5_norm_2 + 0.01 * err3_norm_2
                error_norm = np.abs(h) * err5_norm_2 / np.sqrt(denom * len(scale))
            if error_norm < 1:
                factor = MAX_FACTOR if error_norm == 0 else \
                    min(MAX_FACTOR, SAFETY * error_norm ** exponent)
                if step_rejected:
                    factor = min(1, factor)
                h_abs *= factor
                break
            h_abs *= max(MIN_FACTOR, SAFETY * error_norm ** exponent)
            step_rejected = True
        self.h_previous = h
        self.y_old = y
        self.t = t_new
        self.y = y_new
        self.h_abs = h_abs
        self.f = f_new
        return True, None
