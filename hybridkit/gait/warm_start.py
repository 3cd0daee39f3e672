"""A gait file as the start of another solve (``gait solve --warm-start``): whether it fits
the system, its controls on the system's torque intervals, and the commands that made it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import SpecError
from ..model.graph import HybridSystem
from .file import Gait

__all__ = ["check_warm_start", "resample_controls", "warm_start_chain"]


def check_warm_start(gait: Gait, system: HybridSystem) -> None:
    """SpecError naming the warm start's file and what differs when ``gait`` is not a gait of
    ``system``'s robot and state (its robot, section size, motors, or a control phase's mode)."""
    theirs, ours = gait.system, system
    where = f"the warm start is a gait of {theirs.path.name}"
    if theirs.robot.name != ours.robot.name:
        raise SpecError(gait.path, "graph", f"{where} (robot '{theirs.robot.name}'); expected a "
                        f"gait of robot '{ours.robot.name}' ({ours.path.name})")
    if len(gait.x) != ours.n_state:
        raise SpecError(gait.path, "x", f"{where} with {len(gait.x)} section states; expected "
                        f"{ours.n_state} ({ours.path.name})")
    if tuple(theirs.motors) != tuple(ours.motors):
        raise SpecError(gait.path, "graph", f"{where}, motors {', '.join(theirs.motors)}; "
                        f"expected {', '.join(ours.motors)} ({ours.path.name})")
    modes = {p.mode for p in theirs.phases}
    missing = [p.mode for p in ours.phases if p.mode not in modes]
    if missing:
        raise SpecError(gait.path, "control", f"{where}, whose controls have no phase "
                        f"'{missing[0]}'; expected control phases "
                        f"{', '.join(p.mode for p in ours.phases)} ({ours.path.name})")


def resample_controls(gait: Gait, system: HybridSystem) -> np.ndarray:
    """Controls of ``gait`` on the control phases of ``system`` (interval by interval, the
    torque active at each new interval's start; past a phase's last interval, the last
    interval's torque holds). ``system``'s law parameters declared as controls keep the
    gait's offsets when the gait is one of the same graph file (the offsets are from its
    values); otherwise they start at zero offset (the graph's own values)."""
    out = []
    n_m = len(system.motors)
    for phase in system.phases:
        old, sl = gait.system.phase(phase.mode)
        old_u = gait.u[sl].reshape(old.intervals, n_m)
        for k in range(phase.intervals):
            t = 0.0 if phase.dt is None else k * phase.dt
            j = 0 if old.dt is None else min(int(t / old.dt + 1e-9), old.intervals - 1)
            out.append(old_u[j])
    same_graph = (Path(gait.system.path).resolve() == Path(system.path).resolve()
                  and gait.system.law_parameters == system.law_parameters)
    offsets = (gait.u[gait.system.n_torque_controls:gait.system.n_controls] if same_graph
               else np.zeros(len(system.law_parameters)))
    return np.concatenate(out + [offsets])


def warm_start_chain(gait: Gait) -> list[str]:
    """The commands that made a warm-start gait, oldest first: its own provenance's chain, then
    its command (a continuation's intermediate rungs may be temporary files; the final gait
    keeps how each was made). A rung without a recorded command (a gait ``reproduce`` wrote)
    and entries that are not strings are left out."""
    provenance = gait.data.get("provenance")
    provenance = provenance if isinstance(provenance, dict) else {}
    chain = provenance.get("warm_start_chain")
    chain = [c for c in chain if isinstance(c, str)] if isinstance(chain, list) else []
    command = provenance.get("command")
    return chain + [command] if isinstance(command, str) else chain
