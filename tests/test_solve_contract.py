"""A written gait meets every constraint it records, and a solve keeps what it found
(issue 28 item 2), through the command line and through the library as a script would."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hybridkit import GaitConstraints, PoincareMap, load_gait, solve_gait
from hybridkit.cli import main
from hybridkit.gait.job import GaitJob, solve_job
from hybridkit.gait.verify import constraint_violations, solved_by_newton

ROOT = Path(__file__).resolve().parent.parent
GRAPH = ROOT / "gaits" / "running.yaml"
LEVEL = ROOT / "gaits" / "running_level.json"
BASIN10 = ROOT / "gaits" / "running_level_basin10.json"


@pytest.mark.parametrize("name", sorted(p.name for p in (ROOT / "gaits").glob("*.json")))
def test_every_shipped_gait_meets_its_recorded_constraints(name):
    gait = load_gait(ROOT / "gaits" / name)
    constraints = GaitConstraints.from_record(gait.data["provenance"]["constraints"])
    assert constraint_violations(PoincareMap(gait.system), gait.x, gait.u, constraints,
                                 gait.period, solved_by_newton(gait)) == []


def test_violations_name_the_constraint_with_its_units_worst_first():
    gait = load_gait(LEVEL)
    found = constraint_violations(PoincareMap(gait.system), gait.x, gait.u, GaitConstraints(
        speed=10.0, mode_max_durations=(("flight", 0.1045),), max_torque=450.0))
    flight = gait.data["metrics"]["flight_time"]
    assert [str(v) for v in found] == [
        f"torque of knee_2_motor (flight interval 1) (N m) at least -450, is -500: beyond by 50",
        f"duration of flight (s) at most 0.1045, is {flight:.6g}: beyond by "
        f"{flight - 0.1045:.3g}"]


def test_time_limit_before_a_new_constraint_writes_nothing(tmp_path, capsys):
    """The biped case of the issue: a warm start outside --max-duration, the time limit
    reached before the feasibility stage. It was written back unchanged with 'fixed point
    found' and exit 0, its provenance recording max_durations it does not meet."""
    out = tmp_path / "short_flight.json"
    code = main(["gait", "solve", str(GRAPH), "--warm-start", str(LEVEL), "--max-duration",
                 "flight=0.1045", "--time-limit", "1e-9", "-o", str(out)])
    text = capsys.readouterr().out
    assert code == 1 and not out.exists() and list(tmp_path.iterdir()) == []
    assert not text.startswith("fixed point found") and text.startswith("no fixed point found")
    assert "time limit of 1e-09 s reached before the feasibility stage" in text
    assert "duration of flight (s) at most 0.1045" in text and "nothing written" in text


def test_a_script_gets_what_the_command_gets(tmp_path):
    gait = load_gait(LEVEL)
    job = GaitJob(gait.system, GaitConstraints(speed=10.0, mode_max_durations=(("flight", 0.1045),)),
                  warm_start=gait, time_limit=1e-9)
    outcome = solve_job(job, progress=lambda line: None)
    assert not outcome.found and outcome.stopped_on_time_limit
    assert outcome.write(tmp_path / "g.json") is None and list(tmp_path.iterdir()) == []


def _rejecting(verdicts):
    def accept(fp):
        verdicts.append(fp.cot)
        return False, "rejected by the test"
    return accept


def test_robust_rounds_keep_the_gait_a_round_solved(tmp_path):
    """The walker case of the issue: round 1 solves to a periodic gait that the controller
    check rejects, and round 2 fails (there: its time limit; here: the controller's design
    fails at round 1's gait, a DesignError, which is a ValueError). The round-1 gait is kept,
    recorded as solved and not accepted; before, a failing round lost every earlier one."""
    gait = load_gait(BASIN10)
    designs = []

    def gain(x, u):
        designs.append((x, u))
        if len(designs) > 1:
            raise ValueError("the linearised map is not controllable (the test's)")
        return np.zeros((6, 8))
    verdicts = []
    fp = solve_gait(gait.system, GaitConstraints(speed=10.0, robust_perturb=0.001),
                    initial=(gait.x, gait.u), robust_rounds=2, max_iter=50,
                    accept=_rejecting(verdicts), robust_gain=gain,
                    robust_from_start=True, progress=lambda line: None)
    assert not fp.success and "design failed" in fp.message
    assert [(r.round, r.solved, r.accepted) for r in fp.rounds] == [(1, True, False),
                                                                     (2, False, None)]
    assert fp.kept_round == 1 and fp.kept.cot == pytest.approx(verdicts[0], rel=1e-12)
    np.testing.assert_array_equal(fp.kept.x, designs[1][0])     # round 2 designed at it
    assert constraint_violations(PoincareMap(gait.system), fp.kept.x, fp.kept.u,
                                 GaitConstraints(speed=10.0)) == []


def test_a_gait_that_passed_no_round_is_written_beside(tmp_path, capsys):
    """Round 1 solves, and the controller check (open loop, u = u*: the basin10 gait is
    unstable) rejects it: nothing goes to -o, the round-1 gait goes beside it, marked."""
    out = tmp_path / "robust.json"
    code = main(["gait", "solve", str(GRAPH), "--warm-start", str(BASIN10), "--robust", "0.01",
                 "--robust-controller", str(ROOT / "controllers" / "open_loop.yaml"),
                 "--robust-rounds", "1", "--robust-from-warm-start", "--max-iter", "3",
                 "-o", str(out)])
    text = capsys.readouterr().out
    beside = tmp_path / "robust.round1.json"
    assert code == 1 and not out.exists() and beside.exists(), text
    assert f"written to {beside}" in text and "does not meet --robust 0.01" in text
    robust = json.loads(beside.read_text())["provenance"]["robust"]
    assert robust["met"] is False and robust["kept_round"] == 1
    assert robust["round_results"][0]["solved"] is True
    assert robust["round_results"][0]["accepted"] is False
    kept = load_gait(beside)                                  # a periodic gait, re-read
    assert np.linalg.norm(PoincareMap(kept.system)(kept.x, kept.u).x_next - kept.x) < 1e-8


def test_the_docs_script_runs():
    """docs/gaits.md's script: a warm start above --max-torque 450, 50 iterations."""
    page = (ROOT / "docs" / "gaits.md").read_text()
    script = re.search(r"<!-- run by tests/test_solve_contract.py -->\n```python\n(.*?)```",
                       page, flags=re.S).group(1)
    done = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split()[0] in ("True", "False")


def test_stop_when_flat_ends_a_resolve_from_an_optimum(tmp_path, capsys):
    """The walker re-solved from its own gait (make_gaits.sh five-link's constraints) with
    --stop-when-flat 15: the COT stage stops once its objective stops moving rather than on
    --max-iter, says so, and writes the same optimum, within every recorded constraint; the
    provenance records the option."""
    from hybridkit.cli import main

    shipped = load_gait(ROOT / "gaits" / "five_link_walker.json")
    out = tmp_path / "again.json"
    assert main(["gait", "solve", str(ROOT / "gaits" / "five_link_walker.yaml"),
                 "--warm-start", str(ROOT / "gaits" / "five_link_walker.json"),
                 "--clearance-of", "stance:foot_2=0.02", "--stop-when-flat", "15",
                 "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "COT stage: stopped on a flat objective (15 iterations near the feasible set" in err
    again = load_gait(out)
    assert abs(again.data["metrics"]["cot"] - shipped.data["metrics"]["cot"]) < 1e-6
    assert again.data["provenance"]["stop_when_flat"] == 15
    assert again.data["provenance"]["constraints"] == shipped.data["provenance"]["constraints"]
