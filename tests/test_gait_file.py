"""Gait files (DESIGN.md section 3): bad input is a one-line error naming file and key."""

import json
from pathlib import Path

import pytest

from hybridkit.cli import main
from hybridkit.errors import SpecError
from hybridkit.gait.file import load_gait, write_json_atomic

ROOT = Path(__file__).resolve().parent.parent
GOOD = {"format": "hybridkit.gait/1", "graph": str(ROOT / "gaits" / "running.yaml"),
        "slope_deg": 0.0, "period": 1,
        "control": {"stance_intervals": 1, "flight_intervals": 1, "stance_dt": None, "flight_dt": None},
        "x": [0.229, -1.014, -0.46, -1.493, -5.307, -2.382, -0.027, 3.513],
        "u": [13.7, 17.6, -20.7, 9.5, -38.0, 26.5]}


def write(tmp_path, **changes):
    path = tmp_path / "gait.json"
    path.write_text(json.dumps({**GOOD, **changes}))      # json writes float('nan') as NaN
    return path


def test_good_file_loads(tmp_path):
    gait = load_gait(write(tmp_path))
    assert gait.system.n_controls == 6 and gait.period == 1 and len(gait.x) == 8


CASES = {
    "format": ({"format": "hybridkit.gait/9"}, "format", "expected 'hybridkit.gait/1'"),
    "short-x": ({"x": GOOD["x"][:7]}, "x", "expected 8 numbers, got 7"),
    "long-u": ({"u": GOOD["u"] + [1.0]}, "u", "expected 6 numbers, got 7"),
    "nan": ({"x": GOOD["x"][:3] + [float("nan")] + GOOD["x"][4:]}, "x[3]", "expected a finite number"),
    "string": ({"u": ["a"] + GOOD["u"][1:]}, "u[0]", "expected a finite number"),
    "graph": ({"graph": "nowhere.yaml"}, "graph", "not found"),
    "slope": ({"slope_deg": "five"}, "slope_deg", "expected a finite number"),
    "intervals": ({"control": {**GOOD["control"], "stance_intervals": 0}},
                  "control.stance_intervals", "expected a positive integer"),
    "dt": ({"control": {**GOOD["control"], "stance_intervals": 4}}, "control.stance_dt",
           "expected the interval duration"),
    "control-key": ({"control": {**GOOD["control"], "hop_intervals": 2}}, "control.hop_intervals",
                    "unknown key"),
    "period": ({"period": 0}, "period", "expected a positive integer"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_gait_file(tmp_path, capsys, case):
    changes, key, expected = CASES[case]
    path = write(tmp_path, **changes)
    with pytest.raises(SpecError) as info:
        load_gait(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {key}: ") and expected in message
    assert main(["gait", "check", str(path)]) == 2
    _, err = capsys.readouterr()
    assert err.startswith(f"{path}: {key}: ") and err.count("\n") == 1


def test_missing_key_and_bad_json(tmp_path):
    path = tmp_path / "gait.json"
    path.write_text(json.dumps({k: v for k, v in GOOD.items() if k != "u"}))
    with pytest.raises(SpecError, match=r"gait.json: u: missing key"):
        load_gait(path)
    path.write_text("{not json")
    with pytest.raises(SpecError, match=r"gait.json:1: not valid JSON"):
        load_gait(path)


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    path = tmp_path / "gait.json"
    write_json_atomic(path, {"a": 1})
    with pytest.raises(TypeError):
        write_json_atomic(path, {"a": object()})          # not serialisable mid-write
    assert json.loads(path.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["gait.json"]   # no temporary left behind


def test_shipped_data_is_found_from_the_package():
    from hybridkit.data import data_path
    gait = load_gait(data_path("gaits", "running_level.json"))
    assert gait.system.robot.total_mass == pytest.approx(80.0)
    with pytest.raises(FileNotFoundError, match="gaits/nope.json"):
        data_path("gaits", "nope.json")
