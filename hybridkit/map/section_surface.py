"""Perturbed starts that stay on the Poincare section's surface (issue 29 item 4).

A section state x* of a walker has its swing foot (the old stance foot) on the ground: the
guard that ended the previous step holds there. Perturbing x* entry by entry (the paper's
x* (1 + p)) moves that foot under or above the ground, a start no step can have. Here the
perturbed configuration is corrected, by the least change of the section's angles (Gauss-
Newton on the frames' heights, minimum norm), so that each frame that is on the ground at x*
is on it again; the rates are kept as perturbed. The anchor (the stance foot) is pinned by the
section itself; a runner's section (its swing foot in the air) has nothing to hold, so its
perturbed starts are unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .poincare import PoincareMap

__all__ = ["GROUNDED_HEIGHT", "SectionStart", "on_section_surface"]

GROUNDED_HEIGHT = 1e-9
"""A frame this close to the terrain at x* (m) is on the ground at the section."""


@dataclass(frozen=True)
class SectionStart:
    """A start put back on the section's surface: ``x``, the ``frames`` held on the ground
    and the ``correction`` ||x - x_perturbed|| (rad) it took."""

    x: np.ndarray
    frames: tuple[str, ...]
    correction: float

    def describe(self) -> str:
        return (f"kept on the section: {', '.join(self.frames)} on the ground (angles "
                f"corrected by {self.correction:.3g} rad)") if self.frames else ""


def grounded_frames(pmap: PoincareMap, x_star: np.ndarray) -> tuple[str, ...]:
    """The frames that are on the ground at x*, of those a step watches: the section mode's
    ``min_height`` frames and every guard's frame (a walker's feet), the anchor left out."""
    system, kin = pmap.system, pmap.simulator.kinematics
    frames = [frame for frame, _ in system.modes[system.section.mode].min_height]
    frames += [t.guard.frame for mode in system.modes.values() for t in mode.transitions
               if getattr(t.guard, "frame", None)]
    q, _ = pmap.section_map.to_full(x_star)
    held = [f for f in dict.fromkeys(frames) if f != system.section.anchor]
    return tuple(f for f in held if abs(kin.height(f, q)) <= GROUNDED_HEIGHT)


def on_section_surface(pmap: PoincareMap, x_star: np.ndarray, x: np.ndarray,
                       iterations: int = 20) -> SectionStart:
    """x with each frame on the ground at x* put back on the ground (see the module)."""
    x = np.asarray(x, dtype=float).copy()
    frames = grounded_frames(pmap, x_star)
    if not frames or not np.all(np.isfinite(x)):
        return SectionStart(x, (), 0.0)
    section, kin = pmap.section_map, pmap.simulator.kinematics
    k = len(section.independent)
    start = x.copy()
    for _ in range(iterations):
        q, _ = section.to_full(x)
        tangent = section.tangent(x)[:len(q), :k]              # dq / d(section angles)
        rows = [kin.height_gradient(f, q) for f in frames]
        heights = np.array([h for h, _ in rows])
        if np.max(np.abs(heights)) <= 1e-12:
            break
        jac = np.array([g for _, g in rows]) @ tangent
        x[:k] -= np.linalg.lstsq(jac, heights, rcond=None)[0]
    return SectionStart(x, frames, float(np.linalg.norm(x - start)))
