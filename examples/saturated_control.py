"""A user controller outside the library: DLQR whose torques respect the motors' limits.

Named in a spec as ``saturated_control:SaturatedDLQR`` (see saturated_dlqr.yaml beside this
file); hybridkit imports this module from the spec's folder, so no library change is needed::

    hybridkit run gaits/running_level.json --controller examples/saturated_dlqr.yaml --perturb=-0.05 --steps 40
    hybridkit table3 gaits/running_level.json --controller examples/saturated_dlqr.yaml

Clipping a plain DLQR law to +-limit fails on gaits whose u* sits at the limit (the shipped
ones do): the clipped channels can push one way only. Here a channel with less than
``margin`` N m of headroom at u* is weighted by ``saturated_R`` instead of ``R``, so the design
leans on the motors that have headroom, and every torque is then clipped to +-``limit``.
From -5 % it settles at step 30 on the default gait; from +5 % the robot falls in its first
steps (a touchdown asks the ground to pull), where the unclipped DLQR keeps running on
torques beyond the efforts.
"""

from __future__ import annotations

import control
import numpy as np

from hybridkit.controllers import DesignError, StateFeedback


class SaturatedDLQR(StateFeedback):
    """u = clip(u* - K dx, -limit, limit) with K from dlqr(A, B, Q, R_i).

    Parameters: ``Q`` (8 diagonal entries), ``R`` (torque weight, 1/(N m)^2), ``limit`` (N m,
    the URDF motors' effort), ``margin`` (N m, default 1), ``saturated_R`` (default 100 R).
    """

    def design(self, A, B):
        n = B.shape[0]
        limit = float(self.params["limit"])
        if limit <= 0:
            raise DesignError(f"limit: expected a positive torque (N m), got {limit:g}")
        if np.any(np.abs(self.u_star) > limit * (1 + 1e-6)):
            raise DesignError(f"limit: the gait's u* exceeds +-{limit:g} N m")
        q = np.diag(np.broadcast_to(np.asarray(self.params["Q"], dtype=float), (n,)))
        r = float(self.params["R"])
        at_limit = np.abs(self.u_star) > limit - float(self.params.get("margin", 1.0))
        weights = np.where(at_limit, float(self.params.get("saturated_R", 100 * r)), r)
        k, _, _ = control.dlqr(A, B, q, np.diag(weights))
        self.K = np.asarray(k)
        if np.max(np.abs(np.linalg.eigvals(A - B @ self.K))) >= 1.0:
            raise DesignError("the unsaturated closed loop is not stable")

    def control(self, k, x):
        limit = float(self.params["limit"])
        return np.clip(super().control(k, x), -limit, limit)
