"""scipy's DOP853 with less Python per step (DESIGN.md section 7), bit for bit the same.

Every phase of a step is integrated by the explicit Runge-Kutta method of order 8 (DOP853)
at rtol = atol = 1e-11: about 50 steps of 12 stages per step of the robot. scipy's
``DOP853`` spends about as long around the stages as the right-hand side (a few Pinocchio
microseconds) takes: each evaluation goes through two wrappers, each stage slices its stage
array anew and allocates three temporaries, and the dense output is reached through two more
layers. :class:`LeanDOP853` keeps scipy's method, coefficients, initial step, step-size
control and dense output and only reorganises that bookkeeping (views built once, stage
states in one buffer, a right-hand side that may write its result in place), so its steps,
states and dense output equal ``DOP853``'s to the last bit (tests/test_integrator.py).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import DOP853
from scipy.integrate._ivp.common import (
    select_initial_step,
    validate_first_step,
    validate_max_step,
    validate_tol,
)

__all__ = ["DenseStep", "LeanDOP853"]

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10
"""scipy's step-size controller (scipy/integrate/_ivp/rk.py): safety factor, least and
largest change of the step size per step."""

TOO_SMALL_STEP = "Required step size is less than spacing between numbers."
"""scipy's message when the step size falls below ten spacings of the time."""
NAN_STEP = "the step size is not a number (the right-hand side overflowed)"
"""The message when it is NaN (a start whose derivative is not finite): scipy's loop of
rejected steps never ends then."""


