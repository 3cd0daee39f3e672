"""``virtual_constraints``: HZD outputs driven to zero by input-output linearisation
(Westervelt, Grizzle et al., Feedback Control of Dynamic Bipedal Robot Locomotion, 2007,
section 5.5; issue 30 item 1). The outputs are the driven motors' coordinates less their
Bezier references in the phase variable s (:mod:`hybridkit.laws.phase`),

    y = S q - h(s),   y_dot = J v + ...,   J = S - h'(s) sigma^T,

and the law's torque makes y_ddot = -kp y - kd y_dot in the mode's own dynamics (Pinocchio's
ABA, or its constrained dynamics in a contact mode, springs included), a = a_0 + G tau:

    tau = -(J G)^-1 (J a_0 + kappa),   kappa = -h''(s) s_dot^2 + kp y + kd y_dot,

a_0 the accelerations with no motor torque, G = da/dtau B_driven. The step-to-step controls u
add to tau (they move the outputs off zero). The Jacobians follow from the implicit function
theorem on Phi = J a(q, v, tau) + kappa = 0, with Pinocchio's analytic da/dq, da/dv.

YAML::

    law:
      type: virtual_constraints
      phase: {coordinates: {hip_1: 1, knee_1: 0.5}, start: 0.19, end: -0.2}
      kp: 400                      # 1/s^2
      kd: 40                       # 1/s
      outputs:
        knee_2_motor: {bezier: [-0.21, -0.4, -1.5, -0.7, -0.23]}   # rad
        ...
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import SimulationError
from .base import ControlLaw
from .bezier import BezierCurves
from .phase import Phase, read_phase

__all__ = ["VirtualConstraintsLaw"]


@dataclass(frozen=True)
class VirtualConstraintsLaw(ControlLaw):
    """The graph's motor ``names``, ``indices`` of the driven ones, their output rows S
    (driven, nv), Bezier coefficients ``alphas`` (one array per output), the ``phase``, gains
    ``kp`` (1/s^2) and ``kd`` (1/s); ``dynamics`` is the mode's
    :class:`~hybridkit.simulation.dynamics.ModeDynamics` once bound (:meth:`with_dynamics`)."""

    kind = "virtual_constraints"
    keys = frozenset({"phase", "kp", "kd", "outputs"})

    names: tuple[str, ...]
    indices: tuple[int, ...]
    rows: np.ndarray
    alphas: tuple[np.ndarray, ...]
    phase: Phase
    kp: float
    kd: float
    dynamics: object = None

    @classmethod
    def from_spec(cls, reader, doc, path, motors, coordinates):
        for key in ("phase", "kp", "kd", "outputs"):
            if key not in doc:
                raise reader.src.error(path, f"a virtual_constraints law needs '{key}:'")
        nv = np.asarray(coordinates).shape[1]
        phase = read_phase(reader, doc["phase"], path + ("phase",), nv)
        kp = reader.number(doc["kp"], path + ("kp",), minimum=0.0)
        kd = reader.number(doc["kd"], path + ("kd",), minimum=0.0)
        table = doc["outputs"]
        if not isinstance(table, dict) or not table:
            raise reader.src.error(path + ("outputs",), "expected a mapping of motor: {bezier: "
                                   "[...]} for at least one of the graph's motors "
                                   f"({', '.join(motors)})")
        indices, rows, alphas = [], [], []
        for motor, entry in table.items():
            mpath = path + ("outputs", motor)
            reader.name(motor, mpath, list(motors), "motor of the graph's controls")
            entry = reader.mapping(entry, mpath, {"bezier", "joint"}, {"bezier"})
            indices.append(list(motors).index(motor))
            row = np.asarray(coordinates)[indices[-1]].copy()
            if "joint" in entry:
                row = np.zeros(nv)
                row[reader.robot.coordinate(reader.joint(entry["joint"], mpath + ("joint",)))] = 1.0
            rows.append(row)
            coefficients = reader.sequence(entry["bezier"], mpath + ("bezier",))
            if len(coefficients) < 2:
                raise reader.src.error(mpath + ("bezier",), f"expected at least two Bezier "
                                       f"coefficients (rad or m), got {len(coefficients)}")
            alphas.append(np.array([reader.number(a, mpath + ("bezier", k))
                                    for k, a in enumerate(coefficients)]))
        return cls(tuple(motors), tuple(indices), np.array(rows), tuple(alphas), phase, kp, kd)

    def __post_init__(self):
        object.__setattr__(self, "_curves", BezierCurves(self.alphas))

    def with_dynamics(self, dynamics) -> "VirtualConstraintsLaw":
        bound = replace(self, dynamics=dynamics)
        columns = dynamics.motor_matrix[:, list(self.indices)]
        object.__setattr__(bound, "_columns", columns)
        object.__setattr__(bound, "_torques", [c.copy() for c in columns.T])
        object.__setattr__(bound, "_zero", np.zeros(columns.shape[0]))
        return bound

    def _outputs(self, q, v, t, derivatives: int):
        """(s_dot, J, y, y_dot, [h, h', h'', ...]) at (q, v, t)."""
        row = self.phase.row
        s, s_dot = row @ q + self.phase.rate * t + self.phase.offset, row @ v + self.phase.rate
        h = self._curves(s, derivatives)
        jac = self.rows - np.outer(h[1], row)
        return s_dot, jac, self.rows @ q - h[0], self.rows @ v - h[1] * s_dot, h

    def _bound(self):
        if self.dynamics is None:
            raise SimulationError("a virtual_constraints law runs inside its mode's dynamics "
                                  "(ModeDynamics binds it)")
        return self.dynamics

    def _driven_torque(self, q, v, t):
        """tau of the driven motors, (driven,)."""
        acceleration = self._bound().acceleration
        s_dot, jac, y, y_dot, h = self._outputs(q, v, t, 2)
        a0 = acceleration(q, v, self._zero)
        gain = np.column_stack([acceleration(q, v, c) for c in self._torques]) - a0[:, None]
        kappa = -h[2] * s_dot ** 2 + self.kp * y + self.kd * y_dot
        return -np.linalg.solve(jac @ gain, jac @ a0 + kappa)

    def torque(self, q, v, t):
        out = np.zeros(len(self.names))
        out[list(self.indices)] = self._driven_torque(q, v, t)
        return out

    def jacobian(self, q, v, t):
        dyn = self._bound()
        a, da_dq, da_dv, da_dtau, _ = dyn.derivatives(
            q, v, self._columns @ self._driven_torque(q, v, t))
        s_dot, jac, _, _, h = self._outputs(q, v, t, 3)
        sigma, sigma_t = self.phase.row, self.phase.rate
        sigma_a = float(sigma @ a)
        dphi_dq = (jac @ da_dq + self.kp * jac
                   - np.outer(h[2] * sigma_a + h[3] * s_dot ** 2 + self.kd * h[2] * s_dot, sigma))
        dphi_dv = jac @ da_dv + self.kd * jac - 2.0 * np.outer(h[2] * s_dot, sigma)
        dphi_dt = -sigma_t * (h[2] * sigma_a + h[3] * s_dot ** 2 + self.kp * h[1]
                              + self.kd * h[2] * s_dot)
        solved = -np.linalg.solve(jac @ da_dtau @ self._columns,
                                  np.column_stack((dphi_dq, dphi_dv, dphi_dt)))
        nv, n, idx = len(q), len(self.names), list(self.indices)
        dq, dv, dt = np.zeros((n, nv)), np.zeros((n, nv)), np.zeros(n)
        dq[idx], dv[idx], dt[idx] = solved[:, :nv], solved[:, nv:2 * nv], solved[:, -1]
        return dq, dv, dt

    def describe(self):
        driven = ", ".join(self.names[i] for i in self.indices)
        return (f"virtual_constraints on {driven} (kp {self.kp:g}, kd {self.kd:g}) in "
                f"s = {self.phase.label}")
