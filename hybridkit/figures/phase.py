"""Phase portrait of one thigh, theta vs theta_dot (paper Figures 3, 7-9, 11 and 12).

The paper follows one physical leg, "leg BH", the stance leg of the first step: its curve is
P-Q while it stands, Q-R in flight, R-S while it swings (the other leg stands), S-P in
flight, where P is its touchdown (section, just after the impact), Q its take-off, R the
other leg's touchdown and S the other leg's take-off. A cycle of the leg spans two steps;
touchdowns change the velocities instantly (vertical green lines; the angle is continuous).
Leg relabelling at touchdown moves the leg's coordinate (q1 <-> q3): it is followed through
the permutations of the graph's relabel resets.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import lcm

import numpy as np

from ..simulation.trajectory import (
    Trajectory,
    as_source,
    dense_samples,
    gait_trajectory,
    trajectory_of,
)
from .output import new_axes

__all__ = ["PhaseCurve", "PhaseData", "PhaseEvent", "phase_data", "phase_portrait"]


@dataclass(frozen=True)
class PhaseEvent:
    """Event ``letter`` (P, Q, R or S) of step ``k`` at ``time``: theta (rad), theta_dot (rad/s)."""

    letter: str
    k: int
    time: float
    theta: float
    theta_dot: float


@dataclass(frozen=True)
class PhaseCurve:
    """The leg's (theta, theta_dot) over one mode visit of step ``k``; ``standing`` when it is
    the stance leg of that step."""

    k: int
    mode: str
    standing: bool
    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray


@dataclass(frozen=True)
class PhaseData:
    """Curves, events, touchdown jumps (theta, theta_dot before, after) and the joint's name.

    ``reference`` is the limit cycle from x* (two steps) drawn under a run, else None.
    """

    joint: str
    curves: tuple[PhaseCurve, ...]
    events: tuple[PhaseEvent, ...]
    jumps: tuple[tuple[float, float, float], ...]
    reference: PhaseData | None = None


def _relabel(system, record) -> np.ndarray:
    """Composite permutation of the relabel resets of a transition (new i <- old perm[i])."""
    perm = np.arange(system.robot.nv)
    edge = system.transition(record.source, record.target)
    for reset in edge.resets:
        perm = reset.relabel(perm)
    return perm


def _leg_data(traj: Trajectory) -> PhaseData:
    system = traj.system
    joint = system.section.coordinates[0]
    stance_index = system.robot.coordinate(joint)
    index = stance_index
    curves, events, jumps = [], [], []
    for st in traj.steps:
        if not st.segments:
            break
        standing = index == stance_index
        first = st.segments[0]
        if st.k == traj.steps[0].k:
            events.append(PhaseEvent("P" if standing else "R", st.k, float(first.t[0]),
                                     float(first.q[0, index]), float(first.v[0, index])))
        for seg in st.segments:
            t, q, v = dense_samples(system, seg)
            curves.append(PhaseCurve(st.k, seg.mode, standing, t, q[:, index], v[:, index]))
        for rec in st.transitions:
            perm = _relabel(system, rec)
            after = int(np.flatnonzero(perm == index)[0])
            if rec.target == system.section.mode:           # touchdown: ends the step
                jumps.append((float(rec.q_before[index]), float(rec.v_before[index]),
                              float(rec.v_after[after])))
                letter = "R" if standing else "P"
            else:
                letter = "Q" if standing else "S"
            events.append(PhaseEvent(letter, st.k, float(rec.time), float(rec.q_after[after]),
                                     float(rec.v_after[after])))
            index = after
    return PhaseData(joint, tuple(curves), tuple(events), tuple(jumps))


def phase_data(source, *, steps: int | None = None) -> PhaseData:
    """Phase-portrait data of a gait (``steps`` steps open loop from x*, default one leg
    cycle) or of a run (all its steps, with the gait's limit cycle as the reference)."""
    if isinstance(source, Trajectory):
        return _leg_data(source)
    src = as_source(source)
    gait = src.gait
    cycle = lcm(2, gait.period)
    if not src.is_run:
        return _leg_data(trajectory_of(src, steps=steps or cycle))
    reference = gait_trajectory(gait, cycle)
    data = _leg_data(trajectory_of(src, steps=steps))
    return PhaseData(data.joint, data.curves, data.events, data.jumps, _leg_data(reference))


def phase_portrait(source, ax=None, *, steps: int | None = None):
    """Draw :func:`phase_data` on ``ax`` (new figure if None); returns the axes.

    Lines carry gids ``phase-<mode>`` (``phase-reference`` for the limit cycle), ``touchdown``
    for the velocity jumps and ``event-<letter>`` for each event's marker.
    """
    d = source if isinstance(source, PhaseData) else phase_data(source, steps=steps)
    ax = new_axes(ax, figsize=(6.0, 4.5))
    arcs = {(True, True): ("P-Q stance", "tab:blue", "-"),
            (True, False): ("Q-R flight", "tab:orange", "--"),
            (False, True): ("R-S swing", "tab:purple", "-"),
            (False, False): ("S-P flight", "tab:red", "--")}
    section = d.curves[0].mode if d.curves else None
    if d.reference is not None:
        for c in d.reference.curves:
            ax.plot(c.theta, c.theta_dot, color="0.6", lw=2.5, gid="phase-reference",
                    label="limit cycle (x*)" if c is d.reference.curves[0] else None, zorder=1)
    seen = set()
    for c in d.curves:
        key = (c.standing, c.mode == section)
        label, colour, style = arcs[key]
        ax.plot(c.theta, c.theta_dot, color=colour, ls=style, lw=1.0, gid=f"phase-{c.mode}",
                label=None if key in seen else label, zorder=2)
        seen.add(key)
    for i, (theta, before, after) in enumerate(d.jumps):
        ax.plot([theta, theta], [before, after], color="tab:green", lw=1.2, gid="touchdown",
                label="touchdown (velocity jump)" if i == 0 else None, zorder=3)
    last = {}
    for ev in d.events:
        ax.plot([ev.theta], [ev.theta_dot], "o", color="black", ms=3.5, gid=f"event-{ev.letter}",
                zorder=4)
        last[ev.letter] = ev
    for ev in last.values():
        ax.annotate(ev.letter, (ev.theta, ev.theta_dot), textcoords="offset points",
                    xytext=(5, 5), fontsize="large", fontweight="bold")
    ax.set_xlabel(f"theta = {d.joint} of leg BH (rad)")
    ax.set_ylabel("theta_dot (rad/s)")
    n = len({c.k for c in d.curves})
    ax.set_title(f"Phase portrait of leg BH, {n} step{'s' if n != 1 else ''}")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", loc="best")
    return ax
