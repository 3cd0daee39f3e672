"""Eigenvalues of the linearised Poincare map, and of the closed loop, against the unit circle.

A = dP/dx at the gait's fixed point (paper eq. 24): the gait file's ``metrics.eigenvalues``
when present, else recomputed by :func:`hybridkit.map.linearize.linearize`. Given a controller
(a spec file, or the controller recorded in a run file) it is designed on the exact (A, B)
and the closed loop's eigenvalues are drawn too: those of A - B K for state feedback (the
augmented matrix for delayed feedback, the linear part for the nonlinear OGY).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..controllers import Controller, controller_from, load_controller
from ..errors import SpecError
from ..map.linearize import linearize
from ..map.poincare import PoincareMap
from ..simulation.trajectory import as_source
from .output import new_axes

__all__ = ["EigenData", "NoClosedLoop", "eigen_data", "eigenvalue_plot"]


class NoClosedLoop(ValueError):
    """A controller whose ``closed_loop_matrix()`` is None: no closed-loop eigenvalues."""


@dataclass(frozen=True)
class EigenData:
    """Open-loop eigenvalues of A; closed-loop ones (None without a controller) and their name."""

    open_loop: np.ndarray
    closed_loop: np.ndarray | None = None
    closed_label: str = ""


def _metrics_eigenvalues(gait) -> np.ndarray | None:
    pairs = gait.data.get("metrics", {}).get("eigenvalues")
    try:
        values = np.array([complex(re, im) for re, im in pairs])
    except (TypeError, ValueError):
        return None
    return values if len(values) == gait.system.n_state else None


def eigen_data(source, controller=None) -> EigenData:
    """Eigenvalues of a gait's A and, with ``controller``, of its closed loop.

    ``controller`` is a spec path (YAML), a :class:`~hybridkit.controllers.Controller` not yet
    designed, or None; for a run file None means the run's own controller. Raises
    :class:`NoClosedLoop` for a controller without a linear closed-loop matrix.
    """
    src = as_source(source)
    gait = src.gait
    if controller is None and src.is_run:
        spec = src.run.get("controller")
        if not isinstance(spec, dict) or not isinstance(spec.get("class"), str):
            raise SpecError(src.path, "controller", "expected {class, params} of the run's "
                            "controller")
        controller = controller_from(spec["class"], spec.get("params") or {}, file=str(src.path))
    elif isinstance(controller, (str, Path)):
        controller = load_controller(controller)[0]
    if controller is None:
        open_loop = _metrics_eigenvalues(gait)
        if open_loop is None:
            open_loop = linearize(PoincareMap(gait.system), gait.x, gait.u).eigenvalues
        return EigenData(open_loop)
    if not isinstance(controller, Controller):
        raise TypeError(f"controller: expected a spec path or a Controller, got "
                        f"{type(controller).__name__}")
    lin = linearize(PoincareMap(gait.system), gait.x, gait.u)
    controller.attach(gait.x, gait.u, lin.A, lin.B)
    closed = controller.closed_loop_matrix()
    if closed is None:
        raise NoClosedLoop(f"expected a controller with a linear closed-loop matrix, got "
                           f"{type(controller).__name__}, whose closed_loop_matrix() is None")
    label = "A - B K" if closed.shape == lin.A.shape else f"closed loop ({closed.shape[0]} states)"
    return EigenData(lin.eigenvalues, np.linalg.eigvals(closed), label)


def eigenvalue_plot(source, ax=None, *, controller=None):
    """Draw :func:`eigen_data` in the complex plane with the unit circle; returns the axes.

    Markers have gids ``eig-A`` and ``eig-closed``; the circle ``unit-circle``.
    """
    d = source if isinstance(source, EigenData) else eigen_data(source, controller)
    ax = new_axes(ax, figsize=(6.0, 3.8))
    phi = np.linspace(0.0, 2.0 * np.pi, 361)
    ax.plot(np.cos(phi), np.sin(phi), color="0.4", lw=1.0, gid="unit-circle", label="unit circle")
    rho = np.max(np.abs(d.open_loop))
    ax.plot(d.open_loop.real, d.open_loop.imag, "x", color="tab:red", ms=8, mew=1.6, gid="eig-A",
            label=f"A, max |lambda| = {rho:.3g}")
    if d.closed_loop is not None:
        rho = np.max(np.abs(d.closed_loop))
        ax.plot(d.closed_loop.real, d.closed_loop.imag, "o", color="tab:blue", mfc="none", ms=7,
                gid="eig-closed", label=f"{d.closed_label}, max |lambda| = {rho:.3g}")
    ax.axhline(0.0, color="0.8", lw=0.8)
    ax.axvline(0.0, color="0.8", lw=0.8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.set_title("Eigenvalues of the linearised Poincare map")
    ax.legend(fontsize="x-small", loc="upper right")
    return ax
