"""Control effort: the torque of each motor against time (paper Figures 4, 6a-c, 7b, 10).

Torques are piecewise constant (DESIGN.md section 2): each control interval's value holds
from its start (counted from the phase's start) to the next interval or the phase's end.
The step function is read from the simulator's samples, which start every interval anew.
Under a mode's control law the torque moves with the state: it is drawn at the recorded
samples and on a LAW_SPACING grid between them (the law's own flow, docs/control_laws.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import SimulationError, SpecError
from ..simulation.trajectory import Trajectory, as_source, law_torques_along, trajectory_of
from .output import new_axes

__all__ = ["EffortData", "effort_data", "effort_plot", "LAW_SPACING"]

LAW_SPACING = 5e-4
"""s, the grid on which a law mode's torques are drawn between the simulator's samples."""


@dataclass(frozen=True)
class EffortData:
    """``torque[j]`` (N m) holds from ``t[j]`` to ``t[j + 1]`` (the last row repeats the one
    before it, at the end time); ``contact`` lists the (start, end) times of contact phases;
    ``labels`` are the motors' legend texts (URDF ``label``, default the name)."""

    motors: tuple[str, ...]
    labels: tuple[str, ...]
    t: np.ndarray
    torque: np.ndarray
    contact: tuple[tuple[float, float], ...]
    steps: int


def effort_data(source, *, steps: int | None = None) -> EffortData:
    """Torques over a gait's step (``steps`` steps from x*, default 1) or over a run (its
    first ``steps`` steps, default all).

    Raises :class:`~hybridkit.errors.SpecError` (naming the gait or run file, else the mode
    graph) when the graph drives no motors, SimulationError when nothing was simulated.
    """
    src = source if isinstance(source, Trajectory) else as_source(source)
    system = src.system if isinstance(src, Trajectory) else src.gait.system
    if not system.motors:
        file, key = (system.path, "controls.motors") if isinstance(src, Trajectory) else \
            (src.path, "gait" if src.is_run else "graph")
        raise SpecError(file, key, f"the mode graph {system.path.name} drives no motors "
                        "(controls.motors is empty): there is no control effort to plot")
    traj = trajectory_of(src, steps=steps)
    t, torque, contact = [], [], []
    for st in traj.steps:
        for seg in st.segments:
            if seg.law is not None:
                times, torques = law_torques_along(system, seg, LAW_SPACING)
                t += list(times)
                torque += list(torques)
            else:
                change = np.flatnonzero(np.any(np.diff(seg.motor_torque, axis=0) != 0.0,
                                               axis=1)) + 1
                starts = np.concatenate(([0], change))
                t += list(seg.t[starts])
                torque += list(seg.motor_torque[starts])
            if system.modes[seg.mode].contact is not None:
                contact.append((float(seg.t[0]), float(seg.t[-1])))
    if not t:
        raise SimulationError("the trajectory has no simulated samples (its first step failed "
                              f"at once: {traj.message})")
    end = traj.steps[-1].t_end if traj.steps[-1].segments else t[-1]
    t.append(end)
    torque.append(torque[-1])
    labels = tuple(system.robot.motor(m).label for m in system.motors)
    return EffortData(tuple(system.motors), labels, np.array(t), np.array(torque),
                      tuple(contact), len(traj.steps))


def effort_plot(source, ax=None, *, steps: int | None = None):
    """Draw :func:`effort_data` as step functions on ``ax`` (new figure if None); returns it.

    Each motor's line has gid ``torque-<motor>``; contact phases are shaded (gid ``contact``).
    """
    d = source if isinstance(source, EffortData) else effort_data(source, steps=steps)
    ax = new_axes(ax, figsize=(7.0, 3.8) if d.steps > 1 else (6.0, 3.8))
    for i, (start, end) in enumerate(d.contact):
        ax.axvspan(start, end, color="0.9", gid="contact", label="stance" if i == 0 else None)
    for j, (motor, label) in enumerate(zip(d.motors, d.labels)):
        ax.plot(d.t, d.torque[:, j], drawstyle="steps-post", lw=1.2, gid=f"torque-{motor}",
                label=label)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("motor torque (N m)")
    ax.set_title(f"Control effort over {d.steps} step{'s' if d.steps != 1 else ''}")
    ax.set_xlim(d.t[0], d.t[-1])
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="x-small", loc="upper center", bbox_to_anchor=(0.5, -0.18), ncols=4)
    return ax
