"""Event-driven simulation of a :class:`HybridSystem`, step by step (paper eq. 17).

A *step* starts at the Poincare section (entry of the section mode) and runs the mode graph
until it re-enters the section mode. In each mode the flow is integrated by an explicit
Runge-Kutta method of order 8 (DOP853) with dense output; guards and failure limits are
evaluated at every accepted step and their zero crossings located by Brent's method on the
dense output (to ~1e-14 s in time, limited by the integration tolerance in state). A frame
height (a touchdown guard, a height limit) can also dip below zero and come back between two
accepted steps: where its rate n . J v goes from negative to positive over a step, the
minimum of the interpolant is bracketed, and if it is not above zero the first crossing
before it is the event (no missed touchdowns, however short the excursion).

Failures (DESIGN.md section 1) are returned as a :class:`Status`, never raised.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

from .dynamics import (ModeDynamics, frame_heights, frame_heights_and_rates, frame_position,
                       impact)
from .graph import HybridSystem, Transition
from .integrator import LeanDOP853
from .results import HybridTrajectory, Segment, Status, TransitionRecord
from .section import SectionMap
from .terrain import to_plane, to_world

__all__ = ["Tolerances", "StepRecord", "Simulator", "simulate"]

EVENT_TIME_TOLERANCE = 1e-14
"""Absolute tolerance (s) of the root finder locating guard crossings on the dense output."""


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
    """

    durations: dict[str, float] = field(default_factory=dict)
    work: float = 0.0
    min_margin: dict[str, float] = field(default_factory=dict)
    transitions: list[TransitionRecord] = field(default_factory=list)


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

    def __init__(self, system: HybridSystem, tolerances: Tolerances = Tolerances()):
        self.system = system
        self.tolerances = tolerances
        self.dynamics = {name: ModeDynamics(system, name) for name in system.modes}
        self.section_map = SectionMap(system)
        self.model = system.robot.model
        self.data = self.model.createData()
        self.n_motors = len(system.motors)
        self.motor_rows = system.motor_matrix().T            # theta_dot = motor_rows @ v
        self.motor_cols = np.ascontiguousarray(self.motor_rows.T)   # (theta, theta_dot) rows
        self.motor_terms = [([(j, c) for j, c in enumerate(row.tolist()) if c != 0.0],
                             [(self.model.nq + j, c) for j, c in enumerate(row.tolist())
                              if c != 0.0])
                            for row in self.motor_rows]   # (theta, theta_dot) as y terms
        self.nq = self.model.nq
        self.normal_world = to_world(system.terrain.normal)
        self.tangent_world = to_world(system.terrain.tangent)
        self._mode_events: dict[str, _Events] = {}

    # -- geometry ---------------------------------------------------------------------
    def position(self, frame: str, q: np.ndarray) -> np.ndarray:
        """Frame position, paper (X, Y)."""
        return to_plane(frame_position(self.model, self.data, self.system.robot.frame_id(frame), q))

    def height(self, frame: str, q: np.ndarray) -> float:
        """Height of a frame above the terrain line (m)."""
        return float(frame_heights(self.model, self.data, q, [self.system.robot.frame_id(frame)],
                                   self.normal_world)[0])

    def ahead(self, guard, q: np.ndarray) -> bool:
        """Whether a guard's frame is more than ``min_ahead`` ahead of its ``ahead_of`` frame
        along the terrain (or the guard has no ``ahead_of``): crossings elsewhere do not fire."""
        if guard.ahead_of is None:
            return True
        frame_id = self.system.robot.frame_id
        along = frame_heights(self.model, self.data, q,
                              [frame_id(guard.frame), frame_id(guard.ahead_of)], self.tangent_world)
        return along[0] - along[1] > guard.min_ahead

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
            status, message, q, v, t = self.step(q, v, u[k], t, rec, segments if record else None)
            transitions += rec.transitions
            records.append(rec)
            if not status.ok:
                message = f"step {k}: {message}"
                break
            sections.append(self.section_map.from_full(q, v))
        return HybridTrajectory(tuple(segments), tuple(transitions), tuple(sections), status,
                                message, tuple(records))

    def step(self, q: np.ndarray, v: np.ndarray, u: np.ndarray, t: float, record: StepRecord,
             segments: list | None = None):
        """One step from the section: returns (status, message, q, v, t) at the next section."""
        u = np.asarray(u, dtype=float)
        if u.shape != (self.system.n_controls,):
            raise ValueError(f"u: expected {self.system.n_controls} controls, got shape {u.shape}")
        mode = self.system.section.mode
        while True:
            out = self.phase(mode, q, v, t, u, record, segments)
            record.durations[mode] = record.durations.get(mode, 0.0) + out.t - t
            if not out.status.ok:
                return out.status, out.message, out.q, out.v, out.t
            status, message, q, v = self.apply_transition(mode, out, record)
            t = out.t
            if not status.ok:
                return status, message, q, v, t
            mode = out.transition.target
            if mode == self.system.section.mode:
                return Status.OK, "", q, v, t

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
            if dyn.contact_frame is not None:
                force = dyn.normal_force(q, v, tau)
                if i == 0 and force <= 0.0:
                    return _Outcome(Status.NO_CONTACT_FORCE, f"mode '{mode}': normal force "
                                    f"{force:.6g} N at the start is not positive", q, v, t)
                if i > 0 and force <= 0.0:
                    release = self._release_transition(spec)
                    if release is not None:          # a torque switch drops N: take-off now
                        self._store(segments, mode, dyn, samples_t, samples_y, samples_i, torques)
                        return _Outcome(Status.OK, "", q.copy(), v.copy(), t, release, True)
            t_end = t_limit if i == n_int - 1 else min(t0 + (i + 1) * dt, t_limit)
            if t_end <= t:
                continue
            result = self._integrate(dyn, y, t, t_end, tau, abs_u, events, t0, record, samples,
                                     i)
            status, message, t, y, fired = result
            if not status.ok or fired is not None:
                self._store(segments, mode, dyn, samples_t, samples_y, samples_i, torques)
                q, v = y[:self.nq].copy(), y[self.nq:].copy()
                if not status.ok:
                    return _Outcome(status, f"mode '{mode}': {message}", q, v, t)
                kind, obj = fired
                if kind == "limit":
                    frame, minimum = obj
                    return _Outcome(Status.HEIGHT_LIMIT, f"mode '{mode}': frame '{frame}' went "
                                    f"below {minimum:g} m above the terrain at t = {t:.6f} s",
                                    q, v, t)
                return _Outcome(Status.OK, "", q, v, t, obj)
        self._store(segments, mode, dyn, samples_t, samples_y, samples_i, torques)
        return _Outcome(Status.TIMEOUT, f"mode '{mode}' lasted {spec.max_duration:g} s without "
                        f"a transition", y[:self.nq].copy(), y[self.nq:].copy(), t)

    @staticmethod
    def _release_transition(spec):
        return next((tr for tr in spec.transitions if tr.guard.kind == "contact_release"), None)

    def _integrate(self, dyn, y, t, t_end, tau, abs_u, events, t0, record, samples, interval):
        """Integrate one torque interval from (t, y) to ``t_end``, or to the first event.

        Events are checked at every accepted step (their values from one kinematics pass; N
        of a contact mode from the step's last stage, which the integrator evaluates at the
        new state) and their crossings located on the step's dense output, each from its own
        value alone. Returns (status, message, t, y, fired), ``fired`` None or (kind, payload).
        """
        nq = self.nq
        motor_cols = self.motor_cols
        solver = LeanDOP853(dyn.flow(tau, in_place=True), t, y, t_end, rtol=self.tolerances.rtol,
                            atol=self.tolerances.atol, in_place=True)
        g_old, r_old = events.values_and_rates(y[:nq], y[nq:], tau)
        events.record_margins(record, g_old)
        if samples is not None:
            samples[0].append(t)
            samples[1].append(y.copy())
            samples[2].append(interval)
        for j in events.limits:
            if g_old[j] <= 0.0:                      # already below a limit at the start
                return Status.OK, "", t, y, events.fired(j)
        motors_old = (y.reshape(2, nq) @ motor_cols).tolist()   # the motors' theta, theta_dot
        checks = events.checks
        isfinite = np.isfinite
        while solver.status == "running":
            t_old = solver.t
            message = solver.step()
            if solver.status == "failed" or not isfinite(solver.y).all():
                return Status.INTEGRATION, message or "non-finite state", solver.t, solver.y, None
            t_new, y_new = solver.t, solver.y
            g_new, r_new = events.values_after_step(y_new[:nq], y_new[nq:])
            dense, best = None, None
            for j, min_time in checks:
                if g_old[j] <= 0.0 or t_new - t0 < min_time:
                    continue
                t_cross = t_new
                if g_new[j] > 0.0:                   # no crossing at the step's ends: a dip?
                    row = events.frame_of.get(j)
                    if row is None or not r_old[row] < 0.0 < r_new[row]:
                        continue
                    if dense is None:
                        dense = solver.dense_output()
                    t_cross = events.interior_crossing(j, dense, t_old, t_new)
                    if t_cross is None:
                        continue
                if dense is None:
                    dense = solver.dense_output()
                t_root = events.locate(j, dense, max(t_old, t0 + min_time), t_cross, tau)
                if t_root is not None and (best is None or t_root < best[0]):
                    best = (t_root, j)
            if best is not None:
                t_ev, j = best
                y_ev = dense(t_ev)
                record.work += self._work(abs_u, t_old, motors_old, t_ev,
                                          (y_ev.reshape(2, nq) @ motor_cols).tolist(), dense)
                events.record_margins(record, events.values(y_ev[:nq], y_ev[nq:], tau))
                if samples is not None:
                    samples[0].append(t_ev)
                    samples[1].append(y_ev.copy())
                    samples[2].append(interval)
                return Status.OK, "", t_ev, y_ev, events.fired(j)
            motors_new = (y_new.reshape(2, nq) @ motor_cols).tolist()
            record.work += self._work(abs_u, t_old, motors_old, t_new, motors_new,
                                      dense or solver)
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

    def _store(self, segments, mode, dyn, samples_t, samples_y, samples_i, torques) -> None:
        if segments is None or not samples_t:
            return
        t = np.array(samples_t)
        y = np.array(samples_y)
        q, v = y[:, :self.nq], y[:, self.nq:]
        u = torques[np.array(samples_i)]
        springs = np.array([dyn.spring_torque(qq) for qq in q])
        force = None
        if dyn.contact_frame is not None:
            force = np.array([dyn.contact_force(qq, vv, dyn.motor_matrix @ uu)
                              for qq, vv, uu in zip(q, v, u)])
        segments.append(Segment(mode, t, q, v, u, springs, force))

    # -- transitions ------------------------------------------------------------------
    def apply_transition(self, mode: str, out: _Outcome, record: StepRecord):
        """Check the transition's requirements and apply its resets in order."""
        tr = out.transition
        q, v = out.q.copy(), out.v.copy()
        for frame, minimum in tr.require_height:
            h = self.height(frame, q)
            if not h > minimum:
                return (Status.CLEARANCE, f"mode '{mode}': frame '{frame}' is {h:.3g} m above the "
                        f"terrain when '{tr.guard.kind}' fired; expected more than {minimum:g} m",
                        q, v)
        impulse = None
        for reset in tr.resets:
            if reset.kind == "plastic_impact":
                fid = self.system.robot.frame_id(reset.frame)
                v, impulse = impact(self.model, self.data, fid, q, v)
                normal = float(self.system.terrain.normal @ impulse)
                if normal < 0.0:
                    return (Status.NEGATIVE_IMPULSE, f"touchdown of '{reset.frame}': normal "
                            f"impulse {normal:.6g} N s is negative", q, v)
            else:
                perm = np.array(reset.permutation)
                q, v = q[perm], v[perm]
        record.transitions.append(TransitionRecord(out.t, mode, tr.target, out.q.copy(),
                                                   out.v.copy(), q.copy(), v.copy(), impulse,
                                                   out.at_switch))
        return Status.OK, "", q, v


