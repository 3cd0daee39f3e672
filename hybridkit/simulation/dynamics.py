"""Continuous dynamics of one mode and the impact map, computed by Pinocchio.

State convention inside hybridkit: ``y = [q, v]`` of the Pinocchio model (nq = nv). The
equations are paper eqs. 2 and 4,

    M(q) a + h(q, v) = B u + tau_spring(q) + J_c(q)^T lambda,    J_c a + Jdot_c v = 0,

with the contact constraint solved by ``pinocchio.constraintDynamics`` (a point contact,
Baumgarte-stabilised so the anchored foot cannot drift) or, without contact, ``pinocchio.aba``.
A mode's locked joints are removed from the model (:mod:`hybridkit.simulation.locked`): its
dynamics run on the free coordinates, the locked ones at rest.
Springs act on s = C q: tau_spring = -C^T K (C q - rest). The impact map (eqs. 5-13) is
M (v+ - v-) = J^T Lambda, J v+ = 0, solved by ``pinocchio.impulseDynamics``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..model.terrain import PLANE_AXES, to_plane
from .locked import LockedJoints

if TYPE_CHECKING:
    from ..model.graph import HybridSystem

__all__ = ["ModeDynamics", "impact", "frame_acceleration", "frame_position", "frame_velocity",
           "frame_heights", "frame_heights_and_rates"]

BAUMGARTE_RATE = 40.0
"""Natural frequency (rad/s) of the critically damped contact-drift correction."""

FRICTION_FLOOR = 0.05
"""Friction ratios count only where N is at least this fraction of its stance maximum
(DESIGN.md section 2)."""


class ModeDynamics:
    """Right-hand side, contact force and energy of one mode of a :class:`HybridSystem`.

    Holds its own ``pin.Data`` (workspace); not thread-safe, cheap to create.
    """

    def __init__(self, system: HybridSystem, mode: str):
        self.system = system
        self.mode = system.modes[mode]
        robot = system.robot
        self.full_model = pin.Model(robot.model)
        self.full_model.gravity.linear = np.array([0.0, 0.0, -system.gravity])
        self.full_data = self.full_model.createData()
        self.nq = self.full_model.nq
        springs = robot.springs
        c = np.array([s.coefficients for s in springs]).reshape(len(springs), robot.nv)
        self.spring_matrix = c                                  # C, (n_springs, nv)
        self.spring_stiffness = self.mode.stiffness.copy()      # K
        self.spring_rest = np.array([s.rest for s in springs])
        self.spring_stiffness_matrix = c.T @ (self.spring_stiffness[:, None] * c)
        self.spring_offset = c.T @ (self.spring_stiffness * self.spring_rest)
        self.motor_matrix = system.motor_matrix()
        self.efforts = np.array([robot.motor(m).effort or np.inf for m in system.motors])
        self.contact_frame = self.mode.contact
        self.held = None
        if self.mode.locked:                                    # dynamics on the free joints
            self.held = held = LockedJoints(self.full_model, tuple(
                (j, value) for j, value, _ in self.mode.locked))
            self.model = held.model
            self.data = self.model.createData()
            free = held.free
            self._stiffness = self.spring_stiffness_matrix[np.ix_(free, free)]
            self._offset = (self.spring_offset - self.spring_stiffness_matrix @ held.q_locked)[free]
        else:
            self.model, self.data = self.full_model, self.full_data
            self._stiffness, self._offset = self.spring_stiffness_matrix, self.spring_offset
        self.constraints = None
        if self.contact_frame is not None:
            frame = self.model.frames[self.model.getFrameId(self.contact_frame)]
            cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, self.model, frame.parentJoint,
                                          frame.placement, 0, pin.SE3.Identity(),
                                          pin.LOCAL_WORLD_ALIGNED)
            gains = cm.m_baumgarte_parameters
            gains.Kp = BAUMGARTE_RATE ** 2
            gains.Kd = 2.0 * BAUMGARTE_RATE
            cm.setBaumgarteCorrectorParameters(gains)
            self.constraints = pin.StdVec_RigidConstraintModel()
            self.constraints.append(cm)
            self.constraint_data = pin.StdVec_RigidConstraintData()
            self.constraint_data.append(cm.createData())
            pin.initConstraintDynamics(self.model, self.data, self.constraints, self.constraint_data)
            self.prox = pin.ProximalSettings(1e-14, 1e-10, 20)
        self.normal = system.terrain.normal
        self.law = None if self.mode.law is None else self.mode.law.with_dynamics(self)
        """The mode's control law bound to these dynamics (None: torques open loop)."""
        self.law_offsets = np.zeros(0 if self.law is None else len(self.law.parameters))
        """The offsets of the law's declared parameters it was last set to (the graph's
        values: zeros)."""
        self.law_slice = system.law_slice(mode)
        """The entries of a step's controls u that offset this mode's law parameters (empty
        without: :meth:`HybridSystem.law_slice`)."""

    # -- contact ----------------------------------------------------------------------
    def set_anchor(self, p_world: np.ndarray) -> None:
        """Pin the contact frame at ``p_world`` (URDF world frame, 3-vector)."""
        cm = self.constraints[0]
        placement = pin.SE3.Identity()
        placement.translation = np.asarray(p_world, dtype=float)
        cm.joint2_placement = placement

    @property
    def anchor(self) -> np.ndarray:
        return self.constraints[0].joint2_placement.translation.copy()

    # -- forces -----------------------------------------------------------------------
    def spring_torque(self, q: np.ndarray) -> np.ndarray:
        """Generalised spring force -C^T K (C q - rest), shape (nv,)."""
        return self.spring_offset - self.spring_stiffness_matrix @ q

    def motor_torque(self, u: np.ndarray) -> np.ndarray:
        """Generalised motor force B u, shape (nv,)."""
        return self.motor_matrix @ u

    def acceleration(self, q: np.ndarray, v: np.ndarray, tau_motor: np.ndarray) -> np.ndarray:
        """Joint accelerations a; in a contact mode ``self.data.lambda_c`` holds the force."""
        if self.held is not None:
            free = self.held.free
            a = np.zeros(self.nq)
            a[free] = self._acceleration(q[free], v[free], tau_motor[free])
            return a
        return self._acceleration(q, v, tau_motor)

    def _acceleration(self, q, v, tau_motor):
        """:meth:`acceleration` on the dynamics model's coordinates (the free ones)."""
        tau = tau_motor + self._offset - self._stiffness @ q
        if self.constraints is None:
            return pin.aba(self.model, self.data, q, v, tau)
        return pin.constraintDynamics(self.model, self.data, q, v, tau, self.constraints,
                                      self.constraint_data, self.prox)

    def derivatives(self, q: np.ndarray, v: np.ndarray, tau_motor: np.ndarray):
        """Analytic derivatives of the accelerations (Pinocchio), springs folded into q.

        Returns ``(a, da_dq, da_dv, da_dtau, dlam)`` where ``dlam = (dl_dq, dl_dv, dl_dtau)``
        are the derivatives of the ground reaction (paper X, Y rows, shape (2, nv) each) in a
        contact mode, None without contact. A locked joint's rows and columns are zero.
        """
        if self.held is None:
            return self._derivatives(q, v, tau_motor)
        free, nv = self.held.free, self.nq
        a_r, dq_r, dv_r, dtau_r, dn_r = self._derivatives(q[free], v[free], tau_motor[free])
        block = np.ix_(free, free)
        a = np.zeros(nv)
        a[free] = a_r
        da_dq, da_dv, da_dtau = np.zeros((nv, nv)), np.zeros((nv, nv)), np.zeros((nv, nv))
        da_dq[block], da_dv[block], da_dtau[block] = dq_r, dv_r, dtau_r
        dn = None
        if dn_r is not None:
            dn = tuple(np.zeros((len(d), nv)) for d in dn_r)
            for full, reduced in zip(dn, dn_r):
                full[:, free] = reduced
        return a, da_dq, da_dv, da_dtau, dn

    def _derivatives(self, q, v, tau_motor):
        """:meth:`derivatives` on the dynamics model's coordinates."""
        tau = tau_motor + self._offset - self._stiffness @ q
        if self.constraints is None:
            a = pin.aba(self.model, self.data, q, v, tau).copy()
            da_dq, da_dv, da_dtau = pin.computeABADerivatives(self.model, self.data, q, v, tau)
            dn = None
        else:
            a = pin.constraintDynamics(self.model, self.data, q, v, tau, self.constraints,
                                       self.constraint_data, self.prox).copy()
            da_dq, da_dv, da_dtau, dl_dq, dl_dv, dl_dtau = pin.computeConstraintDynamicsDerivatives(
                self.model, self.data, self.constraints, self.constraint_data, self.prox)
            rows = list(PLANE_AXES)
            dl_dtau = np.array(dl_dtau[rows])
            dn = (dl_dq[rows] - dl_dtau @ self._stiffness, np.array(dl_dv[rows]), dl_dtau)
        da_dq = da_dq - da_dtau @ self._stiffness
        return a, da_dq, np.array(da_dv), np.array(da_dtau), dn

    def lock_torques(self, q: np.ndarray, v: np.ndarray, tau_motor: np.ndarray) -> np.ndarray:
        """Torque (N m, or N on a prismatic joint) each locked joint's lock applies to it,
        in the order of ``mode.locked``: the joint's row of M a + h - tau - J_c^T lambda in
        the full model (inverse dynamics, RNEA) with the mode's accelerations a."""
        if self.held is None:
            return np.zeros(0)
        a = self.acceleration(q, v, tau_motor)
        q_full = self.held.full(q)
        model, data = self.full_model, self.full_data
        tau = pin.rnea(model, data, q_full, v, a) - tau_motor - self.spring_torque(q_full)
        if self.contact_frame is not None:
            pin.computeJointJacobians(model, data, q_full)
            jac = pin.getFrameJacobian(model, data, model.getFrameId(self.contact_frame),
                                       pin.LOCAL_WORLD_ALIGNED)[:3]
            tau = tau - jac.T @ self.data.lambda_c[:3]
        return tau[self.held.locked]

    def flow(self, tau_motor: np.ndarray, *, in_place: bool = False):
        """A lean ``f(t, y) -> dy/dt`` for constant motor torque (the integrator's hot path).

        With ``in_place``, ``f(t, y, out)`` writes dy/dt into ``out`` (shape (2 nq,)) instead
        (:class:`~hybridkit.simulation.integrator.LeanDOP853` with ``in_place=True``). In a contact mode
        either leaves the contact force at y in ``self.data`` (:meth:`last_normal_force`).
        """
        if self.held is not None:
            return self._locked_flow(tau_motor, in_place)
        nq, model, data = self.nq, self.model, self.data
        tau_const = tau_motor + self.spring_offset
        stiffness = self.spring_stiffness_matrix.dot
        concatenate = np.concatenate
        if self.constraints is None:
            aba = pin.aba

            def f(_t, y):
                q, v = y[:nq], y[nq:]
                return concatenate((v, aba(model, data, q, v, tau_const - stiffness(q))))

            def f_in_place(_t, y, out):
                q, v = y[:nq], y[nq:]
                out[:nq] = v
                out[nq:] = aba(model, data, q, v, tau_const - stiffness(q))
        else:
            cms, cds, prox = self.constraints, self.constraint_data, self.prox
            dynamics = pin.constraintDynamics

            def f(_t, y):
                q, v = y[:nq], y[nq:]
                return concatenate((v, dynamics(model, data, q, v, tau_const - stiffness(q),
                                                cms, cds, prox)))

            def f_in_place(_t, y, out):
                q, v = y[:nq], y[nq:]
                out[:nq] = v
                out[nq:] = dynamics(model, data, q, v, tau_const - stiffness(q), cms, cds, prox)
        return f_in_place if in_place else f

    def _locked_flow(self, tau_motor, in_place):
        """:meth:`flow` of a mode with locked joints: the free coordinates' accelerations
        from the reduced model, the locked ones zero."""
        nq, free = self.nq, self.held.free
        rows = nq + free
        acceleration, tau_r = self._acceleration, tau_motor[free]

        def f_in_place(_t, y, out):
            out[:nq] = y[nq:]
            out[nq:] = 0.0
            out[rows] = acceleration(y[free], y[rows], tau_r)

        def f(_t, y):
            out = np.empty(2 * nq)
            f_in_place(_t, y, out)
            return out
        return f_in_place if in_place else f

    def variational_flow(self, tau_motor: np.ndarray, shape: tuple[int, int], cols: slice):
        """``f(t, z) -> dz/dt`` of the state with its sensitivities, z = [q, v, Phi.ravel()].

        Phi (``shape`` = (2 nq, n_columns)) is dy/d(parameters); its columns ``cols`` are the
        constant motor torques ``tau_motor`` comes from (tau_motor = B u):

            dPhi/dt = [[0, I], [da/dq, da/dv]] Phi + [0; (da/dtau B) in cols],

        with the derivatives from one Pinocchio call per evaluation. The springs' share of
        da/dq (tau = B u - C^T K (C q - rest): -da/dtau C^T K C) joins the torque columns, so
        the acceleration rows are one product [da/dq_0, da/dv, da/dtau] [Phi; B S - C^T K C
        Phi_q], S selecting ``cols`` (the hot path of the exact linearisation and of the
        shooting phases).
        """
        if self.held is not None:
            return self._locked_variational_flow(tau_motor, shape, cols)
        nq = nv = self.nq
        ny = 2 * nq
        model, data = self.model, self.data
        tau_const = tau_motor + self.spring_offset
        stiffness = self.spring_stiffness_matrix
        spring_force = stiffness.dot
        out = np.empty(ny + shape[0] * shape[1])
        dp = out[ny:].reshape(shape)
        dp_q, dp_v = dp[:nq], dp[nq:]
        jac = np.empty((nq, ny + nv))                    # [da/dq_0, da/dv, da/dtau]
        jac_q, jac_v, jac_tau = jac[:, :nq], jac[:, nq:ny], jac[:, ny:]
        ext = np.empty((ny + nv, shape[1]))              # [Phi; B S - C^T K C Phi_q]
        ext_p, ext_f = ext[:ny], ext[ny:]
        forcing = np.zeros((nv, shape[1]))
        forcing[:, cols] = self.motor_matrix
        matmul, subtract, copyto = np.matmul, np.subtract, np.copyto
        if self.constraints is None:
            derivatives = pin.computeABADerivatives

            def accelerations(q, v, tau):                # aba runs inside
                da_dq, da_dv, da_dtau = derivatives(model, data, q, v, tau)
                out[nq:ny] = data.ddq
                return da_dq, da_dv, da_dtau
        else:
            cms, cds, prox = self.constraints, self.constraint_data, self.prox
            dynamics = pin.constraintDynamics
            derivatives = pin.computeConstraintDynamicsDerivatives

            def accelerations(q, v, tau):
                out[nq:ny] = dynamics(model, data, q, v, tau, cms, cds, prox)
                return derivatives(model, data, cms, cds, prox)[:3]

        def f(_t, z):
            q, v = z[:nq], z[nq:ny]
            out[:nq] = v
            da_dq, da_dv, da_dtau = accelerations(q, v, tau_const - spring_force(q))
            copyto(jac_q, da_dq)
            copyto(jac_v, da_dv)
            copyto(jac_tau, da_dtau)
            p = z[ny:].reshape(shape)
            copyto(ext_p, p)
            subtract(forcing, matmul(stiffness, p[:nq]), out=ext_f)
            copyto(dp_q, p[nq:])
            matmul(jac, ext, out=dp_v)
            return out.copy()

        return f

    def _locked_variational_flow(self, tau_motor, shape, cols):
        """:meth:`variational_flow` of a mode with locked joints: the free coordinates' rows
        from the reduced model's derivatives (springs folded into da/dq), the locked rows
        zero (their rates and accelerations are)."""
        nq = self.nq
        ny = 2 * nq
        free = self.held.free
        rows = nq + free
        forcing = np.zeros((len(free), shape[1]))
        forcing[:, cols] = self.motor_matrix[free]
        tau_free = tau_motor[free]
        derivatives = self._derivatives
        out = np.zeros(ny + shape[0] * shape[1])
        dp = out[ny:].reshape(shape)

        def f(_t, z):
            q, v = z[:nq], z[nq:ny]
            a, da_dq, da_dv, da_dtau, _ = derivatives(q[free], v[free], tau_free)
            p = z[ny:].reshape(shape)
            out[:nq] = v
            out[rows] = a
            dp[:nq] = p[nq:]
            dp[rows] = da_dq @ p[free] + da_dv @ p[rows] + da_dtau @ forcing
            return out.copy()

        return f

    # -- a control law inside the mode (issue 30) ---------------------------------------
    def law_torques(self, u_motors: np.ndarray, q: np.ndarray, v: np.ndarray,
                    t_mode: float) -> tuple[np.ndarray, np.ndarray]:
        """(motor torques clip(u + tau_law(q, v, t_mode), -effort, effort), mask of the
        motors inside their efforts) under the mode's law, t_mode s into the mode."""
        return self.clipped(u_motors + self.law.torque(q, v, t_mode))

    def clipped(self, raw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(raw clipped to the efforts, mask of the motors inside them)."""
        torques = np.clip(raw, -self.efforts, self.efforts)
        return torques, torques == raw

    def law_flow(self, u_motors: np.ndarray, t0: float, *, in_place: bool = True):
        """``f(t, y, out)`` (in place; with ``in_place`` False ``f(t, y)`` returning it)
        under the mode's law, the mode entered at time t0 and ``u_motors`` the active
        interval's step-to-step torques (the law's analogue of :meth:`flow`)."""
        nq, law_torques, acceleration, motors = self.nq, self.law_torques, self.acceleration, \
            self.motor_matrix

        def f_in_place(t, y, out):
            q, v = y[:nq], y[nq:]
            out[:nq] = v
            out[nq:] = acceleration(q, v, motors @ law_torques(u_motors, q, v, t - t0)[0])
        if in_place:
            return f_in_place

        def f(t, y):
            out = np.empty_like(y)
            f_in_place(t, y, out)
            return out
        return f

    def set_law_parameters(self, offsets: np.ndarray) -> None:
        """Apply one step's offsets of the law's parameters declared as controls."""
        self.law = self.mode.law.with_parameters(offsets).with_dynamics(self)
        self.law_offsets = np.array(offsets, dtype=float)

    def apply_law_controls(self, u: np.ndarray) -> bool:
        """Set the law's parameters from a step's controls u (their entries
        :attr:`law_slice`); whether the mode has any."""
        if self.law_slice.stop == self.law_slice.start:
            return False
        self.set_law_parameters(u[self.law_slice])
        return True

    def law_variational_flow(self, u_motors: np.ndarray, shape: tuple[int, int], cols: slice,
                             law_cols: slice = slice(0, 0)):
        """:meth:`variational_flow` under the mode's law, t the time in the mode: the motor
        torque tau_m = u_m + tau_law(q, v, t) (inside its effort; a clipped motor's torque is
        constant) moves with the state, so

            dPhi_v/dt = da/dq Phi_q + da/dv Phi_v + da/dtau B D (S + dtau_law/dq Phi_q
                        + dtau_law/dv Phi_v),

        D the mask of unclipped motors, S selecting ``cols`` (the interval's controls); the
        columns ``law_cols`` (the law's parameters declared as controls) add dtau_law/dp."""
        nq = self.nq
        ny = 2 * nq
        motors, law = self.motor_matrix, self.law
        forcing = np.zeros((len(u_motors), shape[1]))  # S, and dtau_law/dp in law_cols
        forcing[:, cols] = np.eye(len(u_motors))
        parameters = law_cols.stop > law_cols.start

        def f(t, z):
            q, v = z[:nq], z[nq:ny]
            p = z[ny:].reshape(shape)
            tau_law, (dq_law, dv_law, _), dtau_dp = law.linearization(q, v, t, parameters)
            torques, inside = self.clipped(u_motors + tau_law)
            a, da_dq, da_dv, da_dtau, _ = self.derivatives(q, v, motors @ torques)
            if parameters:
                forcing[:, law_cols] = dtau_dp
            dtorque = inside[:, None] * (forcing + dq_law @ p[:nq] + dv_law @ p[nq:])
            out = np.empty(ny + shape[0] * shape[1])
            out[:nq], out[nq:ny] = v, a
            dp = out[ny:].reshape(shape)
            dp[:nq] = p[nq:]
            dp[nq:] = da_dq @ p[:nq] + da_dv @ p[nq:] + da_dtau @ motors @ dtorque
            return out

        return f

    def rhs(self, y: np.ndarray, tau_motor: np.ndarray) -> np.ndarray:
        """dy/dt for y = [q, v]."""
        q, v = y[:self.nq], y[self.nq:]
        return np.concatenate((v, self.acceleration(q, v, tau_motor)))

    def contact_force(self, q: np.ndarray, v: np.ndarray, tau_motor: np.ndarray) -> np.ndarray:
        """Ground reaction on the contact frame, paper (X, Y) components, N."""
        self.acceleration(q, v, tau_motor)
        return to_plane(self.data.lambda_c)

    def normal_force(self, q: np.ndarray, v: np.ndarray, tau_motor: np.ndarray) -> float:
        """Normal component N of the ground reaction (the take-off guard, paper 2.2)."""
        self.acceleration(q, v, tau_motor)
        return self.last_normal_force()

    def last_normal_force(self) -> float:
        """N at the state of the last :meth:`acceleration` or :meth:`flow` evaluation, as
        :meth:`normal_force` computes it there (without solving the dynamics again)."""
        lam = self.data.lambda_c
        return float(self.normal[0] * lam[PLANE_AXES[0]] + self.normal[1] * lam[PLANE_AXES[1]])

    # -- energy and momentum ----------------------------------------------------------
    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic + gravitational + spring energy (J)."""
        kinetic = pin.computeKineticEnergy(self.full_model, self.full_data, q, v)
        gravity = pin.computePotentialEnergy(self.full_model, self.full_data, q)
        stretch = self.spring_matrix @ q - self.spring_rest
        return float(kinetic + gravity + 0.5 * np.sum(self.spring_stiffness * stretch ** 2))

    def centre_of_mass(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Centre-of-mass position and velocity, paper (X, Y)."""
        pin.centerOfMass(self.full_model, self.full_data, q, v)
        return to_plane(self.full_data.com[0]).copy(), to_plane(self.full_data.vcom[0]).copy()

    def angular_momentum(self, q: np.ndarray, v: np.ndarray, point_plane: np.ndarray) -> float:
        """Angular momentum about a point (paper X, Y) in the plane, kg m^2/s, counter-clockwise
        positive in the paper's frame (that is about URDF -y)."""
        pin.computeCentroidalMomentum(self.full_model, self.full_data, q, v)
        h = self.full_data.hg                                 # about the centre of mass, world axes
        com, _ = self.centre_of_mass(q, v)
        p = np.array([com[0] - point_plane[0], 0.0, com[1] - point_plane[1]])
        about_point = h.angular + np.cross(p, h.linear)
        return float(-about_point[1])


def frame_position(model: pin.Model, data: pin.Data, frame_id: int, q: np.ndarray) -> np.ndarray:
    """Frame origin in the URDF world frame (3-vector)."""
    pin.forwardKinematics(model, data, q)
    return pin.updateFramePlacement(model, data, frame_id).translation.copy()


def frame_heights(model: pin.Model, data: pin.Data, q: np.ndarray, frame_ids,
                  direction: np.ndarray, *, jacobian: bool = False):
    """Components of frame origins along ``direction``, optionally with their gradients in q.

    ``direction`` is a unit 3-vector of the URDF world frame (:func:`~hybridkit.model.terrain.to_world`
    of a paper one): with the terrain normal these are the frames' heights above the terrain
    line (which passes through the origin), with its tangent their positions along it.
    Returns ``h`` (len(frame_ids),) and, with ``jacobian``, ``(h, dh_dq)``, ``dh_dq`` of
    shape (len(frame_ids), nv). One kinematics pass serves all frames.
    """
    update = pin.updateFramePlacement
    if not jacobian:
        pin.forwardKinematics(model, data, q)
        return np.array([update(model, data, f).translation for f in frame_ids]) @ direction
    pin.computeJointJacobians(model, data, q)
    h = np.array([update(model, data, f).translation for f in frame_ids]) @ direction
    dh_dq = np.array([direction @ pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:3]
                      for f in frame_ids])
    return h, dh_dq


def frame_heights_and_rates(model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray,
                            frame_ids, direction: np.ndarray) -> tuple[np.ndarray, list]:
    """:func:`frame_heights` (the same floats) and their time derivatives n . J v (m/s).

    One kinematics pass at (q, v) serves all frames; the rates are a list of floats.
    """
    pin.forwardKinematics(model, data, q, v)
    update, velocity, world = pin.updateFramePlacement, pin.getFrameVelocity, pin.LOCAL_WORLD_ALIGNED
    heights = np.array([update(model, data, f).translation for f in frame_ids]) @ direction
    return heights, [velocity(model, data, f, world).linear.dot(direction) for f in frame_ids]


def frame_velocity(model: pin.Model, data: pin.Data, frame_id: int, q: np.ndarray,
                   v: np.ndarray) -> np.ndarray:
    """Linear velocity of the frame origin in the URDF world frame (3-vector)."""
    pin.forwardKinematics(model, data, q, v)
    return pin.getFrameVelocity(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED).linear.copy()


def frame_acceleration(model: pin.Model, data: pin.Data, frame_id: int, q: np.ndarray,
                       v: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Classical linear acceleration of the frame origin in the URDF world frame (3-vector)."""
    pin.forwardKinematics(model, data, q, v, a)
    pin.updateFramePlacements(model, data)
    return pin.getFrameClassicalAcceleration(model, data, frame_id,
                                             pin.LOCAL_WORLD_ALIGNED).linear.copy()


def impact(model: pin.Model, data: pin.Data, frame_id: int, q: np.ndarray,
           v_before: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plastic impact of a frame with the ground (paper eqs. 5-10).

    Returns ``(v_after, impulse)``: the post-impact velocity, with the frame at rest, and the
    ground's impulse on the frame (paper X, Y components, N s).
    """
    pin.computeJointJacobians(model, data, q)
    jac = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)[list(PLANE_AXES)]
    v_after = pin.impulseDynamics(model, data, q, v_before, jac, 0.0, 0.0).copy()
    return v_after, np.asarray(data.impulse_c).copy()


def impact_derivatives(model: pin.Model, data: pin.Data, frame_id: int, q: np.ndarray,
                       v_before: np.ndarray):
    """Jacobians of the plastic impact map v+ = P(q) v- and of the impulse Lambda.

    Returns ``(dv+/dq, dv+/dv-, dLambda/dq, dLambda/dv-)``, the impulse rows in paper (X, Y).
    dv+/dv- = I - M^-1 J^T (J M^-1 J^T)^-1 J (the projection of eqs. 5-10); the rest from
    ``pinocchio.computeImpulseDynamicsDerivatives``.
    """
    frame = model.frames[frame_id]
    cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, frame.parentJoint,
                                  frame.placement, 0, pin.SE3.Identity(), pin.LOCAL_WORLD_ALIGNED)
    models = pin.StdVec_RigidConstraintModel()
    models.append(cm)
    datas = pin.StdVec_RigidConstraintData()
    datas.append(cm.createData())
    prox = pin.ProximalSettings(1e-14, 1e-12, 50)
    pin.initConstraintDynamics(model, data, models, datas)
    pin.impulseDynamics(model, data, q, v_before, models, datas, 0.0, prox)
    pin.computeImpulseDynamicsDerivatives(model, data, models, datas, 0.0, prox)
    dv_dq = np.array(data.ddq_dq).copy()
    rows = list(PLANE_AXES)
    dimpulse_dq = np.array(data.dlambda_dq)[rows].copy()
    dimpulse_dv = np.array(data.dlambda_dv)[rows].copy()
    m = pin.crba(model, data, q)
    m = np.triu(m) + np.triu(m, 1).T
    pin.computeJointJacobians(model, data, q)
    jac = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)[list(PLANE_AXES)]
    minv_jt = np.linalg.solve(m, jac.T)
    dv_dv = np.eye(model.nv) - minv_jt @ np.linalg.solve(jac @ minv_jt, jac)
    return dv_dq, dv_dv, dimpulse_dq, dimpulse_dv
