"""hybridkit: hybrid dynamics and limit-cycle control of legged robots.

A robot is a URDF with spring and motor annotations (:class:`Robot`); its gait is a YAML mode
graph (:func:`load_graph` -> :class:`HybridSystem`); :func:`simulate` runs it step by step,
:class:`PoincareMap` and :func:`linearize` give the active Poincare map and its exact
Jacobians, :func:`solve_gait` finds fixed points, :func:`run_closed_loop` closes the loop.

Names are imported on first use (PEP 562), so ``import hybridkit`` and the command line stay
fast: SciPy, CasADi and matplotlib load only when a name that needs them is used.
"""

from .lazy import lazy_exports

__version__ = "0.1.0"

_EXPORTS = {
    "hybridkit.errors": ("HybridkitError", "SimulationError", "SpecError", "UrdfError"),
    "hybridkit.model.robot": ("Robot",),
    "hybridkit.model.graph": ("HybridSystem",),
    "hybridkit.model.spec": ("load_graph",),
    "hybridkit.model.terrain": ("Terrain",),
    "hybridkit.model.section": ("SectionMap",),
    "hybridkit.results": ("Status", "RunStatus", "StepOutcome", "HybridTrajectory",
                          "FixedPoint"),
    "hybridkit.events": ("Guard", "Reset", "register_guard", "register_reset"),
    "hybridkit.simulation.kinematics": ("Kinematics",),
    "hybridkit.simulation.simulate": ("Simulator", "Tolerances", "simulate"),
    "hybridkit.map.poincare": ("PoincareMap", "PoincareResult"),
    "hybridkit.map.linearize": ("LinearMap", "linearize"),
    "hybridkit.map.periodic": ("linearize_period", "solve_periodic", "follow"),
    "hybridkit.gait.shooting": ("GaitConstraints",),
    "hybridkit.gait.solve": ("solve_gait",),
    "hybridkit.gait.file": ("Gait", "load_gait", "save_gait"),
    "hybridkit.gait.metrics": ("GaitMetrics", "gait_metrics", "event_margins"),
    "hybridkit.control.closed_loop": ("RunResult", "design_controller", "run_closed_loop"),
    "hybridkit.files": ("atomic_open", "write_json_atomic"),
}
__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
