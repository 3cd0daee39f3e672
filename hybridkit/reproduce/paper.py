"""The paper's numbers that ``hybridkit reproduce`` sets beside ours, each with its source.

Only values printed in the paper (``/work/shared/paper.md``) are here; Table 3 lives in
:data:`hybridkit.control.table3.PAPER_TABLE3`. Figures the paper shows without numbers are
described qualitatively (``claim``).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["GAIT_VALUES", "PAPER", "PaperValue"]


@dataclass(frozen=True)
class PaperValue:
    """A printed number (``value`` with ``unit``) or a qualitative ``claim``, and where."""

    value: float | None
    unit: str
    source: str
    claim: str = ""


PAPER = {
    "speed": PaperValue(10.0, "m/s", "section 3.2 (gaits at 10 m/s)"),
    "cot_level": PaperValue(1.98, "J/(N m)", "Table 2; section 3.2; Figure 6a"),
    "cot_slope5": PaperValue(2.29, "J/(N m)", "Table 2"),
    "cot_var4": PaperValue(1.47, "J/(N m)", "section 3.3; Figure 6b"),
    "cot_var8": PaperValue(1.31, "J/(N m)", "Table 2; section 3.3; Figure 6c"),
    "cot_fully_actuated": PaperValue(1.01, "J/(N m)", "Table 2 (Guo et al. [21], another robot)"),
    "stance_time_level": PaperValue(0.056, "s", "section 3.3 (constant-torque gait)"),
    "flight_time_level": PaperValue(0.104, "s", "section 3.3 (constant-torque gait)"),
    "stance_time_var8": PaperValue(0.057, "s", "section 3.3 (0.01 s / 0.02 s gait, Figure 9a)"),
    "flight_time_var8": PaperValue(0.121, "s", "section 3.3 (0.01 s / 0.02 s gait, Figure 9a)"),
    "froude_level": PaperValue(13.2, "", "section 3.2, eq. 21"),
    "max_eig_level": PaperValue(2.92, "", "section 4.1 (linearised map, level gait)"),
    "max_eig_slope5": PaperValue(3.63, "", "section 4.1 (linearised map, 5 deg gait)"),
    "slope_torque_ratio": PaperValue(1.35, "", "section 3.2, Figure 4 (max torque on 5 deg is "
                                     "35 % above level)"),
    "settle_pole_placement_level": PaperValue(5, "steps", "section 4.1, Figure 7a (poles in "
                                              "[0, 0.2], 5 % start)"),
    "settle_pole_placement_var8": PaperValue(2, "steps", "section 4.1, Figure 9b (48 controls, "
                                             "5 % start)"),
    "ogy_linear_faster": PaperValue(None, "", "section 4.2, Figures 11-12",
                                    "the linear OGY law (30) settles faster than the nonlinear "
                                    "(33), r = 0.2, 5 % start"),
    "condition_35": PaperValue(None, "", "section 4.2, eq. 35",
                               "condition (35) of the nonlinear OGY law is not satisfied"),
    "var_torque_max": PaperValue(None, "", "section 3.3, Figure 6",
                                 "smaller torque intervals reduce the maximum torque"),
    "cot_slope_trend": PaperValue(None, "", "section 3.2, Figure 5",
                                  "COT increases with the slope"),
    "cot_interval_trend": PaperValue(None, "", "section 3.3, Figure 6d",
                                     "COT decreases almost linearly with the interval size"),
    "tdfc": PaperValue(None, "", "section 4.2 (Ushio [39])",
                       "some gaits have an even, some an odd number of real eigenvalues > 1, "
                       "so TDFC cannot stabilise all of them"),
}
"""Every paper value the report compares, by key."""

GAIT_VALUES = {
    "level": {"cot": "cot_level", "stance_time": "stance_time_level",
              "flight_time": "flight_time_level", "froude": "froude_level",
              "max_abs_eigenvalue": "max_eig_level", "speed": "speed"},
    "slope5": {"cot": "cot_slope5", "max_abs_eigenvalue": "max_eig_slope5", "speed": "speed"},
    "var4": {"cot": "cot_var4", "speed": "speed"},
    "var8": {"cot": "cot_var8", "stance_time": "stance_time_var8",
             "flight_time": "flight_time_var8", "speed": "speed"},
}
"""Paper keys of each Table 2 gait's metrics (the paper's gait kinds: constant torques level
and 5 deg, piecewise-constant 4 + 4 and 8 + 8 intervals)."""
