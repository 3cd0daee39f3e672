"""One mode's flow under its control law, with sensitivities (the shooting block of issue 30).

:func:`law_phase_flow` is :func:`~hybridkit.simulation.phase_flow.phase_flow` for a mode
whose law acts on the orbit: each motor applies tau_m = clip(u_m + tau_law(q, v, t), +-effort)
(t the time in the mode, u the active interval's step-to-step torque), so the torque moves
with the state. Its derivatives are taken with respect to z = (y0, u_phase, p, T), p the
law's parameters declared as controls (set on the dynamics by the caller,
:meth:`~hybridkit.simulation.dynamics.ModeDynamics.set_law_parameters`), and it returns,
besides the end state and the samples,

- ``work`` per interval and motor, W = integral |tau_m theta_dot_m| dt (the work of eq. 14
  under a law: LAW_WORK_NODES-point Gauss-Legendre on each integrator step's dense output,
  the simulator's rule, on this flow's own steps and split where a motor's power changes
  sign, which the simulator's is not), and
- ``torque_squares``, integral tau_m^2 dt over each interval,

with their exact derivatives: those of the quadratures from the sensitivities at the nodes,
d|p|/dz = sign(p) (dtau/dz theta_dot + tau dtheta_dot/dz), and the end's integrand for T.
The sign changes are found at the nodes and the step's ends: two of them closer together
than the nodes, inside one integrator step, are missed, and the work there is the unsplit
quadrature of |p| (off by about the dip's area). A motor whose torque is zero all along has
the kink of |u| at u = 0, as W = |u| V of constant torques does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ..errors import SimulationError
from .dynamics import ModeDynamics
from .integrator import LeanDOP853
from .simulate import LAW_WORK_NODES

__all__ = ["LawPhaseFlow", "law_phase_flow", "law_torque_gradient", "law_torque_rate"]

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(LAW_WORK_NODES)


@dataclass(frozen=True)
class LawPhaseFlow:
    """Result of :func:`law_phase_flow`; Jacobians are with respect to z = (y0, u_phase, p,
    T) (ny + intervals * motors + parameters + 1 columns).

    ``y``, ``dy``, ``samples`` as :class:`~hybridkit.simulation.phase_flow.PhaseFlow`;
    ``work`` and ``torque_squares`` (intervals, motors), J and N^2 m^2 s, with ``dwork`` and
    ``dtorque_squares`` (intervals, motors, nz)."""

    y: np.ndarray
    dy: np.ndarray
    samples: tuple
    work: np.ndarray
    dwork: np.ndarray
    torque_squares: np.ndarray
    dtorque_squares: np.ndarray
    dy_offset = None                                 # one shooting segment per law phase
    samples_offset = None


def law_torque_gradient(dyn: ModeDynamics, u_motors: np.ndarray, y: np.ndarray,
                        dy: np.ndarray, t: float, du: np.ndarray, dp: np.ndarray | None,
                        dt: np.ndarray | None = None):
    """(motor torques under the law at state y, t s into the mode, and their derivative
    (motors, nz)) given dy/dz (2 nq, nz), the step-to-step torques' du/dz (motors, nz), the
    parameters' dp/dz (parameters, nz; None without) and the mode time's dt/dz (None: it does
    not move). A clipped motor's torque is its effort, which does not move."""
    nq = dyn.nq
    q, v = y[:nq], y[nq:]
    tau_law, (dq_law, dv_law, dt_law), dtau_dp = dyn.law.linearization(q, v, t, dp is not None)
    torques, inside = dyn.clipped(u_motors + tau_law)
    dtorque = du + dq_law @ dy[:nq] + dv_law @ dy[nq:]
    if dp is not None:
        dtorque = dtorque + dtau_dp @ dp
    if dt is not None:
        dtorque = dtorque + np.outer(dt_law, dt)
    return torques, inside[:, None] * dtorque


