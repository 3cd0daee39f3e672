"""Figures like the paper's, from gait files and run files (matplotlib, no pyplot).

Each figure has a data function (re-simulating what it needs) and a drawing function that
takes a path, a :class:`~hybridkit.gait.file.Gait`, a :class:`Source`, a
:class:`Trajectory` or the data record, and an optional ``ax``; it returns the axes.
:func:`save_figure` writes ``STEM.png`` and ``STEM.svg`` atomically.

============================  ==========================================  =================
function                      figure                                      paper
============================  ==========================================  =================
:func:`stick_diagram`         one step, snapshots every 10 ms             Figures 2, 9a
:func:`phase_portrait`        theta vs theta_dot of leg BH, P-Q-R-S       Figures 3, 7-9, 11, 12
:func:`effort_plot`           motor torques vs time                       Figures 4, 6, 7b, 10
:func:`cot_slope_plot`        COT vs slope (CSV)                          Figure 5
:func:`cot_intervals_plot`    COT vs interval size (CSV)                  Figure 6d
:func:`eigenvalue_plot`       eigenvalues of A and A - B K                section 4.1
============================  ==========================================  =================
"""

from ..lazy import lazy_exports

_EXPORTS = {
    ".cot": ("INTERVAL_COLUMNS", "cot_intervals_plot", "cot_slope_plot"),
    ".effort": ("EffortData", "effort_data", "effort_plot"),
    ".eigen": ("EigenData", "eigen_data", "eigenvalue_plot"),
    ".output": ("save_figure",),
    ".phase": ("PhaseData", "phase_data", "phase_portrait"),
    ".stick": ("StickData", "stick_data", "stick_diagram"),
    "..simulation.trajectory": ("Source", "Trajectory", "load_source", "trajectory_of"),
}
__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
