"""Exact linearisation of the Poincare map: A = dP/dx, B = dP/du (paper eq. 24).

The variational equations d/dt Phi = F(y) Phi + G(y) are integrated along each phase of the
step, with F, G from Pinocchio's analytic derivatives of the (constrained) forward dynamics.
At each event the moving event time is accounted for by the saltation update

    dt = -(g_y Phi + g_u) / (g_y f- + g_t),     Phi+ = R_y (Phi + f- dt),

with g the guard, f- the flow before the event, g_t the guard's explicit rate in time (a
guard that reads the torque under a control law, which depends on the mode's time; else 0)
and R_y the Jacobian of the resets (plastic
impact from ``computeImpulseDynamicsDerivatives``, relabelling a permutation). Phi+ compares
states at equal *phase* time: each mode's torque intervals count from the mode's start, so
the next phase starts its clock at the perturbed event (the usual ``- f+ dt`` term of
saltation matrices, which compares at equal absolute time, does not apply).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError
from ..simulation.dynamics import ModeDynamics, frame_position
from ..simulation.integrator import LeanDOP853
from ..simulation.simulate import MAX_INTEGRATOR_STEPS
from .poincare import PoincareMap, PoincareResult

__all__ = ["LinearMap", "linearize", "reset_jacobian"]


@dataclass(frozen=True)
class LinearMap:
    """dx(k+1) = A dx(k) + B du(k) about ``result.x``, ``result.u`` (DESIGN.md convention)."""

    A: np.ndarray
    B: np.ndarray
    result: PoincareResult
    events: tuple = ()
    """Per transition of ``result``: d[q-, v-]/d[x, u] of the state just before its resets
    (along the guard), shape (2 nq, n + m), for event margins with gradients."""

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A)


def linearize(pmap: PoincareMap, x: np.ndarray, u: np.ndarray) -> LinearMap:
    """Exact (A, B) of ``pmap`` at (x, u) from the sensitivity equations and saltation."""
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    result = pmap(x, u)
    if not result.ok:
        raise SimulationError(f"cannot linearise: the step fails ({result.message})")
    system, sim = pmap.system, pmap.simulator
    n, nu, nq = len(x), len(u), sim.nq
    ncol = n + nu
    phi = np.zeros((2 * nq, ncol))
    phi[:, :n] = pmap.section_map.tangent(x)
    q, v = pmap.section_map.to_full(x)
    mode, t_start = system.section.mode, 0.0
    n_motors = sim.n_motors
    events = []
    entered = None                                    # (source mode, transition) into ``mode``
    for tr in result.transitions:
        dyn = sim.dynamics[mode]
        if dyn.contact_frame is not None:
            if mode != system.section.mode and not contact_continues(system, *entered):
                raise SimulationError(f"mode '{mode}': exact linearisation of a contact mode "
                                      "entered inside a step is supported only where the "
                                      "previous mode's contact continues; use jacobian_fd")
            dyn.set_anchor(frame_position(sim.model, sim.data,
                                          system.robot.frame_id(dyn.contact_frame), q))
        phase, sl = system.phase(mode)
        law_sl = dyn.law_slice
        dyn.apply_law_controls(u)
        law_cols = slice(n + law_sl.start, n + law_sl.stop)
        torques = (u[sl].reshape(phase.intervals, n_motors) if phase is not None
                   else np.zeros((1, n_motors)))
        duration = tr.time - t_start
        bounds = [0.0]
        if phase is not None and phase.intervals > 1:
            bounds += [k * phase.dt for k in range(1, phase.intervals) if k * phase.dt < duration]
        bounds.append(duration)
        y = np.concatenate((q, v))
        for i in range(len(bounds) - 1):
            cols = slice(n + sl.start + i * n_motors, n + sl.start + (i + 1) * n_motors) \
                if phase is not None else slice(0, 0)
            y, phi = _flow_sensitivity(dyn, y, phi, torques[i], cols, bounds[i], bounds[i + 1],
                                       sim.tolerances, law_cols)
        active = len(bounds) - 2                              # the interval at the event
        q_m, v_m = tr.q_before, tr.v_before
        motor_torque, inside = torques[active], np.ones(n_motors, dtype=bool)
        if dyn.mode.law is not None:
            motor_torque, inside = dyn.law_torques(torques[active], q_m, v_m, duration)
        a = dyn.derivatives(q_m, v_m, dyn.motor_matrix @ motor_torque)[0]
        f_minus = np.concatenate((v_m, a))
        dt_row = np.zeros(ncol)
        if not tr.at_switch:
            guard = system.transition(tr.source, tr.target).guard
            g_y, g_u = guard.gradient(sim.kinematics, dyn, q_m, v_m, motor_torque)
            g_t = 0.0                        # the guard's explicit rate in time
            if dyn.mode.law is not None:     # a guard that reads the torque reads the law's,
                g_u = g_u * inside           # which moves with the state and the mode's time
                dq_law, dv_law, dt_law = dyn.law.jacobian(q_m, v_m, duration)
                g_y = g_y + g_u @ np.hstack((dq_law, dv_law))
                g_t = g_u @ dt_law
            g_cols = np.zeros(ncol)
            if phase is not None:
                g_cols[n + sl.start + active * n_motors: n + sl.start + (active + 1) * n_motors] = g_u
            if law_sl.stop > law_sl.start:   # a guard reading the torque moves with the parameters
                g_cols[law_cols] = g_u @ dyn.law.parameter_jacobian(q_m, v_m, duration)
            dt_row = -(g_y @ phi + g_cols) / (g_y @ f_minus + g_t)
        transition = system.transition(tr.source, tr.target)
        _, _, r_y = reset_jacobian(sim, transition, tr.q_before, tr.v_before)
        events.append(phi + np.outer(f_minus, dt_row))
        phi = r_y @ events[-1]
        mode, t_start, q, v = tr.target, tr.time, tr.q_after, tr.v_after
        entered = (tr.source, transition)
    rows = np.concatenate((pmap.section_map.independent, nq + pmap.section_map.independent))
    return LinearMap(phi[rows, :n], phi[rows, n:], result, tuple(events))


def contact_continues(system, source: str, transition) -> bool:
    """Whether ``transition`` (an edge of mode ``source``) keeps that mode's contact frame
    pinned where it is into its target (e.g. a knee strike in stance): the same frame, no
    relabelling. The contact's anchor then does not move with the state."""
    contact = system.modes[source].contact
    identity = np.arange(system.robot.nv)
    relabels = any(not np.array_equal(r.relabel(identity), identity) for r in transition.resets)
    return (contact is not None and contact == system.modes[transition.target].contact
            and not relabels)


