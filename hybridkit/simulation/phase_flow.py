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
    """

    y: np.ndarray
    dy: np.ndarray
    samples: tuple
    variation: np.ndarray
    dvariation: np.ndarray


def phase_flow(dyn: ModeDynamics, y0: np.ndarray, torques: np.ndarray, dt: float | None,
               duration: float, *, fractions=(), rtol: float = 1e-11,
               atol: float = 1e-11) -> PhaseFlow:
    """Integrate one mode for ``duration`` s from y0 with ``torques`` (intervals, motors)."""
    nq = dyn.nq
    n_int, n_m = torques.shape
    ny, nu = 2 * nq, n_int * n_m
    nz = ny + nu + 1
    rows = dyn.motor_matrix.T
    phi = np.zeros((ny, ny + nu))
    phi[:, :ny] = np.eye(ny)
    y = np.asarray(y0, dtype=float).copy()
    bounds = [0.0] + [k * dt for k in range(1, n_int) if dt is not None and k * dt < duration]
    bounds.append(duration)
    sample_times = sorted((s * duration, s) for s in fractions)
    samples = {}
    variation = np.zeros((n_int, n_m))
    dvariation = np.zeros((n_int, n_m, nz))
    for i in range(len(bounds) - 1):
        cols = slice(ny + i * n_m, ny + (i + 1) * n_m)
        tau = dyn.motor_matrix @ torques[i]
        shape = phi.shape
        t0, t1 = bounds[i], bounds[i + 1]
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
                variation[i, m] += abs(theta - last_theta[m])
                dvariation[i, m, :ny + nu] += sign * (dtheta - last_dtheta[m])
                last_theta[m], last_dtheta[m] = theta, dtheta
            z_old = z_new.copy()
        y = solver.y[:ny].copy()
        phi = solver.y[ny:].reshape(shape).copy()
        theta_end, dtheta_end = rows @ y[:nq], rows @ phi[:nq]
        sign = np.sign(theta_end - last_theta)
        variation[i] += np.abs(theta_end - last_theta)
        dvariation[i, :, :ny + nu] += sign[:, None] * (dtheta_end - last_dtheta)
        if i == len(bounds) - 2:                     # only the last piece grows with T
            dvariation[i, :, -1] += sign * (rows @ y[nq:])
    f_end = dyn.rhs(y, dyn.motor_matrix @ torques[len(bounds) - 2])
    dy = np.column_stack((phi, f_end))
    out_samples = []
    for _, s in sample_times:
        zz = samples[s]
        ys = zz[:ny]
        ps = zz[ny:].reshape(phi.shape)
        k = max(j for j in range(len(bounds) - 1) if bounds[j] <= s * duration) \
            if len(bounds) > 2 else 0
        f_s = dyn.rhs(ys, dyn.motor_matrix @ torques[k])
        out_samples.append((ys, np.column_stack((ps, s * f_s))))
    return PhaseFlow(y, dy, tuple(out_samples), variation, dvariation)
