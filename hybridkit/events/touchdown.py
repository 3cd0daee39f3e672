"""Guard ``touchdown``: a frame reaches the terrain moving down (paper section 2.4).

g is the height of ``frame`` above the terrain line. ``min_time`` (s) ignores crossings
before that time in the mode. ``ahead_of`` (a frame) ignores crossings where ``frame`` is not
more than ``min_ahead`` (m) ahead of that frame along the terrain: the swing foot of a
straight-legged walker passes through the terrain beside the stance foot near mid-stance
(foot scuffing, ignored as is standard, as Drake's compass gait does with
max(collision, swing - stance)); only the heel strike in front counts. A crossing ignored
so is still a frame below the terrain: ``gait check`` reports it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import Guard, NlpRows

__all__ = ["Touchdown"]


@dataclass(frozen=True)
class Touchdown(Guard):
    """g = n . p_frame(q), the height of ``frame`` above the terrain (m)."""

    kind = "touchdown"
    keys = frozenset({"frame", "min_time", "ahead_of", "min_ahead"})

    frame: str = ""
    ahead_of: str | None = None
    min_ahead: float = 0.0

    @classmethod
    def from_spec(cls, reader, doc, path, contact):
        min_time = reader.number(doc.get("min_time", 0.0), path + ("min_time",), minimum=0.0)
        if "min_ahead" in doc and "ahead_of" not in doc:
            raise reader.src.error(path + ("min_ahead",), "min_ahead applies to touchdown guards "
                                   "with 'ahead_of: <frame>'; expected no 'min_ahead' here")
        if "frame" not in doc:
            raise reader.src.error(path, "missing key 'frame' (the frame that touches down)")
        frame = reader.frame(doc["frame"], path + ("frame",))
        model = reader.robot.model
        if model.frames[reader.robot.frame_id(frame)].parentJoint == 0:
            raise reader.src.error(path + ("frame",), f"frame '{frame}' is fixed to the world, "
                                   f"so it never moves onto the terrain; expected a frame of "
                                   f"the robot")
        ahead_of = doc.get("ahead_of")
        if ahead_of is not None:
            ahead_of = reader.frame(ahead_of, path + ("ahead_of",))
            if ahead_of == frame:
                raise reader.src.error(path + ("ahead_of",), f"expected a frame other than the "
                                       f"touching frame '{frame}'")
        min_ahead = reader.number(doc.get("min_ahead", 0.0), path + ("min_ahead",), minimum=0.0)
        return cls(min_time=min_time, frame=frame, ahead_of=ahead_of, min_ahead=min_ahead)

    @property
    def watched_frame(self) -> str:
        return self.frame

    def value(self, kin, dyn, q, v, tau, *, after_step=False):
        return kin.height(self.frame, q)

    def accepts(self, kin, q) -> bool:
        """A crossing counts only more than ``min_ahead`` ahead of ``ahead_of`` (if given)."""
        return self.ahead_of is None or kin.ahead(self.frame, self.ahead_of, q) > self.min_ahead

    def gradient(self, kin, dyn, q, v, torque):
        _, g_q = kin.height_gradient(self.frame, q)
        return np.concatenate((g_q, np.zeros_like(g_q))), np.zeros(len(torque))

    def nlp_rows(self, nlp, dyn, y_end, dy_end, torque, du, rows: NlpRows) -> None:
        """Height 0 at the phase's end (and, with ``ahead_of``, the crossing that counts)."""
        kin, nq = nlp.kinematics, dyn.nq
        h, dh = kin.height_gradient(self.frame, y_end[:nq])
        context = rows.family
        rows.family = f"{context}height of {self.frame} at touchdown (m, = 0)"
        rows.eq.append(h)
        rows.deq.append(np.concatenate((dh, np.zeros(nq))) @ dy_end)
        if self.ahead_of is not None:
            d, dd = kin.ahead_gradient(self.frame, self.ahead_of, y_end[:nq])
            rows.family = (f"{context}{self.frame} ahead of {self.ahead_of} at touchdown "
                           f"(m, minus {self.min_ahead:g})")
            rows.ineq.append(d - self.min_ahead)
            rows.dineq.append(np.concatenate((dd, np.zeros(nq))) @ dy_end)

    def kept_above(self):
        """The landing frame stays above the terrain until the guard, unless ``ahead_of``
        lets it cross elsewhere."""
        return () if self.ahead_of is not None else ((self.frame, 0.0),)

    def describe(self) -> str:
        return f"{self.kind}({self.frame})"