def law_torque_rate(dyn: ModeDynamics, u_motors: np.ndarray, y: np.ndarray, t: float,
                    dy: np.ndarray, du: np.ndarray, offsets: np.ndarray, dp: np.ndarray | None,
                    dt: np.ndarray):
    """(tau_dot, d tau_dot/dz): the rate of the motor torques under the law along the flow,

        tau_dot = D (dtau_law/dq v + dtau_law/dv a + dtau_law/dt),

    D the motors inside their efforts (a clipped motor's torque holds), a the mode's
    acceleration under those torques, at state y, t s into the mode, the step-to-step
    torques u_motors, the law's parameters at ``offsets``; with dy/dz, du/dz and dt/dz as
    :func:`law_torque_gradient` and dp/dz (None without parameters). The derivative is by
    central differences of tau_dot in (y, u, t, p) (relative step 1e-6), since it needs the
    law's second derivatives, as :meth:`~hybridkit.simulation.kinematics.Kinematics.release_rate`
    takes the dynamics' by differences."""
    nq, ny, n_m = dyn.nq, len(y), len(u_motors)
    motors = dyn.motor_matrix
    base = dyn.mode.law

    def rate(point, law):
        q, v, uu, tt = point[:nq], point[nq:ny], point[ny:ny + n_m], point[ny + n_m]
        tau_law, (dq_law, dv_law, dt_law), _ = law.linearization(q, v, tt)
        torques, inside = dyn.clipped(uu + tau_law)
        a = dyn.acceleration(q, v, motors @ torques)
        return inside * (dq_law @ v + dv_law @ a + dt_law)

    point = np.concatenate((y, u_motors, [t]))
    value = rate(point, dyn.law)
    columns = np.zeros((n_m, len(point) + len(offsets)))
    for i in range(len(point)):
        h = 1e-6 * max(1.0, abs(point[i]))
        plus, minus = point.copy(), point.copy()
        plus[i] += h
        minus[i] -= h
        columns[:, i] = (rate(plus, dyn.law) - rate(minus, dyn.law)) / (2 * h)
    for j in range(len(offsets)):
        h = 1e-6 * max(1.0, abs(offsets[j]))
        shifted = [base.with_parameters(offsets + sign * h * np.eye(len(offsets))[j])
                   .with_dynamics(dyn) for sign in (1.0, -1.0)]
        columns[:, len(point) + j] = (rate(point, shifted[0]) - rate(point, shifted[1])) / (2 * h)
    dvalue = (columns[:, :ny] @ dy + columns[:, ny:ny + n_m] @ du
              + np.outer(columns[:, ny + n_m], dt))
    if dp is not None:
        dvalue = dvalue + columns[:, len(point):] @ dp
    return value, dvalue


def law_phase_flow(dyn: ModeDynamics, y0: np.ndarray, torques: np.ndarray, dt: float | None,
                   duration: float, *, fractions=(), rtol: float = 1e-11,
                   atol: float = 1e-11) -> LawPhaseFlow:
    """Integrate one mode under its law for ``duration`` s from y0 (the mode's start), with
    step-to-step ``torques`` (intervals, motors) on intervals of ``dt`` from the start (the
    last one holding) and the law's declared parameters as set on ``dyn``."""
    nq = dyn.nq
    n_int, n_m = torques.shape
    n_p = len(dyn.law.parameters)
    ny, nu = 2 * nq, n_int * n_m
    n_col = ny + nu + n_p                            # Phi's columns; z adds T
    law_cols = slice(ny + nu, n_col)
    rows = dyn.motor_matrix.T
    phi = np.zeros((ny, n_col))
    phi[:, :ny] = np.eye(ny)
    y = np.asarray(y0, dtype=float).copy()
    bounds = [0.0] + [k * dt for k in range(1, n_int) if dt is not None and k * dt < duration]
    bounds.append(duration)
    sample_times = sorted((s * duration, s) for s in fractions)
    samples = {}
    work = np.zeros((n_int, n_m))
    dwork = np.zeros((n_int, n_m, n_col + 1))
    squares = np.zeros((n_int, n_m))
    dsquares = np.zeros((n_int, n_m, n_col + 1))
    select = np.zeros((n_m, n_col))                  # du_m/d(columns) of interval i
    params = np.zeros((n_p, n_col))
    params[:, law_cols] = np.eye(n_p)

    def integrand(i, zz, t):
        """(|p|, d|p|, tau^2, d tau^2, p) per motor at the flow's point zz, t s into the
        mode, p the power tau theta_dot."""
        ys, ps = zz[:ny], zz[ny:].reshape(ny, n_col)
        tau, dtau = law_torque_gradient(dyn, torques[i], ys, ps, t, select,
                                        params if n_p else None)
        rate, drate = rows @ ys[nq:], rows @ ps[nq:]
        power = tau * rate
        sign = np.sign(power)[:, None]
        return (np.abs(power), sign * (dtau * rate[:, None] + tau[:, None] * drate),
                tau * tau, 2.0 * tau[:, None] * dtau, power)

    for i in range(len(bounds) - 1):                 # the torque intervals the phase reaches
        cols = slice(ny + i * n_m, ny + (i + 1) * n_m)
        select[:] = 0.0
        select[:, cols] = np.eye(n_m)
        t0, t1 = bounds[i], bounds[i + 1]
        if t1 <= t0:
            continue
        rhs = dyn.law_variational_flow(torques[i], phi.shape, cols, law_cols)
        power_new = None
        solver = LeanDOP853(rhs, t0, np.concatenate((y, phi.ravel())), t1, rtol=rtol, atol=atol)
        while solver.status == "running":
            t_old = solver.t
            solver.step()
            if solver.status == "failed" or not np.all(np.isfinite(solver.y)):
                raise SimulationError(f"mode '{dyn.mode.name}': sensitivity integration "
                                      "under the control law failed")
            dense = solver.dense_output()
            for t_s, s in sample_times:
                if t_old < t_s <= solver.t or (t_s == t0 == t_old):
                    samples[s] = dense(t_s)
            power_old = power_new if power_new is not None else _power(
                dyn, torques[i], dense(t_old), t_old, rows)
            power_new = _power(dyn, torques[i], solver.y, solver.t, rows)
            nodes = _gauss_points(t_old, solver.t, lambda t: integrand(i, dense(t), t))
            signs = np.sign([power_old] + [node[-1] for _, node in nodes] + [power_new])
            if np.any(signs[1:] * signs[:-1] < 0.0):      # a motor's power changes sign
                nodes = [point for t_a, t_b in _pieces(dyn, torques[i], dense, t_old, solver.t,
                                                       rows)
                         for point in _gauss_points(t_a, t_b,
                                                    lambda t: integrand(i, dense(t), t))]
            for weight, (a, da, b, db, _) in nodes:
                work[i] += weight * a
                dwork[i, :, :n_col] += weight * da
                squares[i] += weight * b
                dsquares[i, :, :n_col] += weight * db
        y = solver.y[:ny].copy()
        phi = solver.y[ny:].reshape(phi.shape).copy()
    last = len(bounds) - 2                           # the interval active at T grows with T
    a, _, b, _, _ = integrand(last, np.concatenate((y, phi.ravel())), duration)
    dwork[last, :, -1] += a
    dsquares[last, :, -1] += b
    dy = np.column_stack((phi, _rate(dyn, torques[last], y, duration)))
    out_samples = []
    for _, s in sample_times:
        zz = samples[s]
        ys, ps = zz[:ny], zz[ny:].reshape(phi.shape)
        k = max(j for j in range(len(bounds) - 1) if bounds[j] <= s * duration)
        out_samples.append((ys, np.column_stack((ps, s * _rate(dyn, torques[k], ys,
                                                               s * duration)))))
    return LawPhaseFlow(y, dy, tuple(out_samples), work, dwork, squares, dsquares)