class _Events:
    """The events of one mode: guards (normal force, or height of the touching frame) and
    limits (height above terrain minus the allowed minimum), each a value that crosses from
    > 0 to <= 0 at its event, in the order of the mode's transitions then its limits.
    Frame heights share one forward-kinematics pass.
    """

    def __init__(self, sim: Simulator, dyn: ModeDynamics):
        frame_id = sim.system.robot.frame_id
        self.sim, self.dyn = sim, dyn
        self.events = []                            # (kind, payload, min_time)
        self.release = None                         # index of the contact-release guard
        frames, offsets = [], []
        for tr in dyn.mode.transitions:
            if tr.guard.kind == "contact_release":
                self.release = len(self.events)
            else:
                frames.append(frame_id(tr.guard.frame))
                offsets.append(0.0)
            self.events.append(("guard", tr, tr.guard.min_time))
        for frame, minimum in dyn.mode.min_height:
            frames.append(frame_id(frame))
            offsets.append(minimum)
            self.events.append(("limit", (frame, minimum), 0.0))
        self.frames, self.offsets = frames, np.array(offsets)
        self.frame_of = {}                          # event index -> row of frames
        for j, (kind, obj, _) in enumerate(self.events):
            if j != self.release:
                self.frame_of[j] = len(self.frame_of)
        self.limits = [j for j, ev in enumerate(self.events) if ev[0] == "limit"]
        self.margin_frames = [(j, self.events[j][1][0]) for j in self.limits]
        self.checks = [(j, ev[2]) for j, ev in enumerate(self.events)]
        self.ahead_ids = {j: (frame_id(ev[1].guard.frame), frame_id(ev[1].guard.ahead_of),
                              ev[1].guard.min_ahead)
                          for j, ev in enumerate(self.events)
                          if ev[0] == "guard" and ev[1].guard.ahead_of is not None}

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

    def values(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> list:
        """All event values at (q, v) under the motor torque ``tau`` (floats)."""
        out = self._heights(q) if self.frames else []
        if self.release is not None:
            out.insert(self.release, self.dyn.normal_force(q, v, tau))
        return out

    def values_and_rates(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray):
        """(:meth:`values`, the frame rows' rates) at (q, v)."""
        out, rates = self._heights_and_rates(q, v)
        if self.release is not None:
            out.insert(self.release, self.dyn.normal_force(q, v, tau))
        return out, rates

    def values_after_step(self, q: np.ndarray, v: np.ndarray):
        """:meth:`values_and_rates` at the state an integrator step just reached: N is the
        one of the step's last right-hand side evaluation, which was at that state."""
        out, rates = self._heights_and_rates(q, v)
        if self.release is not None:
            out.insert(self.release, self.dyn.last_normal_force())
        return out, rates

    def interior_crossing(self, j: int, dense, lo: float, hi: float):
        """End of the bracket of frame event ``j``'s first crossing inside [lo, hi], where its
        value is positive at both ends and its rate goes from negative to positive: the
        minimum of the interpolant (Brent's method on the rate), or None when the minimum is
        above zero (the frame passes over the terrain)."""
        sim, frame, nq = self.sim, self.frames[self.frame_of[j]], self.sim.nq
        model, data, normal = sim.model, sim.data, sim.normal_world

        def rate(s):
            y = dense(s)
            return frame_heights_and_rates(model, data, y[:nq], y[nq:], [frame], normal)[1][0]
        if not rate(lo) < 0.0 < rate(hi):           # the interpolant's end rates round
            return None                              # to a minimum at an end, above zero
        t_min = brentq(rate, lo, hi, xtol=EVENT_TIME_TOLERANCE, rtol=4 * np.finfo(float).eps)
        return t_min if self.value(j, dense(t_min), None) <= 0.0 else None

    def value(self, j: int, y: np.ndarray, tau: np.ndarray) -> float:
        """Value of event ``j`` alone at y = [q, v] (the same float as in :meth:`values`)."""
        nq = self.sim.nq
        if j == self.release:
            return self.dyn.normal_force(y[:nq], y[nq:], tau)
        return self._heights(y[:nq])[self.frame_of[j]]

    def locate(self, j: int, dense, lo: float, hi: float, tau: np.ndarray):
        """Crossing time of event ``j`` in [lo, hi] on the dense output (Brent's method), or
        None when a guard's frame is not ahead of its reference frame there (a scuff)."""
        value = self.value
        f_lo = value(j, dense(lo), tau)

        def fun(s):                                  # Brent's method starts at lo again
            return f_lo if s == lo else value(j, dense(s), tau)
        t_root = lo if f_lo <= 0.0 else brentq(fun, lo, hi, xtol=EVENT_TIME_TOLERANCE,
                                               rtol=4 * np.finfo(float).eps)
        ahead = self.ahead_ids.get(j)
        if ahead is not None:
            sim = self.sim
            frame, reference, min_ahead = ahead
            along = frame_heights(sim.model, sim.data, dense(t_root)[:sim.nq], [frame, reference],
                                  sim.tangent_world)
            if not along[0] - along[1] > min_ahead:
                return None                          # behind the reference frame: a scuff
        return t_root

    def fired(self, j: int) -> tuple:
        return self.events[j][0], self.events[j][1]

    def record_margins(self, record: StepRecord, values: list) -> None:
        margins = record.min_margin
        for j, frame in self.margin_frames:
            margins[frame] = min(margins.get(frame, np.inf), values[j])


def simulate(system: HybridSystem, x0: np.ndarray, u: np.ndarray, steps: int = 1, *,
             tolerances: Tolerances = Tolerances(), record: bool = True) -> HybridTrajectory:
    """Simulate ``steps`` steps of ``system`` from section state ``x0`` with controls ``u``.

    Returns a :class:`HybridTrajectory`; a failed step ends it with a failure status.
    """
    return Simulator(system, tolerances).run(x0, u, steps, record=record)
