"""The nominal reference of a law (``pd`` with ``reference: nominal``): the gait's own step.

:func:`bind_nominal` simulates the step from (x*, u*) with the system's laws set aside (a
law toward the nominal step adds nothing on it) and, for each mode with such a law,
integrates that mode visit again from its start under its piecewise-constant torques,
keeping every step's DOP853 dense output (the simulator's own integrator, tolerances and
interval boundaries: the same accepted steps). The reference is then theta_m(t) = c_m . q(t)
on those interpolants, its rate c_m . v(t) and its acceleration c_m . a(q(t), v(t)) from
the mode's dynamics: the state of the orbit at that time in the mode to the integration's
accuracy, so that on the orbit the law's torque is of that order. Past the mode's nominal end
(a perturbed step may last longer) the reference goes on at its end acceleration, so that
the torque and its time derivative stay continuous through the nominal event time, where
the perturbed steps' events are (a held end value would make the damping term jump there;
a held end rate makes the map C1 but not C2 there, and central differences converge only
like h).
"""

from __future__ import annotations

from bisect import bisect_left
from dataclasses import replace

import numpy as np

from ..errors import SimulationError

__all__ = ["NominalTrack", "bind_nominal", "laws_on_the_orbit", "only_nominal_laws",
           "without_laws"]


class NominalTrack:
    """t (s into the mode) -> (h, dh/dt, d2h/dt2) of the motor coordinates ``rows`` (driven,
    nv) along a mode visit of the nominal step: ``pieces`` [(t_end, dense, torque)], one per
    integrator step in order (dense(t) = [q, v], torque the generalised motor torque then),
    ``dyn`` the mode's law-free dynamics (its anchor set)."""

    def __init__(self, pieces: list, dyn, rows: np.ndarray):
        self.pieces, self.dyn, self.rows = pieces, dyn, rows
        self.ends = [end for end, _, _ in pieces]
        self.t_end = self.ends[-1]
        nq = dyn.nq
        y_end = pieces[-1][1](self.t_end)
        q_end, v_end = y_end[:nq], y_end[nq:]
        self.end = (rows @ q_end, rows @ v_end,
                    rows @ dyn.acceleration(q_end, v_end, pieces[-1][2]))

    def __call__(self, t: float, acceleration: bool = True):
        """(h, dh/dt, d2h/dt2) at t; without ``acceleration`` d2h/dt2 is None (the torque
        needs no more: the mode's dynamics are solved for it only for the Jacobian)."""
        if t >= self.t_end:
            (value, rate, acc), tau = self.end, t - self.t_end
            return value + rate * tau + 0.5 * acc * tau ** 2, rate + acc * tau, acc.copy()
        t = max(t, 0.0)
        _, dense, tau = self.pieces[min(bisect_left(self.ends, t), len(self.pieces) - 1)]
        y = dense(t)
        nq = self.dyn.nq
        q, v = y[:nq], y[nq:]
        return (self.rows @ q, self.rows @ v,
                self.rows @ self.dyn.acceleration(q, v, tau) if acceleration else None)


def _nominal_laws(system) -> dict:
    """{mode: law} of the system's laws that follow the nominal step."""
    return {name: mode.law for name, mode in system.modes.items()
            if mode.law is not None and getattr(mode.law, "reference", None) == "nominal"}


def only_nominal_laws(system) -> bool:
    """Whether the system has laws and each follows the nominal step: they add nothing on
    the orbit, so its fixed points and the NLP's rows are those of :func:`without_laws`."""
    with_law = [mode for mode in system.modes.values() if mode.law is not None]
    return bool(with_law) and len(_nominal_laws(system)) == len(with_law)


def laws_on_the_orbit(system) -> tuple[str, ...]:
    """The modes whose law acts on the orbit too (not toward the nominal step): the gait is
    a fixed point of the map with those laws in the loop, which the gait NLP integrates
    (:func:`~hybridkit.simulation.law_phase_flow.law_phase_flow`; ``gait solve --newton``
    finds the law's own orbit by Newton's method on the map instead)."""
    nominal = _nominal_laws(system)
    return tuple(name for name, mode in system.modes.items()
                 if mode.law is not None and name not in nominal)


def without_laws(system):
    """The system with every mode's law set aside."""
    return replace(system, modes={name: replace(mode, law=None)
                                  for name, mode in system.modes.items()})


def _visit_pieces(sim, dyn, system, name, y0, duration, u) -> list:
    """[(t_end, dense, torque)] of the integrator's steps over one visit of mode ``name``
    from y0 (mode time 0) to ``duration`` under its torque intervals of u."""
    from ..simulation.integrator import LeanDOP853

    torques, dt = system.phase_torques(name, u)
    bounds = [0.0] + [k * dt for k in range(1, len(torques)) if dt is not None and
                      k * dt < duration] + [duration]
    pieces, y = [], np.asarray(y0, dtype=float)
    for i in range(len(bounds) - 1):
        tau = dyn.motor_matrix @ torques[i]
        solver = LeanDOP853(dyn.flow(tau), bounds[i], y, bounds[i + 1],
                            rtol=sim.tolerances.rtol, atol=sim.tolerances.atol)
        while solver.status == "running":
            solver.step()
            if solver.status == "failed":
                raise SimulationError(f"mode '{name}': the nominal step could not be "
                                      f"integrated again")
            pieces.append((solver.t, solver.dense_output(), tau))
        y = solver.y
    return pieces


def bind_nominal(system, x: np.ndarray, u: np.ndarray):
    """``system`` with each law toward the nominal step bound to the step from (x, u) (see
    the module; u's first step, for a gait of several); ``system`` itself when it has none.
    SimulationError when that step fails."""
    from ..map.poincare import PoincareMap
    from ..simulation.dynamics import ModeDynamics, frame_position
    from ..simulation.simulate import StepRecord

    nominal = _nominal_laws(system)
    if not nominal:
        return system
    u = np.asarray(u, dtype=float)[:system.n_controls]
    bare = without_laws(system)
    pmap = PoincareMap(bare)
    sim = pmap.simulator
    q, v = pmap.section_map.to_full(x)
    segments = []
    out = sim.step(q, v, u, 0.0, StepRecord(), segments)
    if not out.status.ok:
        raise SimulationError(f"the nominal step of the laws toward it fails ({out.message})")
    modes = dict(system.modes)
    for name, law in nominal.items():
        visits = [s for s in segments if s.mode == name]
        if not visits:
            raise SimulationError(f"mode '{name}' has a law toward the nominal step, which "
                                  f"does not visit it")
        visit = visits[0]
        dyn = ModeDynamics(bare, name)                          # its own workspace and anchor
        if dyn.contact_frame is not None:
            dyn.set_anchor(frame_position(sim.model, sim.data,
                                          bare.robot.frame_id(dyn.contact_frame), visit.q[0]))
        y0 = np.concatenate((visit.q[0], visit.v[0]))
        pieces = _visit_pieces(sim, dyn, bare, name, y0, visit.t[-1] - visit.t[0], u)
        modes[name] = replace(modes[name], law=law.bound(NominalTrack(pieces, dyn, law.rows)))
    return replace(system, modes=modes)
