"""Reset ``relabel``: swap coordinates, e.g. the legs' labels at touchdown (paper eqs. 11-12).

``swap`` lists pairs of joints; the swap must be a symmetry of the robot, M(Pq) = P M(q) P^T
(joints carrying identical bodies), which the spec reader checks on random configurations.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from .base import Jump, Reset

__all__ = ["Relabel"]


@dataclass(frozen=True)
class Relabel(Reset):
    """(q+, v+) = (q-[perm], v-[perm]); ``permutation[i]`` is the old index of new i."""

    kind = "relabel"
    keys = frozenset({"swap"})

    permutation: tuple[int, ...] = ()

    @classmethod
    def from_spec(cls, reader, doc, path):
        if "swap" not in doc:
            raise reader.src.error(path, "missing key 'swap' (a list of [joint, joint] pairs)")
        robot = reader.robot
        permutation = list(range(robot.nv))
        seen: set[str] = set()
        for i, pair in enumerate(reader.sequence(doc["swap"], path + ("swap",))):
            ppath = path + ("swap", i)
            if not isinstance(pair, list) or len(pair) != 2:
                raise reader.src.error(ppath, f"expected a pair [joint, joint], got {pair!r}")
            a, b = (reader.name(j, ppath + (k,), robot.joint_names, "joint")
                    for k, j in enumerate(pair))
            if {a, b} & seen or a == b:
                raise reader.src.error(ppath, "expected each joint in at most one pair")
            seen |= {a, b}
            ia, ib = robot.coordinate(a), robot.coordinate(b)
            permutation[ia], permutation[ib] = ib, ia
        if not is_symmetry(robot.model, permutation):
            raise reader.src.error(path + ("swap",), "expected a symmetry of the robot (swapped "
                                   "joints carrying identical bodies), got a swap that changes "
                                   "the mass matrix")
        return cls(permutation=tuple(permutation))

    def apply(self, kin, q, v) -> Jump:
        perm = np.array(self.permutation)
        return Jump(q[perm], v[perm])

    def jacobian(self, kin, q, v):
        nq = len(q)
        perm = np.array(self.permutation)
        step = np.zeros((2 * nq, 2 * nq))
        step[np.arange(nq), perm] = 1.0
        step[nq + np.arange(nq), nq + perm] = 1.0
        return q[perm], v[perm], step

    def relabel(self, perm):
        return perm[np.array(self.permutation)]


def is_symmetry(model: pin.Model, permutation) -> bool:
    """Whether relabelling by ``permutation`` maps the robot onto itself: M(Pq) = P M(q) P^T
    at three random configurations."""
    data = model.createData()
    rng = np.random.default_rng(0)
    perm = np.array(permutation)
    for _ in range(3):
        q = rng.uniform(-1.0, 1.0, model.nq)
        m_q = pin.crba(model, data, q).copy()
        m_pq = pin.crba(model, data, q[perm]).copy()
        m_q, m_pq = (np.triu(m) + np.triu(m, 1).T for m in (m_q, m_pq))
        if not np.allclose(m_pq, m_q[np.ix_(perm, perm)], rtol=1e-9, atol=1e-12):
            return False
    return True