class LeanDOP853:
    """``scipy.integrate.DOP853`` step for step, with less Python around the stages.

    The interface is the part of scipy's ``OdeSolver`` the project uses: :meth:`step`,
    :meth:`dense_output` and the attributes ``t, y, t_old, y_old, f, status, t_bound``.

    Parameters
    ----------
    fun : callable
        ``fun(t, y) -> dy/dt``, a new float ndarray of shape (n,) (not a buffer it reuses;
        unlike scipy's it is not passed through ``np.asarray``), or with ``in_place=True``
        ``fun(t, y, out) -> None`` writing dy/dt into ``out`` (shape (n,)). ``fun`` is handed
        the solver's stage buffer as ``y`` (overwritten by the next stage): it must not keep
        it. The last evaluation of an accepted :meth:`step` is at ``(t, y)`` of the new state
        (DOP853's first-same-as-last stage), so workspaces the right-hand side fills
        (Pinocchio ``data``) describe that state until the next :meth:`step` or
        :meth:`dense_output`.
    t0, y0, t_bound
        Start time, start state (shape (n,), not modified) and end of the interval.
    rtol, atol, max_step, first_step
        As scipy's (scalar ``rtol``).
    """

    n_stages = DOP853.n_stages
    A, B, C, E3, E5, D = DOP853.A, DOP853.B, DOP853.C, DOP853.E3, DOP853.E5, DOP853.D
    A_EXTRA, C_EXTRA = DOP853.A_EXTRA, DOP853.C_EXTRA
    TOO_SMALL_STEP = TOO_SMALL_STEP

    def __init__(self, fun, t0, y0, t_bound, *, rtol=1e-3, atol=1e-6, max_step=np.inf,
                 first_step=None, in_place=False):
        y0 = np.asarray(y0)
        if y0.ndim != 1 or np.iscomplexobj(y0):
            raise ValueError(f"y0: expected a real 1-d array, got shape {y0.shape}, "
                             f"dtype {y0.dtype}")
        y0 = y0.astype(float, copy=False)
        if not np.isfinite(y0).all():
            raise ValueError("All components of the initial state `y0` must be finite.")
        n = self.n = y0.size
        if in_place:
            into = fun

            def fun(t, y):                               # a new array, for the start only
                out = np.empty(n)
                into(t, y, out)
                return out
        else:
            def into(t, y, out):
                out[:] = fun(t, y)
        self._into = into
        self.t_old = None
        self.t, self.y, self.t_bound = t0, y0, t_bound
        self.direction = np.sign(t_bound - t0) if t_bound != t0 else 1
        self._sign = float(self.direction)               # the step loop's arithmetic in floats
        self.status = "running"
        self.y_old = None
        self.max_step = validate_max_step(max_step)
        self.rtol, self.atol = validate_tol(rtol, atol, n)
        self.f = fun(t0, y0)
        if first_step is None:
            self.h_abs = select_initial_step(fun, t0, y0, t_bound, max_step, self.f,
                                             self.direction, DOP853.error_estimator_order,
                                             self.rtol, self.atol)
        else:
            self.h_abs = validate_first_step(first_step, t0, t_bound)
        self.error_exponent = -1 / (DOP853.error_estimator_order + 1)
        self.h_previous = None
        k_ext = self.K_extended = np.empty((16, n))      # scipy's stage storage, K = first 13
        k = self.K = k_ext[:self.n_stages + 1]
        self._stages = [(k[:s].T, a[:s], c, k[s])             # c as a float: cheaper t + c h
                        for s, (a, c) in enumerate(zip(self.A[1:], self.C[1:].tolist()), start=1)]
        self._extra_stages = [(k_ext[:s].T, a[:s], c, k_ext[s])
                              for s, (a, c) in enumerate(zip(self.A_EXTRA, self.C_EXTRA.tolist()),
                                                         start=self.n_stages + 1)]
        self._solution_stages = k[:-1].T
        self._all_stages = k.T
        self._stage_y = np.empty(n)                      # the state a stage is evaluated at
        self._h_array, self._rtol_array = np.empty(()), np.asarray(self.rtol, dtype=float)
        self._abs_y = self._abs_y_of = None              # |y| of the accepted state y

    def step(self):
        """One accepted step (scipy's ``OdeSolver.step``): returns None or a failure message."""
        if self.status != "running":
            raise RuntimeError("Attempt to step on a failed or finished solver.")
        if self.n == 0 or self.t == self.t_bound:
            self.t_old = self.t
            self.t = self.t_bound
            self.status = "finished"
            return None
        t = self.t
        success, message = self._step_impl()
        if not success:
            self.status = "failed"
        else:
            self.t_old = t
            if self.direction * (self.t - self.t_bound) >= 0:
                self.status = "finished"
        return message

    def _step_impl(self):
        t, y = self.t, self.y
        into, k, stages, stage_y = self._into, self.K, self._stages, self._stage_y
        weights, e5, e3 = self.B, self.E5, self.E3
        direction, t_bound, atol = self._sign, self.t_bound, self.atol
        exponent = self.error_exponent
        dot, multiply, add, absolute, maximum = np.dot, np.multiply, np.add, np.abs, np.maximum
        h_array, rtol_array = self._h_array, self._rtol_array   # 0-d: cheaper ufunc operands
        min_step = 10 * abs(math.nextafter(t, direction * math.inf) - t)
        if self.h_abs > self.max_step:
            h_abs = self.max_step
        elif self.h_abs < min_step:
            h_abs = min_step
        else:
            h_abs = self.h_abs
        abs_y = self._abs_y if self._abs_y_of is y else absolute(y)
        f_new = k[-1]
        step_rejected = False
        while True:
            if h_abs < min_step:
                return False, TOO_SMALL_STEP
            if h_abs != h_abs:
                return False, NAN_STEP
            h = h_abs * direction
            t_new = t + h
            if direction * (t_new - t_bound) > 0:
                t_new = t_bound
            h = t_new - t
            h_abs = abs(h)
            h_array[()] = h
            k[0] = self.f                                   # scipy's rk_step
            for stages_t, a, c, row in stages:              # y + dot(K[:s].T, a) * h
                dot(stages_t, a, out=stage_y)
                multiply(stage_y, h_array, out=stage_y)
                add(y, stage_y, out=stage_y)
                into(t + c * h, stage_y, row)
            dot(self._solution_stages, weights, out=stage_y)
            multiply(stage_y, h_array, out=stage_y)         # y + h * dot(K[:-1].T, B)
            y_new = y + stage_y
            into(t + h, y_new, f_new)
            abs_y_new = absolute(y_new)
            scale = maximum(abs_y, abs_y_new)
            multiply(scale, rtol_array, out=scale)
            add(atol, scale, out=scale)                     # atol + max(|y|, |y_new|) * rtol
            err5 = dot(self._all_stages, e5) / scale        # DOP853._estimate_error_norm
            err3 = dot(self._all_stages, e3) / scale
            err5_norm_2 = math.sqrt(err5.dot(err5)) ** 2
            err3_norm_2 = math.sqrt(err3.dot(err3)) ** 2
            if err5_norm_2 == 0 and err3_norm_2 == 0:
                error_norm = 0.0
            else:
                denom = err5_norm_2 + 0.01 * err3_norm_2
                error_norm = abs(h) * err5_norm_2 / math.sqrt(denom * len(scale))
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
        self._abs_y, self._abs_y_of = abs_y_new, y_new
        self.h_abs = h_abs
        self.f = f_new.copy()
        return True, None

    def dense_output(self) -> DenseStep:
        """The interpolant of the last step (scipy's ``Dop853DenseOutput``, same values)."""
        if self.t_old is None:
            raise RuntimeError("Dense output is available after a successful step was made.")
        if self.n == 0 or self.t == self.t_old:
            return DenseStep(self.t_old, self.t, self.y, np.zeros((7, self.n)))
        into, stage_y, y_old, h = self._into, self._stage_y, self.y_old, self.h_previous
        t_old, h_array = self.t_old, self._h_array
        h_array[()] = h
        dot, multiply, add = np.dot, np.multiply, np.add
        for stages_t, a, c, row in self._extra_stages:   # scipy's _dense_output_impl
            dot(stages_t, a, out=stage_y)
            multiply(stage_y, h_array, out=stage_y)
            add(y_old, stage_y, out=stage_y)
            into(t_old + c * h, stage_y, row)
        f = np.empty((7, self.n))
        f_old = self.K[0]
        delta_y = self.y - y_old
        f[0] = delta_y
        f[1] = h * f_old - delta_y
        f[2] = 2 * delta_y - h * (self.f + f_old)
        f[3:] = h * np.dot(self.D, self.K_extended)
        return DenseStep(t_old, self.t, y_old, f)


