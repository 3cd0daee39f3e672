"""Basin-of-attraction maps: the CLI's files, the perturbation convention, and Dask == local."""

import json
from pathlib import Path

import numpy as np
import pytest

from hybridkit.cli import main
from hybridkit.control.basin import basin_map
from hybridkit.executor import LocalExecutor

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level.json"
DLQR = ROOT / "controllers" / "dlqr.yaml"
USER = ROOT / "examples" / "saturated_dlqr.yaml"


def test_basin_cli_writes_map_and_matches_a_direct_run(tmp_path, capsys):
    from hybridkit.controllers import load_controller

    from hybridkit.control.closed_loop import design_controller, run_closed_loop
    from hybridkit.gait.file import load_gait

    out = tmp_path / "basin"
    code = main(["basin", str(GAIT), "--controller", str(DLQR), "--axes", "4", "7",
                 "--range", "0.05", "--grid", "3", "--steps", "3", "-o", str(out),
                 "--workers", "1", "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert code == 0 and summary["coordinates"] == ["dhip_1", "dknee_2"]
    data = json.loads((out / "basin.json").read_text())
    assert data["format"] == "hybridkit.basin/1" and data["offsets"] == [-0.05, 0.0, 0.05]
    cells = data["controllers"][0]["cells"]
    assert len(cells) == 9 and [(c["a"], c["b"]) for c in cells[:3]] == \
        [(-0.05, -0.05), (0.0, -0.05), (0.05, -0.05)]
    centre = cells[4]
    assert (centre["a"], centre["b"]) == (0.0, 0.0)
    assert centre["status"] == "settled" and centre["settled_at"] == 0   # x(0) = x*
    # a corner cell is the run x(0) = x* (1 + p) with p_4 = 0.05, p_7 = -0.05
    gait = load_gait(GAIT)
    controller, _ = load_controller(DLQR)
    design_controller(controller, gait)
    p = np.zeros(8)
    p[4], p[7] = 0.05, -0.05
    run = run_closed_loop(gait, controller, p, 3)
    assert run.steps[0]["x"][4] == pytest.approx(gait.x[4] * 1.05)
    assert (cells[2]["status"], cells[2]["final_error"]) == (run.status, run.steps[-1]["error"])
    assert len((out / "basin.csv").read_text().splitlines()) == 10
    assert (out / "basin_dlqr.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in (out / "basin_dlqr.svg").read_text()[:2000]
    assert sorted(p.name for p in out.iterdir()) == [      # written atomically: no temporaries
        "basin.csv", "basin.json", "basin_dlqr.png", "basin_dlqr.svg"]


@pytest.mark.parametrize("argv, expected", [
    (["--axes", "4", "8"], "--axes: expected two distinct section coordinates in 0..7"),
    (["--axes", "4", "4"], "--axes: expected two distinct section coordinates in 0..7"),
])
def test_basin_bad_axes(argv, expected, tmp_path, capsys):
    code = main(["basin", str(GAIT), "--controller", str(DLQR), "-o", str(tmp_path), *argv])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith(str(GAIT)) and expected in err and "\n" not in err


def test_basin_bad_controller_spec(tmp_path, capsys):
    spec = tmp_path / "bad.yaml"
    spec.write_text("class: NoSuchController\n")
    code = main(["basin", str(GAIT), "--controller", str(spec), "-o", str(tmp_path)])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith(str(spec)) and "class" in err


def test_dask_cluster_gives_the_local_cells():
    distributed = pytest.importorskip("distributed")
    from hybridkit.executor import DaskExecutor

    kw = {"axes": (4, 7), "span": 0.08, "grid": 2, "steps": 3, "progress": None}
    with LocalExecutor(2) as local:
        expected = basin_map(GAIT, [DLQR, USER], executor=local, **kw)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster, \
            DaskExecutor(cluster.scheduler_address) as dask:
        got = basin_map(GAIT, [DLQR, USER], executor=dask, **kw)
    assert got.cells == expected.cells                # every field of every cell, exactly
    assert [len(v) for v in got.cells.values()] == [4, 4]
