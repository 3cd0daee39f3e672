"""``pd``: a PD servo of chosen motors' coordinates toward references in the mode's time
(issue 30 item 1),

    tau_m = kp_m (h_m(t) - theta_m) + kd_m (h_m'(t) - theta_dot_m),

theta_m = c_m . q the motor's coordinate (a joint, or a joint difference), or with ``joint:
NAME`` that joint's coordinate (the motor then servoes another angle than its own, e.g. the
biped's hip motor, on the thigh difference, servoes the swing thigh's absolute angle). Other
motors get no torque from it. The reference h_m is either

- a Bezier polynomial in s = t / duration (:func:`~hybridkit.laws.bezier.bezier`; s clamped
  to [0, 1]: past the duration h_m(1) holds, with no rate), or in a ``phase:`` variable
  (:mod:`hybridkit.laws.phase`: time, or a configuration quantity such as a stance leg's
  angle, unclamped), tau_m = kp_m (h_m(s) - theta_m) + kd_m (h_m'(s) s_dot - theta_dot_m), or
- ``reference: nominal``: the gait's own step, theta_m(t) of the step from (x*, u*) in this
  mode (:mod:`hybridkit.laws.nominal`), so that on the orbit the law adds nothing and (x*,
  u*) stays a fixed point: the law only acts off it. The gait binds it when it is loaded.

YAML::

    law:
      type: pd
      duration: 0.16                 # s, the Bezier phase variable's span
      motors:
        knee_2_motor: {kp: 200, kd: 10, bezier: [-1.2, -1.0, -0.6]}   # N m/rad, N m s/rad, rad

    law: {type: pd, reference: nominal, motors: {hip_motor: {kp: 20, kd: 1, joint: hip_2}}}

    law:
      type: pd
      phase: {coordinates: {hip_1: 1, knee_1: 0.5}, start: 0.19, end: -0.2}
      motors:
        knee_2_motor: {kp: 200, kd: 10, bezier: [-0.2, -1.0, -0.3]}
      controls: {knee_2_motor: [2]}  # optional: coefficients the step-to-step controls offset

A Bezier reference's coefficients may be declared as step-to-step controls (``controls:``,
as for ``virtual_constraints``): u's entries after the torques offset them for the step
(event-based updates), d tau_m/d alpha_k = kp b_k(s) + kd b_k'(s) s_dot, b_k the
coefficient's Bernstein polynomial.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import SimulationError
from .base import ControlLaw
from .bezier import BezierCurves, bezier
from .phase import Phase, read_phase
from .coefficients import CoefficientControls, coefficient_bases, offset_coefficients
from .reading import bezier_coefficients, controlled_coefficients, driven_row

__all__ = ["PDLaw", "REFERENCES"]

REFERENCES = ("bezier", "nominal")
"""The reference kinds of a ``pd`` law."""


@dataclass(frozen=True)
class PDLaw(CoefficientControls, ControlLaw):
    """The graph's motor ``names``, ``indices`` of the driven ones among them, the rows
    ``rows`` c_m (driven, nv) of the coordinates they servo, gains ``kp``, ``kd`` (driven,),
    the ``reference`` kind, with Bezier coefficients ``alphas`` (one array per motor) and the
    phase span ``duration`` (s) or a ``phase`` variable (:mod:`hybridkit.laws.phase`), or the
    nominal ``track`` (t -> (h, dh/dt, d2h/dt2) of the driven motors; None until a
    gait binds it, :meth:`bound`); the coefficients declared as step-to-step controls
    (``controlled``, (output, coefficient)) and this step's ``offsets`` of them."""

    kind = "pd"
    keys = frozenset({"duration", "phase", "motors", "reference", "controls"})

    names: tuple[str, ...]
    indices: tuple[int, ...]
    rows: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    alphas: tuple[np.ndarray, ...] | None
    duration: float | None
    reference: str = "bezier"
    track: object = None
    phase: Phase | None = None
    controlled: tuple[tuple[int, int], ...] = ()
    offsets: np.ndarray | None = None

    @classmethod
    def from_spec(cls, reader, doc, path, motors, coordinates):
        reference = doc.get("reference", "bezier")
        reader.name(reference, path + ("reference",), list(REFERENCES), "reference kind")
        nominal = reference == "nominal"
        if nominal and "duration" in doc:
            raise reader.src.error(path + ("duration",), "a nominal reference lasts as the "
                                   "gait's own mode does; expected no duration")
        if nominal and "phase" in doc:
            raise reader.src.error(path + ("phase",), "a nominal reference follows the gait's "
                                   "own step in time; expected no phase")
        if "duration" in doc and "phase" in doc:
            raise reader.src.error(path + ("phase",), "expected either 'duration:' (s = t / "
                                   "duration, clamped) or 'phase:', not both")
        duration = reader.number(doc.get("duration"), path + ("duration",), positive=True) \
            if "duration" in doc else None
        phase = read_phase(reader, doc["phase"], path + ("phase",),
                           np.asarray(coordinates).shape[1]) if "phase" in doc else None
        if duration is None and phase is None and not nominal:
            raise reader.src.error(path, "expected 'duration: <s>', the span of the phase "
                                   "variable s = t / duration, or 'phase:'")
        table = doc.get("motors")
        if not isinstance(table, dict) or not table:
            raise reader.src.error(path + ("motors",), "expected a mapping of motor: {kp, kd, "
                                   "bezier} for at least one of the graph's motors "
                                   f"({', '.join(motors)})")
        indices, kp, kd, alphas, rows = [], [], [], [], []
        for motor, entry in table.items():
            mpath = path + ("motors", motor)
            reader.name(motor, mpath, list(motors), "motor of the graph's controls")
            keys = {"kp", "kd"} if nominal else {"kp", "kd", "bezier"}
            entry = reader.mapping(entry, mpath, keys | {"joint"}, keys)
            indices.append(list(motors).index(motor))
            rows.append(driven_row(reader, entry, mpath, coordinates, indices[-1]))
            kp.append(reader.number(entry["kp"], mpath + ("kp",), minimum=0.0))
            kd.append(reader.number(entry["kd"], mpath + ("kd",), minimum=0.0))
            if not nominal:
                alphas.append(bezier_coefficients(reader, entry["bezier"], mpath + ("bezier",)))
        if nominal and "controls" in doc:
            raise reader.src.error(path + ("controls",), "a nominal reference has no "
                                   "coefficients to offset; expected no controls")
        controlled = controlled_coefficients(reader, doc.get("controls", {}),
                                             path + ("controls",), list(table), alphas)
        return cls(tuple(motors), tuple(indices), np.array(rows),
                   np.array(kp), np.array(kd), None if nominal else tuple(alphas), duration,
                   reference, phase=phase, controlled=controlled)

    def __post_init__(self):
        if self.alphas is None:
            return
        moved = offset_coefficients(self.alphas, self.controlled, self.offsets)
        object.__setattr__(self, "_alphas", moved)
        if self.phase is not None:
            object.__setattr__(self, "_curves", BezierCurves(moved))
        if self.controlled:
            object.__setattr__(self, "_bases", coefficient_bases(self.alphas, self.controlled))

    def parameter_jacobian(self, q, v, t):
        """d tau/d(offsets): kp b_k(s) + kd b_k'(s) s_dot on coefficient k's motor."""
        if self.phase is not None:
            s, s_dot = self.phase.value(q, t), self.phase.speed(v)
        else:
            s = min(max(t / self.duration, 0.0), 1.0)
            s_dot = 1.0 / self.duration if 0.0 <= t <= self.duration else 0.0
        out = np.zeros((len(self.names), len(self.controlled)))
        for col, ((j, _), unit) in enumerate(zip(self.controlled, self._bases)):
            b, db, _ = bezier(unit, s)
            out[self.indices[j], col] = self.kp[j] * b[0] + self.kd[j] * db[0] * s_dot
        return out

    def bound(self, track) -> "PDLaw":
        """This law toward the nominal ``track`` (t -> (h, dh/dt, d2h/dt2), one entry per
        driven motor)."""
        return replace(self, track=track)

    def _reference(self, t: float, acceleration: bool = True):
        """(h, dh/dt, d2h/dt2) of each driven motor at t (s into the mode); a nominal
        reference leaves d2h/dt2 None without ``acceleration``."""
        if self.reference == "nominal":
            if self.track is None:
                raise SimulationError("a pd law toward the nominal step runs only with a gait "
                                      "(load_gait binds it to the gait's own step)")
            return self.track(t, acceleration)
        inside = 0.0 <= t <= self.duration
        s = min(max(t / self.duration, 0.0), 1.0)
        rate = 1.0 / self.duration if inside else 0.0
        h, dh, d2h = (np.array(c) for c in zip(*(
            (b[0][0], b[1][0], b[2][0]) for b in (bezier(a, s) for a in self._alphas))))
        return h, dh * rate, d2h * rate ** 2

    def _phase_terms(self, q, v, t, derivatives):
        """(s_dot, [h, h', ...]) of the driven motors in the phase variable."""
        return self.phase.speed(v), self._curves(self.phase.value(q, t), derivatives)

    def torque(self, q, v, t):
        if self.phase is not None:
            s_dot, h = self._phase_terms(q, v, t, 1)
            out = np.zeros(len(self.names))
            out[list(self.indices)] = (self.kp * (h[0] - self.rows @ q)
                                       + self.kd * (h[1] * s_dot - self.rows @ v))
            return out
        h, dh, _ = self._reference(t, acceleration=False)
        out = np.zeros(len(self.names))
        out[list(self.indices)] = self.kp * (h - self.rows @ q) + self.kd * (dh - self.rows @ v)
        return out

    def jacobian(self, q, v, t):
        if self.phase is not None:
            return self._phase_jacobian(q, v, t)
        _, dh, d2h = self._reference(t)
        nv = self.rows.shape[1]
        n = len(self.names)
        dq, dv, dt = np.zeros((n, nv)), np.zeros((n, nv)), np.zeros(n)
        idx = list(self.indices)
        dq[idx] = -self.kp[:, None] * self.rows
        dv[idx] = -self.kd[:, None] * self.rows
        dt[idx] = self.kp * dh + self.kd * d2h
        return dq, dv, dt

    def _phase_jacobian(self, q, v, t):
        """d tau/dq = kp (h' sigma^T - C) + kd h'' s_dot sigma^T, d tau/dv = kd (h' sigma^T -
        C), d tau/dt = sigma_t (kp h' + kd h'' s_dot)."""
        sigma, sigma_t = self.phase.row, self.phase.rate
        s_dot, h = self._phase_terms(q, v, t, 2)
        along = np.outer(h[1], sigma) - self.rows
        n, nv, idx = len(self.names), len(q), list(self.indices)
        dq, dv, dt = np.zeros((n, nv)), np.zeros((n, nv)), np.zeros(n)
        dq[idx] = self.kp[:, None] * along + np.outer(self.kd * h[2] * s_dot, sigma)
        dv[idx] = self.kd[:, None] * along
        dt[idx] = sigma_t * (self.kp * h[1] + self.kd * h[2] * s_dot)
        return dq, dv, dt

    def describe(self):
        driven = ", ".join(self.names[i] for i in self.indices)
        if self.phase is not None:
            return f"pd on {driven} toward Bezier references in s = {self.phase.label}"
        if self.reference == "nominal":
            return f"pd on {driven} toward the gait's own step"
        return f"pd on {driven} toward Bezier references over {self.duration:g} s"
