"""Gait metrics of DESIGN.md section 2-3: COT, times, step length, Froude number, friction
ratios, eigenvalues of the linearised map and the TDFC (Ushio) verdict."""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..errors import SimulationError
from ..map.periodic import linearize_period
from ..map.poincare import PoincareMap
from ..simulation.dynamics import FRICTION_FLOOR

__all__ = ["GaitMetrics", "gait_metrics", "friction_ratios", "contact_force_pieces", "event_margins",
           "real_eigenvalues_above_one", "tdfc_verdict"]



def real_eigenvalues_above_one(eigenvalues: np.ndarray, tol: float = 1e-9) -> int:
    """Number of real eigenvalues greater than one."""
    ev = np.asarray(eigenvalues)
    return int(np.sum((np.abs(ev.imag) <= tol * np.maximum(1.0, np.abs(ev))) & (ev.real > 1.0)))


def tdfc_verdict(eigenvalues: np.ndarray) -> dict:
    """Ushio's limitation: a fixed point with an odd number of real eigenvalues > 1 cannot be
    stabilised by (discrete) time-delayed feedback control."""
    count = real_eigenvalues_above_one(eigenvalues)
    if count % 2 == 1:
        return {"excluded": True, "reason": f"{count} real eigenvalue(s) > 1 (odd): Ushio's "
                "theorem rules out stabilisation by delayed feedback"}
    return {"excluded": False, "reason": f"{count} real eigenvalue(s) > 1 (even): Ushio's "
            "necessary condition does not exclude delayed feedback"}