class DenseStep:
    """DOP853's interpolant over one step, ``y(t)`` for a scalar ``t`` (scipy's arithmetic).

    ``y(t) = y_old + x (F_0 + (1 - x) (F_1 + x (F_2 + (1 - x) (F_3 + ...))))`` with
    x = (t - t_old) / (t_new - t_old), evaluated in scipy's order of operations.
    """

    __slots__ = ("F", "_columns", "_nested", "h", "t", "t_old", "y_old")

    def __init__(self, t_old, t, y_old, F):
        self.t_old, self.t, self.h = t_old, t, t - t_old
        self.F, self.y_old = F, y_old
        self._nested = tuple(F[::-1][1:])
        self._columns = None                             # F's columns and y_old as floats

    def __call__(self, t) -> np.ndarray:
        """The state at time ``t`` (float), a new array of shape (n,)."""
        if self.h == 0:
            return self.y_old.copy()
        x = (t - self.t_old) / self.h
        x_bar = 1 - x
        y = self.F[-1] * x                                 # scipy: 0 + F_6, then * x
        odd = True
        for f in self._nested:
            y += f
            y *= x_bar if odd else x
            odd = not odd
        y += self.y_old
        return y

    def component(self, t, index: int) -> float:
        """Component ``index`` of ``y(t)``, the same float as ``self(t)[index]``."""
        return self.combination(t, ((index, 1.0),))

    def combination(self, t, terms) -> float:
        """sum c y_j(t) over ``terms`` = ((j, c), ...), in their order, in Python floats.

        Each y_j(t) is the float ``self(t)[j]`` (scipy's nested order of operations, unrolled
        for DOP853's seven coefficients); the sum is rounded term by term, so it equals a
        dot product ``c @ self(t)`` bit for bit when at most two c are non-zero, each +-1
        (exact products), and to rounding otherwise.
        """
        if self.h == 0:
            return sum(c * float(self.y_old[j]) for j, c in terms)
        columns = self._columns
        if columns is None:
            columns = self._columns = (self.F[::-1].T.tolist(), self.y_old.tolist())
        x = (t - self.t_old) / self.h
        x_bar = 1 - x
        total = 0.0
        for j, c in terms:
            f6, f5, f4, f3, f2, f1, f0 = columns[0][j]
            y = ((f6 * x + f5) * x_bar + f4) * x + f3
            y = ((y * x_bar + f2) * x + f1) * x_bar + f0
            total += c * (y * x + columns[1][j])
        return total
