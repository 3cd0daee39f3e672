"""Absolute start offsets in section coordinates (issue 16 item 3): ``--offset NAME=VALUE``."""

import json
from pathlib import Path

import numpy as np
import pytest

from hybridkit import load_gait
from hybridkit.cli import main
from hybridkit.model.section import section_names, section_offset

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level_basin10.json"
DLQR = ROOT / "controllers" / "dlqr.yaml"


def test_offset_vector_from_names():
    system = load_gait(GAIT).system
    assert section_names(system)[4] == "dhip_1"
    offset = section_offset(system, [("dhip_1", 0.5), ("knee_2", -0.01)])
    assert offset.tolist() == [0, 0, 0, -0.01, 0.5, 0, 0, 0]
    with pytest.raises(ValueError, match="unknown section coordinate 'leg_1'; expected one of: "
                                         "hip_1, knee_1, hip_2, knee_2, dhip_1"):
        section_offset(system, [("leg_1", 0.01)])
    with pytest.raises(ValueError, match="dhip_1 given twice"):
        section_offset(system, [("dhip_1", 0.1), ("dhip_1", 0.2)])


def test_run_starts_at_the_offset_and_records_it(tmp_path, capsys):
    out = tmp_path / "run.json"
    assert main(["run", str(GAIT), "--controller", str(DLQR), "--perturb", "0.01",
                 "--offset", "dhip_1=0.05", "--offset", "knee_1=-0.002", "--steps", "2",
                 "-o", str(out)]) == 0
    data = json.loads(out.read_text())
    x_star = load_gait(GAIT).x
    expected = x_star * 1.01
    expected[4] += 0.05
    expected[1] -= 0.002
    assert np.array(data["steps"][0]["x"]) == pytest.approx(expected, abs=1e-15)
    assert data["offset"] == {"dhip_1": 0.05, "knee_1": -0.002} and data["perturb"] == 0.01


@pytest.mark.parametrize("args, text", [
    (["--offset", "leg_1=0.01"], "--offset: unknown section coordinate 'leg_1'"),
    (["--offset", "dhip_1"], "expected NAME=VALUE"),
    (["--offset", "dhip_1=nan"], "expected NAME=VALUE with a finite number"),
])
def test_bad_offsets_exit_2_with_one_line(tmp_path, capsys, args, text):
    try:
        code = main(["run", str(GAIT), "--controller", str(DLQR), "--steps", "1"] + args)
    except SystemExit as exc:                     # argparse's own errors exit
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and text in err and len(err.strip().splitlines()) == 1, err


def test_basin_cells_start_at_their_offset(tmp_path, capsys):
    out = tmp_path / "basin"
    assert main(["basin", str(GAIT), "--controller", str(DLQR), "--grid", "2", "--range", "0.01",
                 "--steps", "2", "--workers", "1", "--offset", "dknee_2=0.1", "-o", str(out)]) == 0
    data = json.loads((out / "basin.json").read_text())
    assert data["start_offset"] == {"dknee_2": 0.1}
    assert main(["basin", str(GAIT), "--controller", str(DLQR), "--grid", "2", "--steps", "1",
                 "--workers", "1", "--offset", "leg=1", "-o", str(tmp_path / "b2")]) == 2
    assert "--offset: unknown section coordinate 'leg'" in capsys.readouterr().err
