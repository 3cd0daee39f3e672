"""One mode's flow over a given duration, with its sensitivities (the shooting building block).

:func:`phase_flow` integrates y = [q, v] together with Phi = dy/d(y0, u) for a fixed phase
duration T under piecewise-constant torques (intervals of fixed length from the phase start,
the last one holding), and returns, with exact first derivatives with respect to y0, the
phase's torques and T:

- the end state y(T);
- samples y(s T) at given fractions s (path constraints such as foot clearance);
- for each interval and motor the total variation V = integral |theta_dot| dt of the motor's
  coordinate theta = c . q, so that the work of eq. 14 is W = sum |u| V. V is summed between
  the zeros of theta_dot, located on the dense output; its derivative follows from Phi at
  those zeros (theta is stationary there, so their motion does not contribute).

With ``offset`` the flow is a shooting segment that starts ``offset`` s into the phase: the
torque intervals are still the phase's, counted from its start, and the derivatives with
respect to the offset (the segment's duration held) come back too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import SimulationError
from .dynamics import ModeDynamics
from .integrator import LeanDOP853

__all__ = ["PhaseFlow", "phase_flow"]


@dataclass(frozen=True)
class PhaseFlow:
    """Result of :func:`phase_flow`. Jacobians are with respect to z = (y0, u_phase, T).

    ``y`` (2 nq,) end state and ``dy`` (2 nq, nz); ``samples`` list of (y_s, dy_s);
    ``variation`` (intervals, motors) and ``dvariation`` (intervals, motors, nz).
    With an ``offset`` (a segment starting inside the phase, :func:`phase_flow`):
    ``dy_offset`` (2 nq,), ``samples_offset`` ((2 nq,) per sample) and
    ``dvariation_offset`` (intervals, motors), the derivatives with respect to the offset at
    fixed y0, torques and duration; None otherwise.
    """

    y: np.ndarray
    dy: np.ndarray
    samples: tuple
    variation: np.ndarray
    dvariation: np.ndarray
    dy_offset: np.ndarray | None = None
    samples_offset: tuple | None = None
    dvariation_offset: np.ndarray | None = None


def phase_flow(dyn: ModeDynamics, y0: np.ndarray, torques: np.ndarray, dt: float | None,
               duration: float, *, fractions=(), rtol: float = 1e-11,
               atol: float = 1e-11, offset: float | None = None) -> PhaseFlow:
    """Integrate one mode for ``duration`` s from y0 with ``torques`` (intervals, motors).

    ``offset`` (s): the flow starts that far into the phase, whose interval i (of ``dt``)
    runs from i dt (the last one holding); times and ``fractions`` are the segment's own.
    Its derivatives: moving the start by da at fixed local times is the non-autonomous
    flow's dy(t)/da = f(y(t), t) - Phi(t) f(y0, 0) (Phi = dy/dy0), so ``dy_offset`` and
    ``samples_offset`` are that; a motor's variation moves by -dV/dy0 f(y0) plus its rate
    |theta_dot| at the segment's end, minus it at its start (which does not move)."""
    nq = dyn.nq
    n_int, n_m = torques.shape
    ny, nu = 2 * nq, n_int * n_m
    nz = ny + nu + 1
    rows = dyn.motor_matrix.T
    phi = np.zeros((ny, ny + nu))
    phi[:, :ny] = np.eye(ny)
    y = np.asarray(y0, dtype=float).copy()
    if offset is None:
        first = 0                                    # interval the flow starts in
        bounds = [0.0] + [k * dt for k in range(1, n_int) if dt is not None and k * dt < duration]
    else:
        first = 0 if dt is None else sum(1 for k in range(1, n_int) if k * dt <= offset)
        bounds = [0.0] + [k * dt - offset for k in range(first + 1, n_int)
                          if dt is not None and k * dt - offset < duration]
    bounds.append(duration)
    first_sign = np.full(n_m, np.nan)               # sign of each motor's first increment
    sample_times = sorted((s * duration, s) for s in fractions)
    samples = {}
    variation = np.zeros((n_int, n_m))
    dvariation = np.zeros((n_int, n_m, nz))
    for piece in range(len(bounds) - 1):
        i = first + piece                            # the phase's interval
        cols = slice(ny + i * n_m, ny + (i + 1) * n_m)
        tau = dyn.motor_matrix @ torques[i]
        shape = phi.shape
        t0, t1 = bounds[piece], bounds[piece + 1]
        if t1 <= t0:
            continue
        rhs = dyn.variational_flow(tau, shape, cols)
        solver = LeanDOP853(rhs, t0, np.concatenate((y, phi.ravel())), t1, rtol=rtol, atol=atol)
        z_old = solver.y.copy()
        theta_start = rows @ y[:nq]
        dtheta_start = rows @ phi[:nq]
        last_theta, last_dtheta = theta_start.copy(), dtheta_start.copy()
        while solver.status == "running":
            t_old = solver.t
            solver.step()
            if solver.status == "failed" or not np.all(np.isfinite(solver.y)):
                raise SimulationError(f"mode '{dyn.mode.name}': sensitivity integration failed")
            z_new = solver.y
            dense = None
            for t_s, s in sample_times:
                if t_old < t_s <= solver.t or (t_s == t0 == t_old):
                    dense = dense or solver.dense_output()
                    samples[s] = dense(t_s)
            rate_old, rate_new = rows @ z_old[nq:ny], rows @ z_new[nq:ny]
            for m in np.flatnonzero(rate_old * rate_new < 0.0):
                dense = dense or solver.dense_output()
                t_zero = brentq(lambda s_, m=m: rows[m] @ dense(s_)[nq:ny], t_old, solver.t,
                                xtol=1e-14)
                zz = dense(t_zero)
                theta = rows[m] @ zz[:nq]
                dtheta = rows[m] @ zz[ny:].reshape(shape)[:nq]
                sign = np.sign(theta - last_theta[m])
                if piece == 0 and np.isnan(first_sign[m]):
                    first_sign[m] = sign
                variation[i, m] += abs(theta - last_theta[m])
                dvariation[i, m, :ny + nu] += sign * (dtheta - last_dtheta[m])
                last_theta[m], last_dtheta[m] = theta, dtheta
            z_old = z_new.copy()
        y = solver.y[:ny].copy()
        phi = solver.y[ny:].reshape(shape).copy()
        theta_end, dtheta_end = rows @ y[:nq], rows @ phi[:nq]
        sign = np.sign(theta_end - last_theta)
        if piece == 0:
            first_sign = np.where(np.isnan(first_sign), sign, first_sign)
        variation[i] += np.abs(theta_end - last_theta)
        dvariation[i, :, :ny + nu] += sign[:, None] * (dtheta_end - last_dtheta)
        if piece == len(bounds) - 2:                 # only the last piece grows with T
            dvariation[i, :, -1] += sign * (rows @ y[nq:])
    f_end = dyn.rhs(y, dyn.motor_matrix @ torques[first + len(bounds) - 2])
    dy = np.column_stack((phi, f_end))
    out_samples, rates = [], []
    for _, s in sample_times:
        zz = samples[s]
        ys = zz[:ny]
        ps = zz[ny:].reshape(phi.shape)
        k = max(j for j in range(len(bounds) - 1) if bounds[j] <= s * duration) \
            if len(bounds) > 2 else 0
        f_s = dyn.rhs(ys, dyn.motor_matrix @ torques[first + k])
        out_samples.append((ys, np.column_stack((ps, s * f_s))))
        rates.append(f_s)
    if offset is None:
        return PhaseFlow(y, dy, tuple(out_samples), variation, dvariation)
    f_0 = dyn.rhs(np.asarray(y0, dtype=float), dyn.motor_matrix @ torques[first])
    samples_offset = tuple(f_s - d[:, :ny] @ f_0 for (_, d), f_s in zip(out_samples, rates))
    dvariation_offset = -dvariation[:, :, :ny] @ f_0 + dvariation[:, :, -1]
    dvariation_offset[first] -= np.nan_to_num(first_sign) * (rows @ f_0[:nq])
    return PhaseFlow(y, dy, tuple(out_samples), variation, dvariation,
                     f_end - phi[:, :ny] @ f_0, samples_offset, dvariation_offset)
