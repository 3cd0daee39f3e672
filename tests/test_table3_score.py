"""scripts/table3_score.py: the count of Table 3 cells that match the paper's."""

import csv
from pathlib import Path

import pytest

from hybridkit.control.table3 import COLUMNS, PAPER_TABLE3

from .scripts import load_script

ROOT = Path(__file__).resolve().parent.parent
score_mod = load_script("table3_score")


def _write(path, cells):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(("r", *COLUMNS, "dlqr_5", "dlqr_10"))
        for r, row in cells.items():
            w.writerow([r, *row, 10, "Divergent"])
    return path


def test_paper_against_itself_matches_every_cell(tmp_path):
    s = score_mod.score(score_mod.read_cells(_write(tmp_path / "t.csv", PAPER_TABLE3)))
    assert s["matched"] == s["cells"] == 60
    assert s["settled_matched"] == 38
    assert all(n == 10 for n in s["per_column"].values())
    assert s["state_feedback_10_settles_r0.2_0.6"] and s["linear_ogy_5_within_8_r_le_0.6"]


def test_tolerance_and_divergent_rule(tmp_path):
    cells = {r: list(row) for r, row in PAPER_TABLE3.items()}
    cells[0.0][0] = 9           # paper 7: +2 still matches
    cells[0.1][0] = 9           # paper 6: +3 does not
    cells[0.8][0] = 30          # paper Divergent: settling is a mismatch
    cells[0.2][1] = "Divergent"  # paper 6: a mismatch, and fails the OGY check
    s = score_mod.score(score_mod.read_cells(_write(tmp_path / "t.csv", cells)))
    assert s["matched"] == 57 and s["per_column"]["state_feedback_5"] == 8
    assert s["per_column"]["linear_ogy_5"] == 9
    assert not s["linear_ogy_5_within_8_r_le_0.6"] and s["state_feedback_10_settles_r0.2_0.6"]
    assert score_mod.score(score_mod.read_cells(tmp_path / "t.csv"), tolerance=3)["matched"] == 58


@pytest.mark.parametrize("name, expected", [("table3_default.csv", 22), ("table3_basin10.csv", 18),
                                            ("table3_var8.csv", 24)])
def test_shipped_tables_score_as_issue_18_counted(name, expected):
    """The counts issue 18 gives for the tables shipped before it."""
    path = ROOT / "docs" / "results" / name
    assert score_mod.score(score_mod.read_cells(path))["matched"] == expected


def test_all_divergent_table_scores_the_floor_and_no_settled_match(tmp_path):
    cells = {r: ["Divergent"] * 6 for r in PAPER_TABLE3}
    s = score_mod.score(score_mod.read_cells(_write(tmp_path / "t.csv", cells)))
    assert s["matched"] == 22 and s["settled_matched"] == 0


def test_bad_cell_is_a_clear_error(tmp_path):
    cells = {r: list(row) for r, row in PAPER_TABLE3.items()}
    cells[0.3][2] = "soon"
    with pytest.raises(ValueError, match=r"r = 0.3, nonlinear_ogy_5: expected an integer"):
        score_mod.read_cells(_write(tmp_path / "t.csv", cells))
    assert score_mod.main([str(tmp_path / "t.csv")]) == 2


def test_screen_first_correction_is_what_the_run_asks():
    """scripts/table3_screen.py's first correction of `place` from +5 % is the full-model run's
    first control: on the basin10 gait it asks beyond the 500 N m motors, and the run
    says so (beyond_effort)."""
    import numpy as np

    from hybridkit.control.closed_loop import design_controller, run_closed_loop
    from hybridkit.controllers import load_controller
    from hybridkit.gait.file import load_gait
    screen_mod = load_script("table3_screen")
    gait = load_gait(ROOT / "gaits" / "running_level_basin10.json")
    place, _ = load_controller(ROOT / "controllers" / "pole_placement_robust.yaml")
    design_controller(place, gait)
    du, over = screen_mod.first_correction(gait, place, 0.05)
    run = run_closed_loop(gait, place, 0.05, 1)
    first = np.asarray(run.steps[0]["u"])
    assert np.max(np.abs(first - gait.u)) == pytest.approx(du, rel=1e-12)
    assert over > 1.0 and run.steps[0]["beyond_effort"]
    assert np.max(np.abs(first) / gait.system.control_efforts()) <= over + 1e-12


def test_screen_first_step_linear_prediction_agrees_with_the_full_model_near_x_star():
    """scripts/table3_screen.py's linear first step, ||(A - B K) dx||, is the full model's to
    first order: from x* (1 + 1e-5) they agree within 1 % of the start error (the residual is
    second order); from 5 % on the pole-placement gait the full model's step ends far from the
    linear prediction (the cancellation of A dx by B K dx the screen reports)."""
    import numpy as np

    from hybridkit.control.closed_loop import design_controller
    from hybridkit.controllers import load_controller
    from hybridkit.gait.file import load_gait
    from hybridkit.map.poincare import PoincareMap
    screen_mod = load_script("table3_screen")
    gait = load_gait(ROOT / "gaits" / "running_level_pp.json")
    pmap = PoincareMap(gait.system)
    place, _ = load_controller(ROOT / "controllers" / "pole_placement_robust.yaml")
    design_controller(place, gait, pmap)
    start = 1e-5 * np.linalg.norm(gait.x)
    full, linear = screen_mod.first_step_errors(gait, pmap, place, 1e-5)
    assert abs(full - linear) <= 0.01 * start
    full, linear = screen_mod.first_step_errors(gait, pmap, place, -0.05)
    assert full > 10 * linear


def test_screen_u_linearity_is_second_order_for_small_corrections():
    """scripts/table3_screen.py's linearity in u: the one-step error against B du, relative
    to B du, shrinks in proportion to du for small corrections (the map's second-order term),
    and on the basin10 gait it is already above 10 % at 50 N m."""
    import numpy as np

    from hybridkit.gait.file import load_gait
    from hybridkit.map.linearize import linearize
    from hybridkit.map.poincare import PoincareMap
    screen_mod = load_script("table3_screen")
    gait = load_gait(ROOT / "gaits" / "running_level_basin10.json")
    pmap = PoincareMap(gait.system)
    B = linearize(pmap, gait.x, gait.u).B
    small, ten_times = (screen_mod.u_linearity(gait, pmap, B, size, np.random.default_rng(0))
                        for size in (0.1, 1.0))
    assert small[1] == ten_times[1] == 0
    assert 5.0 < ten_times[0] / small[0] < 20.0
    gap, _ = screen_mod.u_linearity(gait, pmap, B, 50.0, np.random.default_rng(0))
    assert gap > 0.1
