"""The kinematic quantities of events and gait constraints, each with its gradient.

Heights of frame origins above the terrain line and distances along it, a frame's velocity
and acceleration along the terrain normal, the contact reaction and the rate at which its
normal part falls, the centre of mass's horizontal speed. The simulator, the exact
linearisation (saltation), the shooting NLP and the gait metrics all read them here.
Values are in the paper's plane (X along the running direction, Y up; DESIGN.md section 1);
gradients are with respect to q, y = [q, v] or a mode's motor torques.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..model.terrain import PLANE_AXES, to_plane, to_world
from .dynamics import frame_acceleration, frame_heights, frame_velocity

__all__ = ["Kinematics", "central_gradient"]


def central_gradient(fn, point: np.ndarray):
    """fn(point) and its gradient by central differences (relative step 1e-6): for the
    scalar rates whose analytic gradient would need second derivatives of the dynamics."""
    grad = np.zeros(len(point))
    for i in range(len(point)):
        h = 1e-6 * max(1.0, abs(point[i]))
        plus, minus = point.copy(), point.copy()
        plus[i] += h
        minus[i] -= h
        grad[i] = (fn(plus) - fn(minus)) / (2 * h)
    return fn(point), grad


class Kinematics:
    """The kinematics of one :class:`~hybridkit.model.graph.HybridSystem` on its terrain.

    Holds a Pinocchio ``data`` workspace (``model``, ``data``); frames are named. The mode
    dynamics ``dyn`` (:class:`~hybridkit.simulation.dynamics.ModeDynamics`) that some quantities need
    are passed in.
    """

    def __init__(self, system):
        self.system = system
        self.model = system.robot.model
        self.data = self.model.createData()
        self.normal = system.terrain.normal
        self.tangent = system.terrain.tangent
        self.normal_world = to_world(self.normal)
        self.tangent_world = to_world(self.tangent)
        self.frame_id = system.robot.frame_id

    # -- positions --------------------------------------------------------------------
    def position(self, frame: str, q: np.ndarray) -> np.ndarray:
        """Frame origin, paper (X, Y) (m)."""
        pin.forwardKinematics(self.model, self.data, q)
        return to_plane(pin.updateFramePlacement(self.model, self.data,
                                                 self.frame_id(frame)).translation.copy())

    def height(self, frame: str, q: np.ndarray) -> float:
        """Height of a frame origin above the terrain line (m)."""
        return float(frame_heights(self.model, self.data, q, [self.frame_id(frame)],
                                   self.normal_world)[0])

    def height_gradient(self, frame: str, q: np.ndarray) -> tuple[float, np.ndarray]:
        """The height and its gradient in q, shape (nv,)."""
        h, dh_dq = frame_heights(self.model, self.data, q, [self.frame_id(frame)],
                                 self.normal_world, jacobian=True)
        return float(h[0]), dh_dq[0]

    def ahead(self, frame: str, reference: str, q: np.ndarray) -> float:
        """How far ``frame`` is ahead of ``reference`` along the terrain (m)."""
        along = frame_heights(self.model, self.data, q,
                              [self.frame_id(frame), self.frame_id(reference)], self.tangent_world)
        return float(along[0] - along[1])

    def ahead_gradient(self, frame: str, reference: str, q: np.ndarray):
        """:meth:`ahead` and its gradient in q."""
        along, d_dq = frame_heights(self.model, self.data, q,
                                    [self.frame_id(frame), self.frame_id(reference)],
                                    self.tangent_world, jacobian=True)
        return float(along[0] - along[1]), d_dq[0] - d_dq[1]

    # -- rates ------------------------------------------------------------------------
    def normal_velocity(self, frame: str, q: np.ndarray, v: np.ndarray) -> float:
        """Velocity of a frame origin along the terrain normal (m/s, > 0 away from it)."""
        return float(self.normal @ to_plane(frame_velocity(self.model, self.data,
                                                           self.frame_id(frame), q, v)))

    def normal_velocity_gradient(self, frame: str, y: np.ndarray):
        """n . J(q) v and its gradient in y = [q, v]."""
        model, data = self.model, self.data
        nq = model.nq
        fid = self.frame_id(frame)
        q, v = y[:nq], y[nq:]
        rows = list(PLANE_AXES)
        normal = self.normal
        pin.computeJointJacobians(model, data, q)
        jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[rows]
        d_dq = np.zeros(nq)
        for k in range(nq):                       # (dJ/dq_k) v via the Jacobian's variation
            pin.computeJointJacobiansTimeVariation(model, data, q, np.eye(nq)[k])
            djac = pin.getFrameJacobianTimeVariation(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            d_dq[k] = normal @ (djac[rows] @ v)
        return float(normal @ (jac @ v)), np.concatenate((d_dq, normal @ jac))

    def normal_acceleration(self, dyn, frame: str, q: np.ndarray, v: np.ndarray,
                            torque: np.ndarray) -> float:
        """Acceleration of a frame origin along the terrain normal (m/s^2) under the mode
        dynamics ``dyn`` and motor torques ``torque`` (N m, one per motor)."""
        a = dyn.derivatives(q, v, dyn.motor_matrix @ torque)[0]
        acc = frame_acceleration(self.model, self.data, self.frame_id(frame), q, v, a)
        return float(self.normal @ to_plane(acc))

    def normal_acceleration_gradient(self, dyn, frame: str, y: np.ndarray,
                                     torque: np.ndarray):
        """:meth:`normal_acceleration` at y and its gradients in y and the torques (central
        differences of the analytic value)."""
        nq = dyn.nq

        def acceleration(p):
            return self.normal_acceleration(dyn, frame, p[:nq], p[nq:2 * nq], p[2 * nq:])

        value, grad = central_gradient(acceleration, np.concatenate((y, torque)))
        return value, grad[:len(y)], grad[len(y):]

    # -- contact ----------------------------------------------------------------------
    def reaction(self, dyn, y: np.ndarray, torque: np.ndarray, dy: np.ndarray,
                 du: np.ndarray):
        """Ground reaction of ``dyn``'s contact (paper X, Y, N) and its derivative along
        ``dy`` (d y / d z) and ``du`` (the torques' derivative, n_motors x nz)."""
        nq = dyn.nq
        q, v = y[:nq], y[nq:]
        _, _, _, _, (dl_dq, dl_dv, dl_dtau) = dyn.derivatives(q, v, dyn.motor_matrix @ torque)
        lam = to_plane(dyn.data.lambda_c).copy()
        dlam = dl_dq @ dy[:nq] + dl_dv @ dy[nq:] + (dl_dtau @ dyn.motor_matrix) @ du
        return lam, dlam

    def release_rate(self, dyn, y: np.ndarray, torque: np.ndarray,
                     torque_rate: np.ndarray | None = None):
        """(dN/dt, its gradients in y and in the torques, dN/dtau): dN/dt = dN/dq v + dN/dv a
        (+ dN/dtau tau_dot, with the motor torques' rate ``torque_rate`` under a law) along
        the flow (analytic), its gradients with tau_dot held by central differences of the
        analytic dN/dt, since they need second derivatives of the constrained dynamics that
        Pinocchio's Python API does not expose (error ~1e-9 relative); dN/dtau (motors,) is
        the coefficient of tau_dot."""
        nq = dyn.nq
        normal = self.normal
        rate_term = None if torque_rate is None else dyn.motor_matrix @ torque_rate

        def rate(p):
            yy, tau = p[:len(y)], dyn.motor_matrix @ p[len(y):]
            a, _, _, _, (dl_dq, dl_dv, dl_dtau) = dyn.derivatives(yy[:nq], yy[nq:], tau)
            value = normal @ (dl_dq @ yy[nq:] + dl_dv @ a)
            return float(value if rate_term is None else value + normal @ dl_dtau @ rate_term)

        value, grad = central_gradient(rate, np.concatenate((y, torque)))
        *_, (_, _, dl_dtau) = dyn.derivatives(y[:nq], y[nq:], dyn.motor_matrix @ torque)
        return value, grad[:len(y)], grad[len(y):], normal @ dl_dtau @ dyn.motor_matrix

    # -- centre of mass ---------------------------------------------------------------
    def com_speed(self, q: np.ndarray, v: np.ndarray) -> float:
        """Horizontal (paper X) velocity of the centre of mass (m/s)."""
        pin.centerOfMass(self.model, self.data, q, v)
        return float(to_plane(self.data.vcom[0])[0])

    def com_speed_gradient(self, section_map, x: np.ndarray):
        """The centre of mass's horizontal speed at the section state x and its gradient
        in x (through the section embedding ``section_map``)."""
        model, data = self.model, self.data
        q, v = section_map.to_full(x)
        tangent = section_map.tangent(x)
        pin.computeForwardKinematicsDerivatives(model, data, q, v, np.zeros(model.nv))
        pin.centerOfMass(model, data, q, v)
        dvcom_dq = pin.getCenterOfMassVelocityDerivatives(model, data)
        jcom = pin.jacobianCenterOfMass(model, data, q)
        row = PLANE_AXES[0]
        grad = dvcom_dq[row] @ tangent[:model.nq] + jcom[row] @ tangent[model.nq:]
        return float(data.vcom[0][row]), grad
