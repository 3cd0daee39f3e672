"""hybridkit: hybrid dynamics and limit-cycle control of legged robots.

A robot is a URDF with spring and motor annotations (:class:`Robot`); its gait is a YAML mode
graph (:func:`load_graph` -> :class:`HybridSystem`); :func:`simulate` runs it step by step,
:class:`PoincareMap` and :func:`linearize` give the active Poincare map and its exact
Jacobians, :func:`solve_gait` finds fixed points, :func:`run_closed_loop` closes the loop.

Names are imported on first use (PEP 562), so ``import hybridkit`` and the command line stay
fast: SciPy, CasADi and matplotlib load only when a name that needs them is used.
"""

from importlib import import_module

__version__ = "0.1.0"

_EXPORTS = {
    "hybridkit.errors": ("HybridkitError", "SimulationError", "SpecError", "UrdfError"),
    "hybridkit.robot": ("Robot",),
    "hybridkit.graph": ("HybridSystem",),
    "hybridkit.spec": ("load_graph",),
    "hybridkit.terrain": ("Terrain",),
    "hybridkit.section": ("SectionMap",),
    "hybridkit.results": ("Status", "RunStatus", "StepOutcome", "HybridTrajectory",
                          "FixedPoint"),
    "hybridkit.events": ("Guard", "Reset", "register_guard", "register_reset"),
    "hybridkit.kinematics": ("Kinematics",),
    "hybridkit.simulate": ("Simulator", "Tolerances", "simulate"),
    "hybridkit.poincare": ("PoincareMap", "PoincareResult"),
    "hybridkit.linearize": ("LinearMap", "linearize"),
    "hybridkit.periodic": ("linearize_period", "solve_periodic", "follow"),
    "hybridkit.shooting": ("GaitConstraints",),
    "hybridkit.gait_solve": ("solve_gait",),
    "hybridkit.gait_file": ("Gait", "load_gait", "save_gait"),
    "hybridkit.metrics": ("GaitMetrics", "gait_metrics", "event_margins"),
    "hybridkit.closed_loop": ("RunResult", "design_controller", "run_closed_loop"),
    "hybridkit.files": ("atomic_open", "write_json_atomic"),
}
__all__ = [name for names in _EXPORTS.values() for name in names]
_MODULE = {name: module for module, names in _EXPORTS.items() for name in names}


def __getattr__(name: str):
    if name not in _MODULE:
        raise AttributeError(f"module 'hybridkit' has no attribute '{name}'")
    value = getattr(import_module(_MODULE[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