def reset_jacobian(sim, transition, q: np.ndarray, v: np.ndarray):
    """Apply a transition's resets to (q, v); returns (q+, v+, d y+ / d y-)."""
    jac = np.eye(2 * sim.nq)
    q, v = q.copy(), v.copy()
    for reset in transition.resets:
        q, v, step = reset.jacobian(sim.kinematics, q, v)
        jac = step @ jac
    return q, v, jac


def _flow_sensitivity(dyn: ModeDynamics, y: np.ndarray, phi: np.ndarray, torque: np.ndarray,
                      cols: slice, t_start: float, t_end: float, tolerances,
                      law_cols: slice = slice(0, 0)):
    """Integrate y and Phi = dy/d(x, u) from ``t_start`` to ``t_end`` (s into the mode)
    with constant motor torque, or under the mode's control law plus that torque."""
    nq = dyn.nq
    shape = phi.shape
    if t_end <= t_start:
        return y, phi
    if dyn.mode.law is None:
        rhs = dyn.variational_flow(dyn.motor_matrix @ torque, shape, cols)
        t_start, t_end = 0.0, t_end - t_start            # autonomous: the same floats as before
    else:
        rhs = dyn.law_variational_flow(torque, shape, cols, law_cols)
    solver = LeanDOP853(rhs, t_start, np.concatenate((y, phi.ravel())), t_end,
                        rtol=tolerances.rtol, atol=tolerances.atol)
    for _ in range(MAX_INTEGRATOR_STEPS):           # bounded, as the step's own integration
        solver.step()
        if solver.status == "failed":
            raise SimulationError("sensitivity integration failed")
        if solver.status != "running":
            break
    else:
        raise SimulationError(f"sensitivity integration failed: more than "
                              f"{MAX_INTEGRATOR_STEPS} integrator steps in one phase interval")
    z = solver.y
    return z[:2 * nq], z[2 * nq:].reshape(shape)
