"""Guard ``contact_release``: the mode's contact lets go when the normal ground reaction N
reaches zero (paper section 2.2, take-off).

N depends on the motor torques, so a torque switch that drops it to zero or below is the
take-off itself (DESIGN.md section 1). In the gait NLP the phase ends at N = 0 with N falling
at least at ``min_release_rate``; ``gait check`` reports the released frame's acceleration
away from the terrain just after the release (whether it rises or scuffs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Guard, NlpRows

__all__ = ["ContactRelease"]


@dataclass(frozen=True)
class ContactRelease(Guard):
    """g = N, the normal component of the ground reaction on ``frame`` (the mode's contact)."""

    kind = "contact_release"
    keys = frozenset({"min_time", "frame"})
    depends_on_torque = True

    frame: str = ""

    @classmethod
    def from_spec(cls, reader, doc, path, contact):
        min_time = reader.number(doc.get("min_time", 0.0), path + ("min_time",), minimum=0.0)
        if contact is None:
            raise reader.src.error(path + ("type",), "contact_release needs a mode with a contact; "
                                   "expected 'contact: <frame>' in this mode, got no contact")
        if "frame" in doc:
            raise reader.src.error(path + ("frame",), "contact_release takes the mode's contact; "
                                   "expected no 'frame'")
        return cls(min_time=min_time, frame=contact)

    def value(self, kin, dyn, q, v, tau, *, after_step=False):
        return dyn.last_normal_force() if after_step else dyn.normal_force(q, v, tau)

    def gradient(self, kin, dyn, q, v, torque):
        _, _, _, _, (dn_dq, dn_dv, dn_dtau) = dyn.derivatives(q, v, dyn.motor_matrix @ torque)
        normal = kin.normal
        return (np.concatenate((normal @ dn_dq, normal @ dn_dv)),
                normal @ dn_dtau @ dyn.motor_matrix)

    def nlp_rows(self, nlp, dyn, y_end, dy_end, torque, du, rows: NlpRows, *,
                 torque_rate=None) -> None:
        """N = 0 at the phase's end, crossing zero from above: dN/dt <= -min_release_rate,
        dN/dt including dN/dtau tau_dot under a law (``torque_rate``)."""
        kin, normal = nlp.kinematics, nlp.kinematics.normal
        weight = nlp.system.robot.total_mass * nlp.system.gravity
        lam, dlam = kin.reaction(dyn, y_end, torque, dy_end, du)
        context = rows.family
        rows.family = f"{context}normal force of {self.frame} at take-off (body weights, = 0)"
        rows.eq.append(normal @ lam / weight)
        rows.deq.append(normal @ dlam / weight)
        tau_dot, dtau_dot = (None, None) if torque_rate is None else torque_rate
        rate, drate_dy, drate_du, dn_dtau = kin.release_rate(dyn, y_end, torque, tau_dot)
        drate = drate_dy @ dy_end + drate_du @ du
        if dtau_dot is not None:
            drate = drate + dn_dtau @ dtau_dot
        rows.family = (f"{context}normal force of {self.frame} falling at take-off (-dN/dt - "
                       f"{nlp.spec.min_release_rate:g} N/s, body weights)")
        rows.ineq.append((-rate - nlp.spec.min_release_rate) / weight)
        rows.dineq.append(-drate / weight)

    def margins(self, sim, record, u, out) -> None:
        """``lift_off[frame]``: the released frame's normal acceleration (m/s^2) just after
        the release, under the next mode's dynamics and first torques (it leaves at rest, so
        this decides whether it rises or scuffs)."""
        dyn = sim.dynamics[record.target]
        torque = sim.system.phase_torques(record.target, u)[0][0]
        out["lift_off"][self.frame] = sim.kinematics.normal_acceleration(
            dyn, self.frame, record.q_after, record.v_after, torque)
