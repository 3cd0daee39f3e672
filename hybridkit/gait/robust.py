"""The closed-loop check of ``gait solve --robust`` (the paper's controller experiments from
x* (1 +- p), section 4): whether a controller brings a gait back, and its gain for the solve's
closed-loop branches."""

from __future__ import annotations

from pathlib import Path

from ..errors import SpecError
from ..model.graph import HybridSystem

__all__ = ["ROBUST_STEPS", "ROBUST_ROUNDS", "DEFAULT_ROBUST_CONTROLLER", "robustness_check",
           "robust_controller_spec", "check_gain_controller"]

ROBUST_STEPS = 50
"""Steps within which the robustness controller must settle (Table 3's horizon)."""
ROBUST_ROUNDS = 4
"""Default robust rounds: re-solves with the closed-loop branches per start."""
DEFAULT_ROBUST_CONTROLLER = "controllers/pole_placement.yaml"
"""The robustness controller when none is named (pole placement, poles in [0, 0.2])."""


def robust_controller_spec(spec: str | None) -> str:
    """The robustness controller's spec: ``spec``, or the shipped DEFAULT_ROBUST_CONTROLLER."""
    from .. import controllers

    return spec or str(Path(controllers.__file__).parent / Path(DEFAULT_ROBUST_CONTROLLER).name)


def check_gain_controller(spec: str | None) -> None:
    """SpecError unless the robustness controller of ``spec`` has a state-feedback gain K
    (what ``robust_redesign`` redesigns at every iterate)."""
    from ..controllers import load_controller
    from ..controllers.base import StateFeedback

    spec = robust_controller_spec(spec)
    if not isinstance(load_controller(spec)[0], StateFeedback):
        raise SpecError(spec, "class", "--robust-redesign redesigns a state-feedback gain K; "
                        "expected a StateFeedback controller (PolePlacement, DLQR, LinearOGY)")


def robustness_check(system: HybridSystem, perturb: float, spec: str | None,
                     needs_gain: bool = False):
    """(accept, gain) for a robust solve: ``accept(fp) -> (bool, verdict)`` when the controller
    of ``spec`` (default DEFAULT_ROBUST_CONTROLLER) settles within ROBUST_STEPS from x* (1 + p)
    and x* (1 - p) on the full model; ``gain(x, u)`` its state-feedback gain K designed at
    (x, u), which the solve's closed-loop branches use (None for a controller without one;
    with ``needs_gain`` such a controller is a SpecError)."""
    from ..control.closed_loop import run_closed_loop
    from ..controllers import load_controller
    from ..map.linearize import linearize
    from ..map.poincare import PoincareMap
    from .file import Gait

    spec = robust_controller_spec(spec)
    if needs_gain:
        check_gain_controller(spec)
    pmap = PoincareMap(system)
    linearised = {}                  # a round's gain is designed where the last check was

    def designed(x, u):
        key = (x.tobytes(), u.tobytes())
        if key not in linearised:
            linearised.clear()
            linearised[key] = linearize(pmap, x, u)
        controller, _ = load_controller(spec)
        lin = linearised[key]
        controller.attach(x, u, lin.A, lin.B)
        return controller

    def accept(fp):
        gait = Gait(path=None, system=system, x=fp.x, u=fp.u, period=1, data={})
        try:
            controller = designed(fp.x, fp.u)
        except ValueError as exc:
            return False, f"design failed ({exc})"
        outcomes = []
        for sign in (1.0, -1.0):
            run = run_closed_loop(gait, controller, sign * perturb, ROBUST_STEPS, pmap=pmap)
            outcomes.append(f"{sign * perturb:+.0%}: {run.status}"
                            + (f" at {run.settled_at}" if run.settled_at is not None else "")
                            + (f" in step {run.steps[-1]['k']} ({run.steps[-1]['message']})"
                               if "message" in run.steps[-1] else ""))
            if run.status != "settled":
                return False, "; ".join(outcomes)
        return True, "; ".join(outcomes)

    def gain(x, u):
        return getattr(designed(x, u), "K", None)
    return accept, gain
