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
      controls: {knee_2_motor: [4]}   # optional: coefficients the step-to-step controls offset

With ``controls`` the listed Bezier coefficients (index from 0) are step-to-step controls too:
u's entries after the torques add to them, once a step (an event-based update of the
references, as HZD's outer loops do); d tau/d alpha_jk follows from d Phi/d alpha_jk = e_j
(-b_k'(s) sigma . a - b_k''(s) s_dot^2 - kp b_k(s) - kd b_k'(s) s_dot), b_k the Bernstein
polynomial of the coefficient.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import LawFailure, SimulationError
from .base import ControlLaw
from .bezier import BezierCurves
from .phase import Phase, read_phase
from .coefficients import CoefficientControls, coefficient_bases, offset_coefficients
from .reading import bezier_coefficients, controlled_coefficients, driven_row

__all__ = ["VirtualConstraintsLaw"]


@dataclass(frozen=True)
class VirtualConstraintsLaw(CoefficientControls, ControlLaw):
    """The graph's motor ``names``, ``indices`` of the driven ones, their output rows S
    (driven, nv), Bezier coefficients ``alphas`` (one array per output), the ``phase``, gains
    ``kp`` (1/s^2) and ``kd`` (1/s), the coefficients declared as step-to-step controls
    (``controlled``) and this step's ``offsets`` of them; ``dynamics`` is the mode's
    :class:`~hybridkit.simulation.dynamics.ModeDynamics` once bound (:meth:`with_dynamics`)."""

    kind = "virtual_constraints"
    keys = frozenset({"phase", "kp", "kd", "outputs", "controls"})

    names: tuple[str, ...]
    indices: tuple[int, ...]
    rows: np.ndarray
    alphas: tuple[np.ndarray, ...]
    phase: Phase
    kp: float
    kd: float
    controlled: tuple[tuple[int, int], ...] = ()
    """(output, coefficient) of each coefficient declared as a step-to-step control."""
    offsets: np.ndarray | None = None
    """The step's offsets of those coefficients (None: none applied)."""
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
            rows.append(driven_row(reader, entry, mpath, coordinates, indices[-1]))
            alphas.append(bezier_coefficients(reader, entry["bezier"], mpath + ("bezier",)))
        if np.linalg.matrix_rank(np.array(rows)) < len(rows):
            raise reader.src.error(path + ("outputs",), "expected outputs on independent "
                                   "coordinates (two outputs drive the same combination of "
                                   "joints, so no torque holds both)")
        controlled = controlled_coefficients(reader, doc.get("controls", {}),
                                             path + ("controls",),
                                             [motors[i] for i in indices], alphas)
        return cls(tuple(motors), tuple(indices), np.array(rows), tuple(alphas), phase, kp, kd,
                   controlled)

    def __post_init__(self):
        object.__setattr__(self, "_curves", BezierCurves(
            offset_coefficients(self.alphas, self.controlled, self.offsets)))
        if self.controlled:                    # each coefficient's Bernstein polynomial
            object.__setattr__(self, "_bases", BezierCurves(
                coefficient_bases(self.alphas, self.controlled)))

    def with_parameters(self, offsets):
        moved = super().with_parameters(offsets)
        return moved if self.dynamics is None else moved.with_dynamics(self.dynamics)

    def with_dynamics(self, dynamics) -> "VirtualConstraintsLaw":
        bound = replace(self, dynamics=dynamics)
        columns = dynamics.motor_matrix[:, list(self.indices)]
        object.__setattr__(bound, "_columns", columns)
        object.__setattr__(bound, "_torques", [c.copy() for c in columns.T])
        object.__setattr__(bound, "_zero", np.zeros(columns.shape[0]))
        return bound

    def _outputs(self, q, v, t, derivatives: int):
        """(s_dot, J, y, y_dot, [h, h', h'', ...]) at (q, v, t)."""
        s, s_dot = self.phase.value(q, t), self.phase.speed(v)
        h = self._curves(s, derivatives)
        jac = self.rows - np.outer(h[1], self.phase.row)
        return s_dot, jac, self.rows @ q - h[0], self.rows @ v - h[1] * s_dot, h

    def _bound(self):
        if self.dynamics is None:
            raise SimulationError("a virtual_constraints law runs inside its mode's dynamics "
                                  "(ModeDynamics binds it)")
        return self.dynamics

    def _solve(self, q, v, t):
        """(tau of the driven motors, s_dot, J, G, a_0) at (q, v, t)."""
        acceleration = self._bound().acceleration
        s_dot, jac, y, y_dot, h = self._outputs(q, v, t, 2)
        a0 = acceleration(q, v, self._zero)
        gain = np.column_stack([acceleration(q, v, c) for c in self._torques]) - a0[:, None]
        kappa = -h[2] * s_dot ** 2 + self.kp * y + self.kd * y_dot
        decoupling = jac @ gain
        if not np.isfinite(decoupling).all() or np.linalg.cond(decoupling) > 1e12:
            raise LawFailure(f"virtual_constraints: the decoupling matrix J G is singular at "
                             f"s = {self.phase.value(q, t):.4g} (the outputs cannot be driven "
                             f"independently there)")
        return -np.linalg.solve(decoupling, jac @ a0 + kappa), s_dot, jac, gain, a0

    def _motor_torque(self, driven):
        """The graph's motors' torques, (motors,), from the driven ones'."""
        out = np.zeros(len(self.names))
        out[list(self.indices)] = driven
        return out

    def torque(self, q, v, t):
        return self._motor_torque(self._solve(q, v, t)[0])

    def jacobian(self, q, v, t):
        return self._jacobian(q, v, t, self._solve(q, v, t))

    def parameter_jacobian(self, q, v, t):
        return self._parameter_jacobian(q, v, t, self._solve(q, v, t))

    def linearization(self, q, v, t, parameters=False):
        solved = self._solve(q, v, t)                 # one solve for the three
        return (self._motor_torque(solved[0]), self._jacobian(q, v, t, solved),
                self._parameter_jacobian(q, v, t, solved) if parameters else None)

    def _jacobian(self, q, v, t, solved):
        """:meth:`jacobian` from :meth:`_solve`'s result at (q, v, t)."""
        a, da_dq, da_dv, da_dtau, _ = self._bound().derivatives(q, v, self._columns @ solved[0])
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

    def _parameter_jacobian(self, q, v, t, solved):
        """:meth:`parameter_jacobian` from :meth:`_solve`'s result at (q, v, t)."""
        tau, s_dot, jac, gain, a0 = solved
        b = self._bases(self.phase.value(q, t), 2)
        sigma_a = self.phase.row @ (a0 + gain @ tau)
        outputs = [j for j, _ in self.controlled]
        dphi = np.zeros((len(self.indices), len(self.controlled)))
        dphi[outputs, np.arange(len(outputs))] = (-b[1] * sigma_a - b[2] * s_dot ** 2
                                                  - self.kp * b[0] - self.kd * b[1] * s_dot)
        out = np.zeros((len(self.names), len(self.controlled)))
        out[list(self.indices)] = -np.linalg.solve(jac @ gain, dphi)
        return out

    def describe(self):
        driven = ", ".join(self.names[i] for i in self.indices)
        controls = (f"; step-to-step controls {', '.join(self.parameters)}"
                    if self.controlled else "")
        return (f"virtual_constraints on {driven} (kp {self.kp:g}, kd {self.kd:g}) in "
                f"s = {self.phase.label}{controls}")
