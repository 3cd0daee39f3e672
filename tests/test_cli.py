"""``hybridkit validate`` (DESIGN.md section 4): summary, --json, exit 2 with a one-line message."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from hybridkit.cli import main

from .test_spec import HIP_SPRING, line_of, write_case

ROOT = Path(__file__).resolve().parent.parent
GRAPH = ROOT / "gaits" / "running.yaml"
TEXT = GRAPH.read_text()


def test_validate_summary(capsys):
    assert main(["validate", str(GRAPH)]) == 0
    out, err = capsys.readouterr()
    assert out.startswith(f"{GRAPH}: valid mode graph 'running'")
    assert "6 dof" in out and "80 kg" in out
    assert "mode       stance: contact foot_1, contact_release -> no reset -> flight" in out
    assert "mode       flight: contact None, touchdown(foot_2) -> plastic_impact+relabel -> stance" in out
    for spring in ("hip_spring on - hip_1 + hip_2", "knee_1_spring on knee_1", "knee_2_spring on knee_2"):
        assert f"spring     {spring}" in out
    assert "K (stance 1000, flight 1000) N m/rad" in out
    for motor in ("hip_motor on - hip_1 + hip_2", "knee_1_motor on knee_1", "knee_2_motor on knee_2"):
        assert f"motor      {motor}" in out
    assert "section    entry of 'stance', anchor foot_1" in out
    assert "x = [hip_1, knee_1, hip_2, knee_2, dhip_1, dknee_1, dhip_2, dknee_2]" in out
    assert "controls   6 per step" in out
    assert err == ""


def test_validate_relative_path(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert main(["validate", "gaits/running.yaml"]) == 0
    out, _ = capsys.readouterr()
    assert out.startswith("gaits/running.yaml: valid mode graph 'running'")
    assert "6 dof, 80 kg" in out


def test_validate_json(capsys):
    assert main(["validate", str(GRAPH), "--json"]) == 0
    out, err = capsys.readouterr()
    assert out.endswith("\n") and out.count("\n") == 1
    summary = json.loads(out)
    assert isinstance(summary, dict)
    assert summary["dof"] == 6
    assert summary["controls"]["n_controls"] == 6
    assert summary["total_mass_kg"] == pytest.approx(80.0)
    assert list(summary["modes"]) == ["stance", "flight"]
    assert [s["name"] for s in summary["springs"]] == ["hip_spring", "knee_1_spring", "knee_2_spring"]
    assert [m["name"] for m in summary["motors"]] == ["hip_motor", "knee_1_motor", "knee_2_motor"]
    assert summary["section"] == {
        "mode": "stance", "anchor": "foot_1",
        "state": ["hip_1", "knee_1", "hip_2", "knee_2", "dhip_1", "dknee_1", "dhip_2", "dknee_2"]}
    assert summary["step_cycle"] == ["stance", "flight"]
    assert err == ""


# id: (graph edits, urdf edits, text after the graph path)
BAD = {
    "unknown-guard-frame": (
        [("{type: touchdown, frame: foot_2}", "{type: touchdown, frame: toe}")], [],
        f":{line_of(TEXT, '{type: touchdown, frame: foot_2}')}: modes.flight.transitions[0].guard.frame: unknown frame 'toe'"),
    "invalid-yaml": (
        [("  anchor: foot_1", "  anchor: foot_1: x")], [],
        f":{line_of(TEXT, '  anchor: foot_1')}: not valid YAML: mapping values are not allowed here"),
    "urdf-annotation": (
        [], [(HIP_SPRING, HIP_SPRING.replace('"200"', '"-200"'))],
        f":{line_of(TEXT, 'robot:')}: robot: "),
    "urdf-structure": (
        [], [('<link name="foot_2"/>', '<link name="foot_1"/>')],
        f":{line_of(TEXT, 'robot:')}: robot: "),
}


@pytest.mark.parametrize("graph_edits,urdf_edits,after", BAD.values(), ids=BAD.keys())
def test_validate_bad_graph(tmp_path, capfd, graph_edits, urdf_edits, after):
    graph, _, _ = write_case(tmp_path, graph_edits, urdf_edits)
    for extra in ([], ["--json"]):
        assert main(["validate", str(graph), *extra]) == 2
        out, err = capfd.readouterr()  # file descriptors: also what Pinocchio's C++ parser writes
        assert out == ""
        assert err.endswith("\n") and err.count("\n") == 1, err
        assert err.startswith(f"{graph}{after}"), err


def test_validate_missing_file(tmp_path, capsys):
    assert main(["validate", str(tmp_path / "nope.yaml")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err == f"{tmp_path / 'nope.yaml'}: file not found\n"


@pytest.fixture(scope="module")
def console_script():
    exe = shutil.which("hybridkit")
    if exe is None:
        pytest.skip("the hybridkit console script is not installed")
    return exe


def test_console_script(tmp_path, console_script):
    good = subprocess.run([console_script, "validate", "gaits/running.yaml"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert good.returncode == 0, good.stderr
    assert good.stdout.startswith("gaits/running.yaml: valid mode graph 'running'")
    assert "6 dof, 80 kg" in good.stdout and good.stderr == ""

    graph, _, _ = write_case(tmp_path, [("        target: flight", "        target: fligth")])
    bad = subprocess.run([console_script, "validate", str(graph)], capture_output=True,
                         text=True, timeout=120)
    assert bad.returncode == 2
    assert bad.stdout == ""
    assert bad.stderr.count("\n") == 1
    assert bad.stderr.startswith(f"{graph}:{line_of(TEXT, '        target: flight')}: modes.stance.transitions[0].target: "
                                 f"unknown mode 'fligth'; known modes: stance, flight")


@pytest.mark.parametrize("values, message", [
    (["flying=0.05"], "--min-duration: unknown mode 'flying'; expected one of stance, flight"),
    (["stance=0.7"], "--min-duration: stance=0.7 s: expected more than 0.01 s (every phase's "
                     "least) and less than the mode's max_duration (0.6 s)"),
    (["stance=0.005"], "--min-duration: stance=0.005 s: expected more than 0.01 s (every "
                       "phase's least) and less than the mode's max_duration (0.6 s)"),
    (["stance=0.05", "stance=0.06"], "--min-duration: stance given twice"),
])
def test_gait_solve_min_duration_names_the_mode(capsys, monkeypatch, values, message):
    """--min-duration MODE=S: a mode the step does not pass through, a mode given twice, or
    S outside (min_duration, max_duration) is an error naming the option before any solve."""
    monkeypatch.chdir(ROOT)
    args = [a for v in values for a in ("--min-duration", v)]
    assert main(["gait", "solve", "gaits/running.yaml", *args]) == 2
    _, err = capsys.readouterr()
    assert err == f"gaits/running.yaml: {message}\n"


@pytest.mark.parametrize("args, message", [
    (["--max-duration", "flying=0.1"],
     "--max-duration: unknown mode 'flying'; expected one of stance, flight"),
    (["--max-duration", "flight=0.9"], "--max-duration: flight=0.9 s: expected more than 0.01 s "
     "(every phase's least) and less than the mode's max_duration (0.8 s)"),
    (["--max-duration", "flight=0.1", "--max-duration", "flight=0.2"],
     "--max-duration: flight given twice"),
    (["--min-duration", "flight=0.12", "--max-duration", "flight=0.1"],
     "--max-duration: flight=0.1 s: expected more than its least duration (0.12 s)"),
])
def test_gait_solve_max_duration_names_the_mode(capsys, monkeypatch, args, message):
    """--max-duration MODE=S: as --min-duration's errors, and a mode bounded above by no more
    than it is bounded below; each names the option before any solve."""
    monkeypatch.chdir(ROOT)
    assert main(["gait", "solve", "gaits/running.yaml", *args]) == 2
    _, err = capsys.readouterr()
    assert err == f"gaits/running.yaml: {message}\n"


def test_validate_gives_a_linear_spring_in_n_per_m(capsys):
    assert main(["validate", str(ROOT / "tests" / "data" / "spring_foot.yaml")]) == 0
    assert "spring     leg_spring on leg, rest 0, K (stance 10000, flight 10000) N/m" in \
        capsys.readouterr().out
