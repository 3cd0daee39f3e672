"""Starts that lie on the Poincare section's surface (issue 29 items 2 and 4).

The step that ends at the section leaves some frames on the ground: the foot that was in
contact in the mode before the section, under its new label (a walker's old stance foot is,
after the legs are relabelled, the swing foot, on the ground behind the new stance foot). A
runner lands from flight: nothing is left on the ground but the anchor. A section state whose
such frame is under or above the ground is no start a step can have: perturbing x* entry by
entry (the paper's x* (1 + p)) or drawing x at random puts the walker's swing foot there.

:func:`on_section_surface` corrects a perturbed x*, :func:`onto_section_surface` a random
draw, by the least change of the section's angles (Gauss-Newton, minimum norm) that puts the
frames back (on the ground; for a perturbed x*, at x*'s heights); the rates are kept (a
random draw's are also corrected, least norm, where they move such a frame into the ground).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..model.graph import HybridSystem
from .poincare import PoincareMap

__all__ = ["LIFT_SPEED", "SectionStart", "grounded_frames", "on_section_surface",
           "onto_section_surface", "behind_anchor", "relabelled"]

LIFT_SPEED = 0.05
"""Least speed (m/s) at which a random start's grounded frame leaves the ground: at rest on it
a foot would sink under gravity at once."""


@dataclass(frozen=True)
class SectionStart:
    """A start put back on the section's surface: ``x``, the ``frames`` held on the ground
    and the ``correction`` ||x - x_given|| it took."""

    x: np.ndarray
    frames: tuple[str, ...]
    correction: float

    def describe(self) -> str:
        return (f"kept on the section: {', '.join(self.frames)} on the ground (angles "
                f"corrected by {self.correction:.3g} rad)") if self.frames else ""


def _entering(system: HybridSystem):
    """(mode before the section, the transition from it into the section, the coordinate
    permutation of that transition's resets: new i <- old perm[i])."""
    before = system.modes[system.step_cycle()[-1]]
    entering = before.transitions[0]
    perm = np.arange(system.robot.nv)
    for reset in entering.resets:
        perm = reset.relabel(perm)
    return before, entering, perm


def grounded_frames(system: HybridSystem) -> tuple[str, ...]:
    """The frames the step leaves on the ground at the section, besides the anchor: the
    contact frame of the mode before the section, under the labels of the entering
    transition's resets (the frame at its position after them, found at random postures)."""
    before, entering, perm = _entering(system)
    if before.contact is None or entering.target != system.section.mode:
        return ()
    model = system.robot.model
    data = model.createData()
    rng = np.random.default_rng(0)
    candidates = [f.name for f in model.frames if f.type == pin.FrameType.BODY]   # links
    contact_id = model.getFrameId(before.contact)
    for _ in range(2):
        q = rng.uniform(-1.0, 1.0, model.nq)
        pin.framesForwardKinematics(model, data, q)
        target = data.oMf[contact_id].translation.copy()
        pin.framesForwardKinematics(model, data, q[perm])
        candidates = [f for f in candidates if np.linalg.norm(
            data.oMf[model.getFrameId(f)].translation - target) < 1e-9]
    return tuple(f for f in dict.fromkeys(candidates) if f != system.section.anchor)


def on_section_surface(pmap: PoincareMap, x_star: np.ndarray, x: np.ndarray) -> SectionStart:
    """x with each grounded frame (:func:`grounded_frames`) put back at its height at x*,
    the rates as given (perturbed starts of runs and basins)."""
    frames = grounded_frames(pmap.system)
    if not frames or not np.all(np.isfinite(x)):
        return SectionStart(np.asarray(x, dtype=float).copy(), (), 0.0)
    kin = pmap.simulator.kinematics
    q_star, _ = pmap.section_map.to_full(x_star)
    heights = np.array([kin.height(f, q_star) for f in frames])
    return _held(pmap, x, frames, heights, lift=None)


def onto_section_surface(pmap: PoincareMap, x: np.ndarray,
                         frames: tuple[str, ...] | None = None) -> SectionStart:
    """A random draw x with each grounded frame (``frames``, default
    :func:`grounded_frames`, which a caller drawing many starts computes once) on the ground,
    leaving it at LIFT_SPEED or faster (random starts of a cold solve)."""
    frames = grounded_frames(pmap.system) if frames is None else frames
    return _held(pmap, x, frames, np.zeros(len(frames)), lift=LIFT_SPEED) if frames else \
        SectionStart(np.asarray(x, dtype=float).copy(), (), 0.0)


def _held(pmap, x, frames, heights, lift, iterations: int = 20) -> SectionStart:
    """Gauss-Newton in the section's angles to the frames' ``heights``; with ``lift`` the
    rates are then corrected (least norm) so that none moves into the ground slower than
    ``lift`` upwards."""
    x = np.asarray(x, dtype=float).copy()
    start = x.copy()
    section, kin = pmap.section_map, pmap.simulator.kinematics
    k = len(section.independent)
    for _ in range(iterations):
        q, _ = section.to_full(x)
        dq_dx = section.tangent(x)[:len(q), :k]
        rows = [kin.height_gradient(f, q) for f in frames]
        gap = np.array([h for h, _ in rows]) - heights
        if not np.all(np.isfinite(gap)) or np.max(np.abs(gap)) <= 1e-12:
            break
        jac = np.array([g for _, g in rows]) @ dq_dx
        x[:k] -= np.linalg.lstsq(jac, gap, rcond=None)[0]
    if lift is not None:
        q, v = section.to_full(x)
        dq_dx = section.tangent(x)[:len(q), :k]           # v = dq_dx @ rates
        jac = np.array([kin.height_gradient(f, q)[1] for f in frames]) @ dq_dx
        rate = jac @ x[k:]
        short = np.minimum(rate - lift, 0.0)
        if np.any(short < 0):
            x[k:] -= np.linalg.lstsq(jac, short, rcond=None)[0]
    return SectionStart(x, tuple(frames), float(np.linalg.norm(x - start)))


def behind_anchor(pmap: PoincareMap, x: np.ndarray,
                  frames: tuple[str, ...] | None = None) -> bool:
    """Whether x's grounded frames (``frames``, default :func:`grounded_frames`) are where
    the entering touchdown left them: behind the anchor by at least its ``min_ahead`` when
    that guard asks the landing frame to be ahead (``ahead_of``); True when it asks nothing."""
    system = pmap.system
    guard = _entering(system)[1].guard
    if getattr(guard, "ahead_of", None) is None:
        return True
    q, _ = pmap.section_map.to_full(x)
    kin = pmap.simulator.kinematics
    frames = grounded_frames(system) if frames is None else frames
    return all(kin.ahead(system.section.anchor, f, q) >= guard.min_ahead for f in frames)


def relabelled(pmap: PoincareMap, x: np.ndarray) -> np.ndarray:
    """x under the entering transition's relabelling (a walker's legs swapped, the new
    stance foot pinned at the origin): a draw whose grounded foot is ahead has it behind."""
    perm = _entering(pmap.system)[2]
    q, v = pmap.section_map.to_full(x)
    return pmap.section_map.from_full(q[perm], v[perm])
