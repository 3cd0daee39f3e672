"""Event-driven simulation of a :class:`HybridSystem`, step by step (paper eq. 17).

A *step* starts at the Poincare section (entry of the section mode) and runs the mode graph
until it re-enters the section mode. In each mode the flow is integrated by an explicit
Runge-Kutta method of order 8 (DOP853) with dense output; guards and failure limits are
evaluated at every accepted step and their zero crossings located by Brent's method on the
dense output (to ~1e-14 s in time, limited by the integration tolerance in state). A frame
height (a touchdown guard, a height limit) can also dip below zero and come back between two
accepted steps: where its rate n . J v goes from negative to positive over a step, the
minimum of the interpolant is bracketed, and if it is not above zero the first crossing
before it is the event (no missed touchdowns, however short the excursion). A joint locked
against a stop fails the step where the stop would have to pull to hold it, and a joint that
reaches one of its URDF position limits fails it there (unless the mode locks the joint or ends
on that stop by a ``joint_limit`` guard): no gait passes through a joint's stop.

Failures (DESIGN.md section 1) are returned as a :class:`Status`, never raised.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from ..errors import LawFailure
from ..model.graph import HybridSystem, Transition
from ..model.section import SectionMap
from ..results import HybridTrajectory, LawReplay, Segment, Status, StepOutcome, TransitionRecord
from .dynamics import ModeDynamics, frame_heights, frame_heights_and_rates, frame_position
from .integrator import LeanDOP853
from .kinematics import Kinematics

__all__ = ["Tolerances", "StepRecord", "Simulator", "simulate", "may_dip"]

EVENT_TIME_TOLERANCE = 1e-14
"""Absolute tolerance (s) of the root finder locating guard crossings on the dense output."""
STOP_TOLERANCE = 1e-9
"""How far past a URDF joint stop (rad or m) a joint is when the step fails there: rounding
errors of a reset (1e-17 rad past a knee's stop after a heel strike) are on the stop."""
DIP_REACH = 2.0
"""A dip inside a step is looked for only where the value could reach zero within it: if
its rate stays within max(|r_old|, |r_new|) + |r_new - r_old| over the step (its end speeds
plus its change, so one turn of the rate inside the step is allowed), a minimum below zero
needs both end values below that speed times dt; this factor doubles the allowance. A foot
released at rest and first pushed into the ground (r_old ~ 0) is still looked at."""


def may_dip(g_old: float, g_new: float, r_old: float, r_new: float, dt: float) -> bool:
    """Whether a value positive at both ends of an interval dt long, with rates r_old, r_new
    there, may have a minimum below zero inside it: its rate turns from negative to positive
    and it is close enough to zero to reach it (:data:`DIP_REACH`)."""
    if not r_old < 0.0 < r_new:
        return False
    speed = max(-r_old, r_new) + r_new - r_old
    return max(g_old, g_new) <= DIP_REACH * speed * dt


MAX_INTEGRATOR_STEPS = 20_000
"""Accepted integrator steps one step of the robot may take (the shipped gaits take at most
about 200): beyond, the step fails (``integration_failed``), so that any finite start ends in
bounded time (a rate of 1e300 rad/s crawls at steps of 1e-300 s and would never end)."""
LAW_WORK_NODES = 8
"""Gauss-Legendre nodes per integrator step of the work under a control law."""


@dataclass(frozen=True)
class Tolerances:
    """Relative and absolute tolerances of the integrator (the project ships 1e-11)."""

    rtol: float = 1e-11
    atol: float = 1e-11


@dataclass
class StepRecord:
    """What one step did: mode durations (s), motor work W (J, eq. 14), least height margins.

    ``work`` is sum_i integral |u_i theta_dot_i| dt over the step (eq. 14);
    ``min_margin[frame]`` the least (height above terrain - allowed minimum) reached, in m.
    Under a mode's control law, ``work`` integrates |tau_m theta_dot_m| of the law's torques
    (Gauss-Legendre on each integrator step) and ``clipped`` is the largest amount (N m) by
    which u + tau_law asked beyond a motor's effort (0: never clipped).
    """

    durations: dict[str, float] = field(default_factory=dict)
    work: float = 0.0
    min_margin: dict[str, float] = field(default_factory=dict)
    transitions: list[TransitionRecord] = field(default_factory=list)
    clipped: float = 0.0


@dataclass
class _Outcome:
    status: Status
    message: str
    q: np.ndarray
    v: np.ndarray
    t: float
    transition: Transition | None = None
    at_switch: bool = False


class Simulator:
    """Integrates steps of a hybrid system. Holds Pinocchio workspaces; one per thread."""

    def __init__(self, system: HybridSystem, tolerances: Tolerances = Tolerances(), *,
                 joint_stops: bool = True):
        self.system = system
        self.tolerances = tolerances
        self.joint_stops = joint_stops        # False: a joint passes its URDF stops (a guess)
        self.dynamics = {name: ModeDynamics(system, name) for name in system.modes}
        self.section_map = SectionMap(system)
        self.kinematics = Kinematics(system)
        self.model = self.kinematics.model
        self.data = self.kinematics.data
        self.n_motors = len(system.motors)
        self.motor_rows = system.motor_matrix().T            # theta_dot = motor_rows @ v
        self.motor_cols = np.ascontiguousarray(self.motor_rows.T)   # (theta, theta_dot) rows
        self.motor_terms = [([(j, c) for j, c in enumerate(row.tolist()) if c != 0.0],
                             [(self.model.nq + j, c) for j, c in enumerate(row.tolist())
                              if c != 0.0])
                            for row in self.motor_rows]   # (theta, theta_dot) as y terms
        self.nq = self.model.nq
        self.normal_world = self.kinematics.normal_world
        self._mode_events: dict[str, _Events] = {}
        self._steps_left = MAX_INTEGRATOR_STEPS     # of the step under way (:meth:`step`)

    # -- geometry ---------------------------------------------------------------------
    def position(self, frame: str, q: np.ndarray) -> np.ndarray:
        """Frame position, paper (X, Y)."""
        return self.kinematics.position(frame, q)

    def height(self, frame: str, q: np.ndarray) -> float:
        """Height of a frame above the terrain line (m)."""
        return self.kinematics.height(frame, q)

    # -- public API -------------------------------------------------------------------
    def run(self, x0: np.ndarray, u: np.ndarray, steps: int = 1, *,
            record: bool = True) -> HybridTrajectory:
        """Simulate ``steps`` steps from the section state ``x0``.

        ``u`` is one step's controls (shape (n_controls,), repeated) or one row per step
        (shape (steps, n_controls)).
        """
        u = np.asarray(u, dtype=float)
        if u.ndim == 1:
            u = np.tile(u, (steps, 1))
        q, v = self.section_map.to_full(x0)
        return self.run_full(q, v, u, record=record)

    def run_full(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, *, t0: float = 0.0,
                 record: bool = True) -> HybridTrajectory:
        """Like :meth:`run`, from a full state (q, v) at the section; ``u`` (steps, n_controls)."""
        segments: list[Segment] = []
        transitions: list[TransitionRecord] = []
        sections = [self.section_map.from_full(q, v)]
        records = []
        t = t0
        status, message = Status.OK, ""
        for k in range(len(u)):
            rec = StepRecord()
            end = self.step(q, v, u[k], t, rec, segments if record else None)
            q, v, t, status = end.q, end.v, end.t, end.status
            transitions += rec.transitions
            records.append(rec)
            if not status.ok:
                message = f"step {k}: {end.message}"
                break
            sections.append(self.section_map.from_full(q, v))
        return HybridTrajectory(tuple(segments), tuple(transitions), tuple(sections), status,
                                message, tuple(records))

    def step(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, t: float, record: StepRecord,
             segments: list | None = None) -> StepOutcome:
        """One step from the section at time t; ``record`` collects its durations, work,
        margins and switches, ``segments`` (if a list) its samples."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.system.n_controls,):
            raise ValueError(f"u: expected {self.system.n_controls} controls, got shape {u.shape}")
        if not (np.isfinite(u).all() and np.isfinite(q).all() and np.isfinite(v).all()):
            return StepOutcome(Status.INTEGRATION, "non-finite controls or start state "
                               f"(u = {np.array2string(u, precision=4, threshold=12)})", q, v, t)
        mode = self.system.section.mode
        self._steps_left = MAX_INTEGRATOR_STEPS
        while True:
            out = self.phase(mode, q, v, t, u, record, segments)
            record.durations[mode] = record.durations.get(mode, 0.0) + out.t - t
            if not out.status.ok:
                return StepOutcome(out.status, out.message, out.q, out.v, out.t)
            status, message, q, v = self.apply_transition(mode, out, record)
            t = out.t
            if not status.ok:
                return StepOutcome(status, message, q, v, t)
            mode = out.transition.target
            if mode == self.system.section.mode:
                off = self.section_map.off_fixed(q, v) if self.section_map.fixed.size else ""
                return StepOutcome(Status.OFF_SECTION if off else Status.OK, off, q, v, t)

    # -- one mode ---------------------------------------------------------------------
    def phase(self, mode: str, q: np.ndarray, v: np.ndarray, t0: float, u: np.ndarray,
              record: StepRecord, segments: list | None) -> _Outcome:
        """Integrate ``mode`` from (q, v) at t0 until a guard fires or a limit is broken."""
        system = self.system
        dyn = self.dynamics[mode]
        spec = dyn.mode
        if dyn.contact_frame is not None:
            dyn.set_anchor(frame_position(self.model, self.data,
                                          system.robot.frame_id(dyn.contact_frame), q))
        torques, dt = system.phase_torques(mode, u)
        dyn.apply_law_controls(u)                               # this step's event-based update
        n_int = len(torques)
        events = self._mode_events.get(mode)
        if events is None:
            events = self._mode_events[mode] = _Events(self, dyn)
        t_limit = t0 + spec.max_duration
        samples_t, samples_y, samples_i = [], [], []
        samples = None if segments is None else (samples_t, samples_y, samples_i)
        y = np.concatenate((q, v))
        t = t0
        for i in range(n_int):
            tau = dyn.motor_matrix @ torques[i]
            abs_u = np.abs(torques[i])
            q, v = y[:self.nq], y[self.nq:]
            if i == 0 and dyn.contact_frame is not None:
                force = dyn.normal_force(q, v, tau if spec.law is None else dyn.motor_matrix
                                         @ dyn.law_torques(torques[0], q, v, 0.0)[0])
                if force <= 0.0:
                    return _Outcome(Status.NO_CONTACT_FORCE, f"mode '{mode}': normal force "
                                    f"{force:.6g} N at the start is not positive", q, v, t)
            switched = events.fired_by_switch(q, v, tau if spec.law is None else (
                dyn.motor_matrix @ dyn.law_torques(torques[i], q, v, t - t0)[0])) \
                if i > 0 else None
            if switched is not None:                 # a torque switch drops a guard: it fires
                self._store(segments, mode, dyn, samples_t, samples_y, samples_i, torques, t0)
                return _Outcome(Status.OK, "", q.copy(), v.copy(), t, switched, True)
            t_end = t_limit if i == n_int - 1 else min(t0 + (i + 1) * dt, t_limit)
            if t_end <= t:
                continue
            try:
                result = self._integrate(dyn, y, t, t_end, tau, abs_u, events, t0, record,
                                         samples, i, None if spec.law is None else torques[i])
            except LawFailure as exc:                # a law that cannot act (singular J G)
                return _Outcome(Status.INTEGRATION, f"mode '{mode}': {exc}",
                                y[:self.nq].copy(), y[self.nq:].copy(), t)
            status, message, t, y, fired = result
            if not status.ok or fired is not None:
                self._store(segments, mode, dyn, samples_t, samples_y, samples_i, torques, t0)
                q, v = y[:self.nq].copy(), y[self.nq:].copy()
                if not status.ok:
                    return _Outcome(status, f"mode '{mode}': {message}", q, v, t)
                kind, obj = fired
                if kind == "limit":
                    frame, minimum = obj
                    return _Outcome(Status.HEIGHT_LIMIT, f"mode '{mode}': frame '{frame}' went "
                                    f"below {minimum:g} m above the terrain at t = {t:.6f} s",
                                    q, v, t)
                if kind == "stop":
                    joint, side, _ = obj
                    return _Outcome(Status.LOCK_RELEASED, f"mode '{mode}': the stop holding "
                                    f"'{joint}' at its {'upper' if side > 0 else 'lower'} "
                                    f"limit would have to pull at t = {t:.6f} s (the joint "
                                    f"leaves it; a latch is a weld, 'locked: {{{joint}: "
                                    f"<value>}}')", q, v, t)
                if kind == "range":
                    joint, side, limit = events.nearest_stop(obj, q)
                    return _Outcome(Status.JOINT_RANGE, f"mode '{mode}': joint '{joint}' "
                                    f"reached its URDF {'upper' if side > 0 else 'lower'} "
                                    f"limit {limit:g} at t = {t:.6f} s", q, v, t)
                return _Outcome(Status.OK, "", q, v, t, obj)
        self._store(segments, mode, dyn, samples_t, samples_y, samples_i, torques, t0)
        return _Outcome(Status.TIMEOUT, f"mode '{mode}' lasted {spec.max_duration:g} s without "
                        f"a transition", y[:self.nq].copy(), y[self.nq:].copy(), t)

    def _integrate(self, dyn, y, t, t_end, tau, abs_u, events, t0, record, samples, interval,
                   law_u=None):
        """Integrate one torque interval from (t, y) to ``t_end``, or to the first event;
        ``law_u`` (the interval's motor torques) when the mode has a control law, whose
        torques then drive the flow and the work.

        Events are checked at every accepted step (their values from one kinematics pass; N
        of a contact mode from the step's last stage, which the integrator evaluates at the
        new state) and their crossings located on the step's dense output, each from its own
        value alone. Returns (status, message, t, y, fired), ``fired`` None or (kind, payload).
        """
        nq = self.nq
        motor_cols = self.motor_cols
        flow = dyn.flow(tau, in_place=True) if law_u is None else dyn.law_flow(law_u, t0)
        solver = LeanDOP853(flow, t, y, t_end, rtol=self.tolerances.rtol,
                            atol=self.tolerances.atol, in_place=True)
        if law_u is None:
            def work(t_a, motors_a, t_b, motors_b, dense_):
                return self._work(abs_u, t_a, motors_a, t_b, motors_b, dense_)
            torque = tau                             # the events' torque: constant
        else:
            def work(t_a, _motors_a, t_b, _motors_b, dense_):
                return self._law_work(dyn, law_u, t0, t_a, t_b, dense_, record)

            def torque(t_at, y_at):                  # the law's, where an event is evaluated
                return dyn.motor_matrix @ dyn.law_torques(law_u, y_at[:nq], y_at[nq:],
                                                          t_at - t0)[0]
            tau = torque(t, y)
        g_old, r_old = events.values_and_rates(y[:nq], y[nq:], tau)
        events.record_margins(record, g_old)
        if samples is not None:
            samples[0].append(t)
            samples[1].append(y.copy())
            samples[2].append(interval)
        for j in events.limits + events.stops:
            if g_old[j] <= 0.0:                      # already below a limit at the start
                return Status.OK, "", t, y, events.fired(j)
        for j in events.ranges:                      # past a stop (beyond STOP_TOLERANCE)
            if g_old[j] < 0.0:
                return Status.OK, "", t, y, events.fired(j)
        motors_old = (y.reshape(2, nq) @ motor_cols).tolist()   # the motors' theta, theta_dot
        checks, ranges = events.checks, events.range_checks
        isfinite = np.isfinite
        dense = t_old = t_new = None

        def crossing(j: int, lo: float, dip: bool):
            """Event j's first crossing in [lo, t_new] on the step's dense output: inside it
            (``dip``: positive at both ends) or at its end; None if there is none."""
            nonlocal dense
            if dense is None:
                dense = solver.dense_output()
            t_cross = t_new
            if dip:
                t_cross = events.interior_crossing(j, dense, t_old, t_new, torque)
                if t_cross is None:
                    return None
            return events.locate(j, dense, lo, t_cross, torque)

        while solver.status == "running":
            if self._steps_left <= 0:
                return (Status.INTEGRATION, f"more than {MAX_INTEGRATOR_STEPS} integrator steps "
                        f"in one step (at t = {solver.t:.6g} s): a state or controls too large "
                        "to integrate", solver.t, solver.y, None)
            self._steps_left -= 1
            t_old = solver.t
            message = solver.step()
            if solver.status == "failed" or not isfinite(solver.y).all():
                return Status.INTEGRATION, message or "non-finite state", solver.t, solver.y, None
            t_new, y_new = solver.t, solver.y
            if law_u is not None:
                tau = torque(t_new, y_new)
            g_new, r_new = events.values_and_rates(y_new[:nq], y_new[nq:], tau, True)
            dense, best = None, None
            for j, min_time in checks:
                if g_old[j] <= 0.0 or t_new - t0 < min_time:
                    continue
                dip = g_new[j] > 0.0                 # no crossing at the step's ends: a dip?
                if dip and (j not in r_new or not may_dip(g_old[j], g_new[j], r_old[j],
                                                          r_new[j], t_new - t_old)):
                    continue
                t_root = crossing(j, max(t_old, t0 + min_time), dip)
                if t_root is not None and (best is None or t_root < best[0]):
                    best = (t_root, j)
            for j, until in ranges:                  # each stop alone; on it (0) counts
                if g_old[j] < 0.0 or t_old - t0 >= until:
                    continue
                dip = g_new[j] > 0.0
                if dip and not (r_old[j] < 0.0 < r_new[j] and may_dip(
                        g_old[j], g_new[j], r_old[j], r_new[j], t_new - t_old)):
                    continue
                t_root = crossing(j, t_old, dip)
                if t_root is not None and t_root - t0 < until and (best is None or
                                                                   t_root < best[0]):
                    best = (t_root, j)
            if best is not None:
                t_ev, j = best
                y_ev = dense(t_ev)
                record.work += work(t_old, motors_old, t_ev,
                                    (y_ev.reshape(2, nq) @ motor_cols).tolist(), dense)
                events.record_margins(record, events.values(
                    y_ev[:nq], y_ev[nq:], tau if law_u is None else torque(t_ev, y_ev)))
                if samples is not None:
                    samples[0].append(t_ev)
                    samples[1].append(y_ev.copy())
                    samples[2].append(interval)
                return Status.OK, "", t_ev, y_ev, events.fired(j)
            motors_new = (y_new.reshape(2, nq) @ motor_cols).tolist()
            record.work += work(t_old, motors_old, t_new, motors_new, dense or solver)
            motors_old = motors_new
            events.record_margins(record, g_new)
            if samples is not None:
                samples[0].append(t_new)
                samples[1].append(y_new.copy())
                samples[2].append(interval)
            g_old, r_old = g_new, r_new
        return Status.OK, "", solver.t, solver.y.copy(), None

    def _work(self, abs_u: np.ndarray, t_old: float, motors_old: list, t_new: float,
              motors_new: list, dense) -> float:
        """Motor work over one integrator step, sum_i |u_i| integral |theta_dot_i| dt (eq. 14).

        The integral is the total variation of theta_i = c_i . q: |delta theta| between the
        zeros of theta_dot, located on the dense output. ``motors_old``, ``motors_new`` are
        the motors' [theta, theta_dot] (two lists of floats) at the ends of the step; ``dense``
        the step's interpolant or the solver that makes it. theta_i and theta_dot_i on the
        dense output are sums over the non-zero c_i (:meth:`DenseStep.combination`: the
        same floats as c_i . y for the motors of a joint or a joint difference).
        """
        (theta_old, rate_old), (theta_new, rate_new) = motors_old, motors_new
        variation = [abs(b - a) for a, b in zip(theta_old, theta_new)]
        for i, (r_old, r_new) in enumerate(zip(rate_old, rate_new)):
            if r_old * r_new < 0.0 and abs_u[i] != 0.0:
                if isinstance(dense, LeanDOP853):
                    dense = dense.dense_output()
                theta_terms, rate_terms = self.motor_terms[i]
                t_zero = brentq(dense.combination, t_old, t_new, args=(rate_terms,),
                                xtol=EVENT_TIME_TOLERANCE)
                theta_zero = dense.combination(t_zero, theta_terms)
                variation[i] = abs(theta_zero - theta_old[i]) + abs(theta_new[i] - theta_zero)
        return float(abs_u @ np.array(variation))

    def _law_work(self, dyn, u_motors, t0, t_old, t_new, dense, record) -> float:
        """Motor work over one integrator step under the mode's law, sum_m integral
        |tau_m theta_dot_m| dt by LAW_WORK_NODES-point Gauss-Legendre on the dense output
        (the torques move with the state); the largest ask beyond an effort goes to
        ``record.clipped``."""
        if t_new <= t_old:
            return 0.0
        if isinstance(dense, LeanDOP853):
            dense = dense.dense_output()
        nodes, weights = np.polynomial.legendre.leggauss(LAW_WORK_NODES)
        half, mid = 0.5 * (t_new - t_old), 0.5 * (t_new + t_old)
        total = 0.0
        for node, weight in zip(nodes, weights):
            t = mid + half * node
            y = dense(t)
            q, v = y[:self.nq], y[self.nq:]
            torques, inside = dyn.law_torques(u_motors, q, v, t - t0)
            if not inside.all():
                asked = np.abs(u_motors + dyn.law.torque(q, v, t - t0)) - dyn.efforts
                record.clipped = max(record.clipped, float(asked.max()))
            total += weight * half * float(np.abs(torques * (dyn.motor_matrix.T @ v)).sum())
        return total

    def _store(self, segments, mode, dyn, samples_t, samples_y, samples_i, torques,
               t0) -> None:
        if segments is None or not samples_t:
            return
        t = np.array(samples_t)
        y = np.array(samples_y)
        q, v = y[:, :self.nq], y[:, self.nq:]
        u = torques[np.array(samples_i)]
        law = None
        if dyn.mode.law is not None:                 # the torques the law applied
            law = LawReplay(u, dyn.law_offsets.copy(), t0)
            u = np.array([dyn.law_torques(uu, qq, vv, tt - t0)[0]
                          for uu, qq, vv, tt in zip(u, q, v, t)])
        springs = np.array([dyn.spring_torque(qq) for qq in q])
        force = None
        if dyn.contact_frame is not None:
            force = np.array([dyn.contact_force(qq, vv, dyn.motor_matrix @ uu)
                              for qq, vv, uu in zip(q, v, u)])
        segments.append(Segment(mode, t, q, v, u, springs, force, law))

    # -- transitions ------------------------------------------------------------------
    def apply_transition(self, mode: str, out: _Outcome, record: StepRecord):
        """Check the transition's requirements and apply its resets in order."""
        tr = out.transition
        q, v = out.q.copy(), out.v.copy()
        for frame, minimum in tr.require_height:
            h = self.height(frame, q)
            if not h > minimum:
                return (Status.CLEARANCE, f"mode '{mode}': frame '{frame}' is {h:.3g} m above the "
                        f"terrain when '{tr.guard.describe()}' fired; expected more than "
                        f"{minimum:g} m", q, v)
        impulse = None
        for reset in tr.resets:
            jump = reset.apply(self.kinematics, q, v)
            if not jump.status.ok:
                return jump.status, jump.message, jump.q, jump.v
            q, v = jump.q, jump.v
            impulse = jump.impulse if jump.impulse is not None else impulse
        record.transitions.append(TransitionRecord(out.t, mode, tr.target, out.q.copy(),
                                                   out.v.copy(), q.copy(), v.copy(), impulse,
                                                   out.at_switch))
        return Status.OK, "", q, v


class _Events:
    """The events of one mode: its guards, then its height limits (height above terrain
    minus the allowed minimum), each a value that crosses from > 0 to <= 0 at its event.

    Guards with a ``watched_frame`` and the limits are frame heights: one kinematics pass
    gives them and their rates at every accepted step. Other guards are evaluated by their
    own :meth:`~hybridkit.events.base.Guard.value` (and :meth:`~.rate` if they have one).
    """

    def __init__(self, sim: Simulator, dyn: ModeDynamics):
        frame_id = sim.system.robot.frame_id
        self.sim, self.dyn, self.kin = sim, dyn, sim.kinematics
        self.events = []        # ("guard", tr) | ("limit", (f, m)) | ("stop", (j, side, k))
        #                         | ("range", k): joint k's stops (range_terms[k])
        self.min_times = []
        self.frames, offsets = [], []
        self.frame_of = {}                          # event index -> row of frames
        self.generic = []                           # event indices of guards without a frame
        for tr in dyn.mode.transitions:
            j = len(self.events)
            if tr.guard.watched_frame is not None:
                self.frame_of[j] = len(self.frames)
                self.frames.append(frame_id(tr.guard.watched_frame))
                offsets.append(0.0)
            else:
                self.generic.append(j)
            self.events.append(("guard", tr))
            self.min_times.append(tr.guard.min_time)
        for frame, minimum in dyn.mode.min_height:
            self.frame_of[len(self.events)] = len(self.frames)
            self.frames.append(frame_id(frame))
            offsets.append(minimum)
            self.events.append(("limit", (frame, minimum)))
            self.min_times.append(0.0)
        self.offsets = np.array(offsets)
        # stops holding locked joints: -side * (the lock's torque) >= 0, a stop only pushes
        for k, (joint, _, side) in enumerate(dyn.mode.locked):
            if side != 0:
                self.generic.append(len(self.events))
                self.events.append(("stop", (joint, side, k)))
                self.min_times.append(0.0)
        self.checks = list(enumerate(self.min_times))
        # the URDF's position limits, where neither a lock nor a joint_limit guard holds them
        # (a stop a joint_limit guard ends the mode on, until the guard's min_time), last and
        # checked in their own loop (``range_checks``): one event per joint, its distance to
        # the nearer of its stops (the two are a range apart, so the nearer does not change
        # within an integrator step)
        self.range_terms = _range_terms(sim.system, dyn.mode.name) if sim.joint_stops else []
        self.ranges = list(range(len(self.events), len(self.events) + len(self.range_terms)))
        self.events += [("range", k) for k in range(len(self.range_terms))]
        self.range_checks = [(j, term[4]) for j, term in zip(self.ranges, self.range_terms)]
        self.stops = [j for j, ev in enumerate(self.events) if ev[0] == "stop"]
        self.limits = [j for j, ev in enumerate(self.events) if ev[0] == "limit"]
        self.margin_frames = [(j, self.events[j][1][0]) for j in self.limits]
        guards = [j for j in self.generic if self.events[j][0] == "guard"]
        self.rated = [j for j in guards if self.events[j][1].guard.has_rate]
        self.switch_guards = [j for j in guards if self.events[j][1].guard.depends_on_torque]

    def guard(self, j: int):
        return self.events[j][1].guard

    def _heights(self, q: np.ndarray) -> list:
        sim = self.sim
        return (frame_heights(sim.model, sim.data, q, self.frames, sim.normal_world)
                - self.offsets).tolist()

    def _heights_and_rates(self, q: np.ndarray, v: np.ndarray) -> tuple[list, list]:
        """Frame event values (heights minus offsets, the floats of :meth:`_heights`) and
        their rates (m/s), one row per frame."""
        if not self.frames:
            return [], []
        sim = self.sim
        heights, rates = frame_heights_and_rates(sim.model, sim.data, q, v, self.frames,
                                                 sim.normal_world)
        return (heights - self.offsets).tolist(), rates

    def _with_generic(self, rows: list, q, v, tau, after_step: bool, gaps=None) -> list:
        """All event values in event order: the frame rows with the other guards' values and
        the joints' distances to their stops, the last events (``gaps``, if known)."""
        if self.ranges and gaps is None:
            gaps = self._range_gaps(q.tolist())
        if not self.generic:
            return rows + gaps if self.ranges else rows   # the frames' rows come first
        out = [0.0] * len(self.events)
        for j, row in self.frame_of.items():
            out[j] = rows[row]
        for j in self.generic:
            out[j] = self._generic_value(j, q, v, tau, after_step)
        if self.ranges:
            out[self.ranges[0]:] = gaps
        return out

    def _range_gaps(self, qs: list) -> list:
        """Each range event's value (:func:`_nearer_stop`) from q."""
        return [_nearer_stop(qs[index], lo, hi)[0] for _, index, lo, hi, _ in self.range_terms]

    def nearest_stop(self, k: int, q) -> tuple:
        """(joint, side, limit) of joint k's stop nearer at q."""
        joint, index, lo, hi, _ = self.range_terms[k]
        return (joint, -1, lo) if _nearer_stop(q[index], lo, hi)[1] > 0 else (joint, 1, hi)

    def _generic_value(self, j: int, q, v, tau, after_step: bool = False) -> float:
        kind, obj = self.events[j]
        if kind == "stop":
            _, side, k = obj
            return float(-side * self.dyn.lock_torques(q, v, tau)[k])
        return self.guard(j).value(self.kin, self.dyn, q, v, tau, after_step=after_step)

    def values(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> list:
        """All event values at (q, v) under the motor torque ``tau`` (floats)."""
        return self._with_generic(self._heights(q) if self.frames else [], q, v, tau, False)

    def values_and_rates(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray,
                         after_step: bool = False):
        """(:meth:`values`, rates by event index for the events that have one). With
        ``after_step``, (q, v) is the state an integrator step just reached (guards may read
        the step's last right-hand side evaluation there)."""
        heights, frame_rates = self._heights_and_rates(q, v)
        rates = {j: frame_rates[row] for j, row in self.frame_of.items()}
        for j in self.rated:
            rates[j] = self.guard(j).rate(self.kin, self.dyn, q, v, tau)
        gaps = None
        if self.ranges:
            qs, vs, gaps = q.tolist(), v.tolist(), []
            for j, (_, index, lo, hi, _) in zip(self.ranges, self.range_terms):
                below, above = qs[index] - lo, hi - qs[index]   # _nearer_stop, inlined: every
                if below < above:                                 # accepted step runs this
                    gaps.append(below + STOP_TOLERANCE)
                    rates[j] = vs[index]
                else:
                    gaps.append(above + STOP_TOLERANCE)
                    rates[j] = -vs[index]
        return self._with_generic(heights, q, v, tau, after_step, gaps), rates

    def value(self, j: int, y: np.ndarray, tau: np.ndarray) -> float:
        """Value of event ``j`` alone at y = [q, v] (the same float as in :meth:`values`)."""
        nq = self.sim.nq
        row = self.frame_of.get(j)
        if row is not None:
            return self._heights(y[:nq])[row]
        if self.events[j][0] == "range":
            _, index, lo, hi, _ = self.range_terms[j - self.ranges[0]]
            return _nearer_stop(float(y[index]), lo, hi)[0]
        return self._generic_value(j, y[:nq], y[nq:], tau)

    def rate(self, j: int, y: np.ndarray, tau: np.ndarray) -> float:
        """Rate of event ``j`` alone at y (frame rows: n . J v)."""
        nq = self.sim.nq
        row = self.frame_of.get(j)
        if row is None and self.events[j][0] == "range":
            _, index, lo, hi, _ = self.range_terms[j - self.ranges[0]]
            return _nearer_stop(float(y[index]), lo, hi)[1] * float(y[nq + index])
        if row is None:
            return self.guard(j).rate(self.kin, self.dyn, y[:nq], y[nq:], tau)
        sim = self.sim
        return frame_heights_and_rates(sim.model, sim.data, y[:nq], y[nq:], [self.frames[row]],
                                       sim.normal_world)[1][0]

    def fired_by_switch(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray):
        """The transition of the first torque-dependent guard that the new torque ``tau``
        drops to zero or below at a switch, or None."""
        for j in self.switch_guards:
            if self.guard(j).value(self.kin, self.dyn, q, v, tau) <= 0.0:
                return self.events[j][1]
        return None

    def interior_crossing(self, j: int, dense, lo: float, hi: float, tau):
        """End of the bracket of event ``j``'s first crossing inside [lo, hi], where its
        value is positive at both ends and its rate goes from negative to positive: the
        minimum of the interpolant (Brent's method on the rate), or None when the minimum is
        above zero (the frame passes over the terrain)."""
        rate = self.rate

        def fun(s):
            y = dense(s)
            return rate(j, y, _torque_at(tau, s, y))
        if not fun(lo) < 0.0 < fun(hi):             # the interpolant's end rates round
            return None                              # to a minimum at an end, above zero
        t_min = brentq(fun, lo, hi, xtol=EVENT_TIME_TOLERANCE, rtol=4 * np.finfo(float).eps)
        y_min = dense(t_min)
        return t_min if self.value(j, y_min, _torque_at(tau, t_min, y_min)) <= 0.0 else None

    def locate(self, j: int, dense, lo: float, hi: float, tau):
        """Crossing time of event ``j`` in [lo, hi] on the dense output (Brent's method), or
        None when the guard does not accept a crossing there (a scuff). ``tau`` is the
        generalised motor torque, or under a law the function (t, y) -> it."""
        value = self.value
        y_lo = dense(lo)
        f_lo = value(j, y_lo, _torque_at(tau, lo, y_lo))

        def fun(s):                                  # Brent's method starts at lo again
            if s == lo:
                return f_lo
            y = dense(s)
            return value(j, y, _torque_at(tau, s, y))
        t_root = lo if f_lo <= 0.0 else brentq(fun, lo, hi, xtol=EVENT_TIME_TOLERANCE,
                                               rtol=4 * np.finfo(float).eps)
        if self.events[j][0] == "guard" and not self.guard(j).accepts(
                self.kin, dense(t_root)[:self.sim.nq]):
            return None                              # not a crossing that counts: a scuff
        return t_root

    def fired(self, j: int) -> tuple:
        return self.events[j]

    def record_margins(self, record: StepRecord, values: list) -> None:
        margins = record.min_margin
        for j, frame in self.margin_frames:
            margins[frame] = min(margins.get(frame, np.inf), values[j])


def _torque_at(tau, t: float, y: np.ndarray) -> np.ndarray:
    """The generalised motor torque at (t, y): ``tau`` itself, or under a law ``tau(t, y)``."""
    return tau(t, y) if callable(tau) else tau


def _nearer_stop(x: float, lo: float, hi: float) -> tuple[float, float]:
    """(distance from x to the nearer of its stops lo, hi plus STOP_TOLERANCE, which a reset's
    rounding past a stop stays within; the sign s of that distance's rate, s dq): the value
    and rate of a range event."""
    below, above = x - lo, hi - x
    return (below + STOP_TOLERANCE, 1.0) if below < above else (above + STOP_TOLERANCE, -1.0)


def _range_terms(system: HybridSystem, mode: str) -> list:
    """(joint, index in q, lower, upper, until) per joint with a stop ``mode`` must keep it
    from (-inf / inf: no stop on that side; until: s into the mode, inf for always): the free
    stops of a joint together, a stop a joint_limit guard ends the mode on apart, until the
    guard's min_time."""
    terms, free = [], {}
    for joint, index, side, limit in system.joint_stops_in(mode):
        free.setdefault((joint, index), [-np.inf, np.inf])[(side + 1) // 2] = limit
    for (joint, index), (lo, hi) in free.items():
        terms.append((joint, index, lo, hi, np.inf))
    for joint, index, side, limit, until in system.guarded_stops_in(mode):
        terms.append((joint, index, limit if side < 0 else -np.inf,
                      limit if side > 0 else np.inf, until))
    return terms


def simulate(system: HybridSystem, x0: np.ndarray, u: np.ndarray, steps: int = 1, *,
             tolerances: Tolerances = Tolerances(), record: bool = True) -> HybridTrajectory:
    """Simulate ``steps`` steps of ``system`` from section state ``x0`` with controls ``u``.

    Returns a :class:`HybridTrajectory`; a failed step ends it with a failure status.
    """
    return Simulator(system, tolerances).run(x0, u, steps, record=record)