def _power(dyn: ModeDynamics, u_motors, y: np.ndarray, t: float, rows) -> np.ndarray:
    """Each motor's power tau_m theta_dot_m under the law at y (or a flow point [y, Phi])."""
    nq = dyn.nq
    return dyn.law_torques(u_motors, y[:nq], y[nq:2 * nq], t)[0] * (rows @ y[nq:2 * nq])


def _gauss_points(t_a: float, t_b: float, integrand) -> list:
    """(weight, integrand(t)) at the Gauss-Legendre nodes of [t_a, t_b] (weights scaled)."""
    half, mid = 0.5 * (t_b - t_a), 0.5 * (t_b + t_a)
    return [(weight * half, integrand(mid + half * node)) for node, weight in zip(_NODES, _WEIGHTS)]


def _pieces(dyn: ModeDynamics, u_motors, dense, t_old: float, t_new: float, rows):
    """[t_old, t_new] split where a motor's power changes sign (located on the dense
    output), so that each |power| is smooth on each piece: the quadrature of the work is
    then accurate to the integrator's order and smooth in z (the zeros move, but the
    integrand vanishes there)."""
    grid = [t_old] + [0.5 * (t_new + t_old) + 0.5 * (t_new - t_old) * node for node in _NODES] \
        + [t_new]
    values = [_power(dyn, u_motors, dense(t), t, rows) for t in grid]
    cuts = [t_old]
    for (t_a, p_a), (t_b, p_b) in zip(zip(grid, values), zip(grid[1:], values[1:])):
        for m in np.flatnonzero(p_a * p_b < 0.0):
            cuts.append(brentq(lambda t, m=m: _power(dyn, u_motors, dense(t), t, rows)[m],
                               t_a, t_b, xtol=1e-14))
    cuts = sorted(cuts) + [t_new]
    return [(a, b) for a, b in zip(cuts, cuts[1:]) if b > a]


def _rate(dyn: ModeDynamics, u_motors: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
    """dy/dt under the law at y, t s into the mode."""
    torques = dyn.law_torques(u_motors, y[:dyn.nq], y[dyn.nq:], t)[0]
    return dyn.rhs(y, dyn.motor_matrix @ torques)