def contact_force_pieces(dyn, seg, samples: int):
    """A recorded contact segment re-integrated between its steps with dense output:
    [(force(t) -> ground reaction (paper X, Y), uniform sample times)] per step, about
    ``samples`` times in all (the mode's anchor must still be the segment's). Under a control
    law (``seg.law``) the flow and the force are the law's, at the step's torques and
    parameter offsets."""
    law = seg.law
    if law is not None and len(law.offsets):
        dyn.set_law_parameters(law.offsets)
    pieces = []
    for k in range(len(seg.t) - 1):
        if law is None:
            tau = dyn.motor_matrix @ seg.motor_torque[k]
            rhs = (lambda t, y, tau=tau: dyn.rhs(y, tau))
            torque = (lambda t, q, v, tau=tau: tau)
        else:
            rhs = dyn.law_flow(law.step_torque[k], law.start, in_place=False)
            torque = (lambda t, q, v, u=law.step_torque[k]: dyn.motor_matrix
                      @ dyn.law_torques(u, q, v, t - law.start)[0])
        sol = solve_ivp(rhs, (seg.t[k], seg.t[k + 1]), np.concatenate((seg.q[k], seg.v[k])),
                        method="DOP853", rtol=1e-10, atol=1e-10, dense_output=True)

        def force(t, sol=sol, torque=torque):
            y = sol.sol(t)
            q, v = y[:dyn.nq], y[dyn.nq:]
            return dyn.contact_force(q, v, torque(t, q, v))
        pieces.append((force, np.linspace(seg.t[k], seg.t[k + 1], max(2, samples // len(seg.t)))))
    return pieces


def friction_ratios(pmap: PoincareMap, x: np.ndarray, u: np.ndarray, samples: int = 400):
    """(max |T|/N over each contact mode while N >= 5 % of its maximum, |T|/N of the impulse).

    The contact modes are re-integrated between the recorded steps with dense output and
    sampled uniformly (each mode is visited once per step, so its anchor is still set); the
    instants where N crosses 5 % of its maximum are found by root finding and counted too,
    since |T|/N is steepest there (at take-off N falls to zero while T need not: sampling
    alone read a 5 deg gait's 1.26 as 0.98).
    """
    system, sim = pmap.system, pmap.simulator
    run = sim.run(x, u, 1, record=True)
    if not run.ok:
        raise SimulationError(run.message)
    normal, tangent = system.terrain.normal, system.terrain.tangent
    worst = 0.0
    for seg in run.segments:
        dyn = sim.dynamics[seg.mode]
        if dyn.contact_frame is None:
            continue
        pieces = contact_force_pieces(dyn, seg, samples)
        forces = [np.array([force(t) for t in times]) for force, times in pieces]
        floor = FRICTION_FLOOR * max(float(np.max(f @ normal)) for f in forces)
        kept = []
        for (force, times), f in zip(pieces, forces):
            n_force = f @ normal
            kept.extend(f[n_force >= floor])
            for i in np.flatnonzero(np.diff(np.sign(n_force - floor))):
                t_cross = brentq(lambda t: normal @ force(t) - floor, times[i], times[i + 1],
                                 xtol=1e-12)
                kept.append(force(t_cross))
        kept = np.array(kept)
        worst = max(worst, float(np.max(np.abs(kept @ tangent) / (kept @ normal))))
    impulse = next((t.impulse for t in run.transitions if t.impulse is not None), None)
    ratio = float(abs(tangent @ impulse) / (normal @ impulse)) if impulse is not None else 0.0
    return worst, ratio


def event_margins(pmap: PoincareMap, x: np.ndarray, u: np.ndarray) -> dict:
    """How far one step's events are from failing, the margins a perturbed start eats into.

    ``lift_off`` per released frame: its acceleration away from the terrain (m/s^2) just
    after the release, under the next mode's dynamics and first torques (it leaves at rest,
    so this decides whether it rises or scuffs; a torque change of the next phase moves it
    by J M^-1 S per N m). ``touchdown`` per landing frame: its speed towards the terrain
    just before the impact (m/s) and the impulse's normal part (N s). ``joint_stop`` per
    joint that strikes a stop (a knee strike): its rate into the stop and the stop's
    generalised impulse (rad/s, N m s; >= 0 pushes). ``least_height``: each limited frame's
    least height above its allowed minimum over the step (m).
    """
    system, sim = pmap.system, pmap.simulator
    result = pmap(x, u)
    if not result.ok:
        raise SimulationError(result.message)
    out = {"lift_off": {}, "touchdown": {}, "least_height": dict(result.min_margin)}
    for record in result.transitions:
        spec = system.transition(record.source, record.target)
        spec.guard.margins(sim, record, u, out)
        for reset in spec.resets:
            reset.margins(sim, record, out)
    return out


@dataclass(frozen=True)
class GaitMetrics:
    """What a gait does, recomputed (DESIGN.md sections 2-3): COT (eq. 15), speed (m/s),
    stance and flight times (s: in modes with and without a contact), step length (m),
    Froude number, periodicity residual,
    friction ratios, the eigenvalues of the linearised map (complex, by decreasing
    modulus), motor work W (J, eq. 14), each limited frame's least height margin (m) and,
    per step of the period, its times, length and speed."""

    cot: float
    speed: float
    stance_time: float
    flight_time: float
    step_length: float
    froude: float
    residual: float
    max_friction_ratio: float
    impulse_friction_ratio: float
    eigenvalues: np.ndarray
    max_abs_eigenvalue: float
    work: float
    min_margin: dict
    steps: tuple

    FILE_KEYS = ("cot", "speed", "stance_time", "flight_time", "step_length", "froude",
                 "residual", "max_friction_ratio", "impulse_friction_ratio", "eigenvalues",
                 "max_abs_eigenvalue")
    """The entries of a gait file's ``metrics`` block, in its order."""

    def to_json(self) -> dict:
        """Every field, JSON-ready (eigenvalues as [re, im] pairs)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["eigenvalues"] = [[float(e.real), float(e.imag)] for e in self.eigenvalues]
        out["steps"] = list(self.steps)
        return out

    def file_block(self) -> dict:
        """The ``metrics`` block of a gait file: FILE_KEYS, and for a period-p gait (p > 1)
        each step's times, length and speed under ``steps``."""
        data = self.to_json()
        out = {k: data[k] for k in self.FILE_KEYS}
        if len(self.steps) > 1:
            out["steps"] = data["steps"]
        return out


def mode_durations_text(system, result) -> str:
    """The step's time in each mode of the graph's cycle, as printed by ``gait solve`` and
    ``gait check`` (e.g. "stance 0.0565 s, flight 0.1196 s"; a walker's "stance 0.7345 s"):
    the graph's own modes, not a flight time of a graph that has none."""
    return ", ".join(f"{mode} {result.durations[mode]:.4f} s" for mode in system.step_cycle()
                     if mode in result.durations)


def gait_metrics(pmap: PoincareMap, x: np.ndarray, u: np.ndarray,
                 period: int = 1) -> GaitMetrics:
    """The metrics of a gait (DESIGN.md section 3), recomputed.

    For a period-p gait (``u`` holds each step's controls in turn) the residual and the
    eigenvalues are the p-step map's, COT covers the whole period, friction ratios are the
    worst step's, the other entries the first step's; ``steps`` lists each step's times,
    length and speed.
    """
    system = pmap.system
    lin = linearize_period(pmap, x, u, period)   # simulates each step once; raises if one fails
    results = lin.results
    result = results[0]
    eig = lin.eigenvalues
    eig = eig[np.argsort(-np.abs(eig))]
    ratios = [friction_ratios(pmap, r.x, r.u) for r in results]
    max_friction, impulse_friction = (max(r[i] for r in ratios) for i in range(2))
    distance = sum(r.step_length for r in results)
    def contact_time(r, in_contact: bool) -> float:
        return sum(t for m, t in r.durations.items()
                   if (system.modes[m].contact is not None) == in_contact)
    steps = [{"stance_time": contact_time(r, True), "flight_time": contact_time(r, False),
              "step_length": r.step_length, "speed": r.speed} for r in results]
    return GaitMetrics(
        cot=(result.cot if period == 1 else sum(r.work for r in results)
             / (system.robot.total_mass * system.gravity * distance)),
        speed=result.speed,
        stance_time=contact_time(result, True),
        flight_time=contact_time(result, False),
        step_length=result.step_length,
        froude=result.froude(system.gravity),
        residual=float(np.linalg.norm(results[-1].x_next - x)),
        max_friction_ratio=max_friction,
        impulse_friction_ratio=impulse_friction,
        eigenvalues=eig,
        max_abs_eigenvalue=float(np.max(np.abs(eig))),
        work=sum(r.work for r in results),
        min_margin={f: min(r.min_margin[f] for r in results) for f in result.min_margin},
        steps=tuple(steps),
    )
