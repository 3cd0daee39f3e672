"""``pd``: a PD servo of chosen motors' coordinates toward Bezier references in the mode's
normalised time (issue 30 item 1),

    tau_m = kp_m (h_m(s) - theta_m) + kd_m (h_m'(s) ds/dt - theta_dot_m),
    s = t / duration (clamped to [0, 1]; past it h_m(1) holds, ds/dt = 0),

theta_m = c_m . q the motor's coordinate (a joint, or a joint difference), h_m a Bezier
polynomial (:func:`~hybridkit.laws.bezier.bezier`). Other motors get no torque from it.
YAML::

    law:
      type: pd
      duration: 0.16                 # s, the phase variable's span
      motors:
        knee_2_motor: {kp: 200, kd: 10, bezier: [-1.2, -1.0, -0.6]}   # N m/rad, N m s/rad, rad
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import ControlLaw
from .bezier import bezier

__all__ = ["PDLaw"]


@dataclass(frozen=True)
class PDLaw(ControlLaw):
    """The graph's motor ``names``, ``indices`` of the driven ones among them, their ``rows`` c_m (driven, nv),
    gains ``kp``, ``kd`` (driven,), Bezier coefficients ``alphas`` (one array per motor) and
    the phase span ``duration`` (s)."""

    kind = "pd"
    keys = frozenset({"duration", "motors"})

    names: tuple[str, ...]
    indices: tuple[int, ...]
    rows: np.ndarray
    kp: np.ndarray
    kd: np.ndarray
    alphas: tuple[np.ndarray, ...]
    duration: float

    @classmethod
    def from_spec(cls, reader, doc, path, motors, coordinates):
        duration = reader.number(doc.get("duration"), path + ("duration",), positive=True) \
            if "duration" in doc else None
        if duration is None:
            raise reader.src.error(path, "expected 'duration: <s>', the span of the phase "
                                   "variable s = t / duration")
        table = doc.get("motors")
        if not isinstance(table, dict) or not table:
            raise reader.src.error(path + ("motors",), "expected a mapping of motor: {kp, kd, "
                                   "bezier} for at least one of the graph's motors "
                                   f"({', '.join(motors)})")
        indices, kp, kd, alphas = [], [], [], []
        for motor, entry in table.items():
            mpath = path + ("motors", motor)
            reader.name(motor, mpath, list(motors), "motor of the graph's controls")
            entry = reader.mapping(entry, mpath, {"kp", "kd", "bezier"}, {"kp", "kd", "bezier"})
            indices.append(list(motors).index(motor))
            kp.append(reader.number(entry["kp"], mpath + ("kp",), minimum=0.0))
            kd.append(reader.number(entry["kd"], mpath + ("kd",), minimum=0.0))
            coefficients = reader.sequence(entry["bezier"], mpath + ("bezier",))
            if len(coefficients) < 2:
                raise reader.src.error(mpath + ("bezier",), f"expected at least two Bezier "
                                       f"coefficients (rad or m), got {len(coefficients)}")
            alphas.append(np.array([reader.number(a, mpath + ("bezier", k))
                                    for k, a in enumerate(coefficients)]))
        return cls(tuple(motors), tuple(indices), np.asarray(coordinates)[indices],
                   np.array(kp), np.array(kd), tuple(alphas), duration)

    def _reference(self, t: float):
        """(h, dh/dt, d2h/dt2) of each driven motor at t (s into the mode)."""
        inside = 0.0 <= t <= self.duration
        s = min(max(t / self.duration, 0.0), 1.0)
        rate = 1.0 / self.duration if inside else 0.0
        h, dh, d2h = (np.array(c) for c in zip(*(
            (b[0][0], b[1][0], b[2][0]) for b in (bezier(a, s) for a in self.alphas))))
        return h, dh * rate, d2h * rate ** 2

    def torque(self, q, v, t):
        h, dh, _ = self._reference(t)
        out = np.zeros(len(self.names))
        out[list(self.indices)] = self.kp * (h - self.rows @ q) + self.kd * (dh - self.rows @ v)
        return out

    def jacobian(self, q, v, t):
        _, dh, d2h = self._reference(t)
        nv = self.rows.shape[1]
        n = len(self.names)
        dq, dv, dt = np.zeros((n, nv)), np.zeros((n, nv)), np.zeros(n)
        idx = list(self.indices)
        dq[idx] = -self.kp[:, None] * self.rows
        dv[idx] = -self.kd[:, None] * self.rows
        dt[idx] = self.kp * dh + self.kd * d2h
        return dq, dv, dt

    def describe(self):
        return (f"pd on {', '.join(self.names[i] for i in self.indices)} toward Bezier "
                f"references over {self.duration:g} s")
