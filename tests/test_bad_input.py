"""Bad input never crashes and never destroys (issue 17, DESIGN.md sections 4 and 6).

Every verb is fed bad numbers, outputs that are inputs, folders or paths under a file, broken
controller specs and modules, bad robots and hostile files: each must exit 2 with one line on
stderr (no traceback) before doing any work, and leave its inputs as they were. A property
test feeds mutated gait files, run files, controller specs and mode graphs to the loaders.
"""

import copy
import json
import os
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from hybridkit.controllers import load_controller
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hybridkit.cli import main
from hybridkit.errors import HybridkitError
from hybridkit.files import atomic_open, read_json_object, write_json_atomic
from hybridkit.gait.file import load_gait
from hybridkit.model.spec import load_graph
from hybridkit.results import Status
from hybridkit.simulation import simulate
from hybridkit.simulation.trajectory import load_source

ROOT = Path(__file__).resolve().parent.parent
GAIT = ROOT / "gaits" / "running_level.json"
GRAPH = ROOT / "gaits" / "running.yaml"
URDF = ROOT / "urdf" / "kneed_biped.urdf"
PP = ROOT / "controllers" / "pole_placement.yaml"
DLQR = ROOT / "controllers" / "dlqr.yaml"
GAIT_DATA = json.loads(GAIT.read_text())


def exit_code(argv) -> int:
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:                       # argparse refuses before main's body
        return exc.code


def refused(capsys, *argv, start: str | None = None, contains: str | None = None) -> str:
    """``hybridkit argv`` exits 2 with one line on stderr (no traceback); that line."""
    code = exit_code(argv)
    out, err = capsys.readouterr()
    assert code == 2, err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert "Traceback" not in err and len(err) < 700, err
    if start is not None:
        assert err.startswith(str(start)), err
    if contains is not None:
        assert contains in err, err
    return err


def snapshot(*paths) -> dict:
    return {p: Path(p).read_bytes() for p in paths}


def no_work(*args, **kwargs):
    raise AssertionError("work started before the input was refused")


@pytest.fixture
def work(tmp_path, monkeypatch):
    """A folder with copies of the gait, graph, URDF and controller specs (graph paths kept)."""
    for sub, name in (("gaits", "running_level.json"), ("gaits", "running.yaml"),
                      ("urdf", "kneed_biped.urdf"), ("controllers", "dlqr.yaml"),
                      ("controllers", "pole_placement.yaml")):
        (tmp_path / sub).mkdir(exist_ok=True)
        (tmp_path / sub / name).write_bytes((ROOT / sub / name).read_bytes())
    (tmp_path / "file").write_text("a regular file\n")
    monkeypatch.chdir(tmp_path)
    return tmp_path


def spec(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


# -- numbers: refused while the arguments are parsed, naming the option ----------------------
NUMBERS = {
    "run": [("--steps", "-1"), ("--steps", "0"), ("--steps", "1e3"), ("--perturb", "nan"),
            ("--perturb", "inf"), ("--perturb", "-inf")],
    "table3": [("--workers", "0"), ("--steps", "-1"), ("--steps", "x")],
    "play": [("--fps", "1e7"), ("--fps", "0"), ("--fps", "nan"), ("--rate", "0"),
             ("--rate", "1e9"), ("--steps", "0"), ("--steps", "100000")],
    "gait solve": [("--speed", "nan"), ("--starts", "0"), ("--slope", "95"), ("--slope", "inf"),
                   ("--period", "0"), ("--seed", "-1"), ("--max-iter", "0"), ("--jitter", "-1"),
                   ("--friction", "0"), ("--stance-intervals", "0"), ("--stance-dt", "-0.1"),
                   ("--robust", "1.5"), ("--clearance", "nan"),
                   ("--entry-force", "9" * 5000), ("--max-cot", "0"), ("--max-cot", "nan")],
    "basin": [("--grid", "1000"), ("--grid", "1"), ("--range", "nan"), ("--steps", "0"),
              ("--workers", "0")],
    "plot stick": [("--step", "-1")],
    "plot phase": [("--steps", "0")],
    "reproduce": [("--workers", "0")],
}
POSITIONAL = {"run": [GAIT, "--controller", DLQR], "table3": [GAIT], "play": [GAIT],
              "gait solve": [GRAPH], "basin": [GAIT, "--controller", DLQR],
              "plot stick": [GAIT, "-o", "x"], "plot phase": [GAIT, "-o", "x"], "reproduce": []}
NUMBER_CASES = [(verb, option, value) for verb, cases in NUMBERS.items() for option, value in cases]


@pytest.mark.parametrize("verb,option,value", NUMBER_CASES,
                         ids=[f"{v}{o}={x[:8]}" for v, o, x in NUMBER_CASES])
def test_numbers_are_refused_naming_the_option(capsys, tmp_path, monkeypatch, verb, option, value):
    monkeypatch.chdir(tmp_path)
    err = refused(capsys, *verb.split(), *POSITIONAL[verb], option, value,
                  start=f"hybridkit {verb.split()[0]}")
    assert f": argument {option}: " in err
    assert "expected" in err
    assert list(tmp_path.iterdir()) == []                   # nothing written


# -- outputs that are inputs, folders, or under a file ------------------------------------
def output_cases(w: Path):
    gait, graph, urdf = w / "gaits/running_level.json", w / "gaits/running.yaml", \
        w / "urdf/kneed_biped.urdf"
    dlqr = w / "controllers/dlqr.yaml"
    run = [gait, "--controller", dlqr, "--steps", "1"]
    return {
        "run -o gait": (["run", *run, "-o", gait], gait, "it is the gait file"),
        "run --html gait": (["run", *run, "--html", gait], gait, "it is the gait file"),
        "run -o spec": (["run", *run, "-o", dlqr], dlqr, "the controller spec"),
        "run -o graph": (["run", *run, "-o", graph], graph, "the mode graph"),
        "run -o urdf": (["run", *run, "-o", urdf], urdf, "the URDF"),
        "run -o via ..": (["run", *run, "-o", w / "gaits/../gaits/running_level.json"], None,
                          "the gait file"),
        "run -o folder": (["run", *run, "-o", w / "gaits"], None, "expected a file path"),
        "run -o under file": (["run", *run, "-o", w / "file/run.json"], None, "is a file"),
        "run -o == --html": (["run", *run, "-o", w / "r.json", "--html", w / "r.json"], None,
                             "written twice"),
        "solve -o graph": (["gait", "solve", graph, "-o", graph], graph, "the mode graph"),
        "solve -o urdf": (["gait", "solve", graph, "-o", urdf], urdf, "the URDF"),
        "solve -o warm start": (["gait", "solve", graph, "--warm-start", gait, "-o", gait], gait,
                                "the warm start"),
        "solve -o robust spec": (["gait", "solve", graph, "--robust", "0.05",
                                  "--robust-controller", dlqr, "-o", dlqr], dlqr, "spec"),
        "solve -o folder": (["gait", "solve", graph, "-o", w], None, "expected a file path"),
        "play --html gait": (["play", gait, "--html", gait], gait, "the gait file"),
        "play --html graph": (["play", gait, "--html", graph], graph, "the mode graph"),
        "play --html folder": (["play", gait, "--html", w], None, "expected a file path"),
        "play --html under file": (["play", gait, "--html", w / "file/x.html"], None, "is a file"),
        "table3 -o gait": (["table3", gait, "-o", gait], gait, "the gait file"),
        "table3 -o .md": (["table3", gait, "-o", w / "t.md"], None, "written twice"),
        "table3 -o under file": (["table3", gait, "-o", w / "file/t.csv"], None, "is a file"),
        "basin -o file": (["basin", gait, "--controller", dlqr, "-o", gait], gait,
                          "expected a folder"),
        "basin -o under file": (["basin", gait, "--controller", dlqr, "-o", w / "file/b"], None,
                                "is a file"),
        "plot -o under file": (["plot", "stick", gait, "-o", w / "file/fig"], None, "is a file"),
        "plot -o folder": (["plot", "stick", gait, "-o", w / "gaits"], None, None),
        "plot -o input": (["plot", "stick", w / "gaits/fig.png", "-o", w / "gaits/fig"],
                          w / "gaits/fig.png", "it is the gait file"),
        "reproduce -o file": (["reproduce", "-o", gait], gait, "expected a folder"),
        "reproduce -o under file": (["reproduce", "-o", w / "file/report"], None, "is a file"),
        "reproduce -o checkout": (["reproduce", "-o", ROOT], None, "the shipped gaits folder"),
    }


OUTPUT_IDS = list(output_cases(Path("/w")))


@pytest.mark.parametrize("case", OUTPUT_IDS)
def test_outputs_never_destroy_inputs(work, capsys, case):
    (work / "gaits/fig.png").write_bytes((work / "gaits/running_level.json").read_bytes())
    argv, victim, message = output_cases(work)[case]
    if case == "plot -o folder":
        (work / "gaits.png").mkdir()           # the stem's .png is a folder
    before = snapshot(*(work / p for p in ("gaits/running_level.json", "gaits/running.yaml",
                                           "urdf/kneed_biped.urdf", "controllers/dlqr.yaml")))
    err = refused(capsys, *argv, contains=message)
    assert "-o" in err or "--html" in err
    if victim is not None:
        assert err.startswith(f"{victim}:")
    assert snapshot(*before) == before
    assert not [p for p in work.rglob(".*") if p.is_file()]      # no temporaries left


@pytest.mark.parametrize("where", ["gaits", "gaits/report", "link", "link/report"])
def test_reproduce_never_writes_into_the_shipped_gaits(tmp_path, capsys, monkeypatch, where):
    """``reproduce -o`` the shipped gaits folder, a folder in it, or either through a
    symbolic link: refused before any work, nothing written there (issue 28)."""
    (tmp_path / "link").symlink_to(ROOT / "gaits")
    monkeypatch.setattr("hybridkit.reproduce.pipeline.reproduce", no_work)
    target = (ROOT if where.startswith("gaits") else tmp_path) / where
    before = sorted((ROOT / "gaits").iterdir())
    it = "it is" if where in ("gaits", "link") else "it lies in"
    refused(capsys, "reproduce", "-o", target, "--quick",
            start=f"{target}: -o: refused: {it} the shipped gaits folder")
    assert sorted((ROOT / "gaits").iterdir()) == before


# -- controller specs and user modules ------------------------------------------------------
SPECS = {
    "typo": ("class: PolePlacement\nparams: {raduis: 0.9}\n",
             "params.raduis: unknown parameter of PolePlacement; did you mean 'radius'?"),
    "dlqr typo": ("class: DLQR\nparams: {Q: 1, r: 0.01}\n", "did you mean 'R'?"),
    "radius 2": ("class: PolePlacement\nparams: {radius: 2}\n",
                 "params.radius: expected a number in [0, 1), got 2"),
    "radius big": ("class: PolePlacement\nparams: {radius: big}\n", "got 'big'"),
    "radius nan": ("class: PolePlacement\nparams: {radius: .nan}\n", "params.radius"),
    "pole count": ("class: PolePlacement\nparams: {poles: [0.1, 0.2]}\n",
                   "params.poles: expected a list of 8 real numbers"),
    "pole outside": ("class: PolePlacement\nparams: {poles: [0, 0, 0, 0, 0, 0, 0, 1.5]}\n",
                     "inside the unit circle"),
    "radius and poles": ("class: PolePlacement\nparams: {radius: 0.1, poles: [0, 0, 0, 0, 0, 0, "
                         "0, 0]}\n", "got both"),
    "Q negative": ("class: DLQR\nparams: {Q: -1, R: 0.01}\n", "params.Q: expected non-negative"),
    "Q nan": ("class: DLQR\nparams: {Q: [1, .nan, 1, 1, 1, 1, 1, 1], R: 1}\n",
              "params.Q: expected finite numbers"),
    "Q size": ("class: DLQR\nparams: {Q: [1, 1], R: 1}\n", "8 diagonal entries"),
    "R zero": ("class: DLQR\nparams: {Q: 1, R: 0}\n", "params.R: expected positive"),
    "R inf": ("class: DLQR\nparams: {Q: 1, R: .inf}\n", "params.R: expected finite"),
    "R huge int": (f"class: DLQR\nparams: {{Q: 1, R: {'9' * 400}}}\n", "params.R"),
    "OGY index": ("class: LinearOGY\nparams: {radius: 0.2, candidates: 3, index: 5}\n",
                  "params.index: expected an integer in [0, 3)"),
    "OGY select": ("class: LinearOGY\nparams: {select: best}\n", "params.select"),
    "delayed K": ("class: DelayedFeedback\nparams: {K: [1, 2]}\n", "params.K: expected 48"),
    "unknown class": ("class: Magic\nparams: {}\n", "class: unknown controller 'Magic'"),
    "not a mapping": ("- PolePlacement\n", "expected a mapping"),
}
MODULES = {
    "missing import": ("import nonexistent_module_xyz\n", "ModuleNotFoundError"),
    "syntax error": ("def f(:\n", "SyntaxError"),
    "raises": ("raise RuntimeError('boom while importing')\n", "RuntimeError: boom while importing"),
    "exits": ("import sys\nsys.exit(3)\n", "SystemExit"),
    "no class": ("X = 1\n", "'Mine' in module"),
    "not a controller": ("class Mine:\n    pass\n", "not a hybridkit Controller subclass"),
}


SPEC_CASES = [("run", case) for case in SPECS] + [
    (verb, case) for verb in ("basin", "table3", "plot")
    for case in ("typo", "radius 2", "pole count", "R zero")]


@pytest.mark.parametrize("verb,case", SPEC_CASES, ids=[f"{v}-{c}" for v, c in SPEC_CASES])
def test_bad_controller_specs_exit_2(tmp_path, capsys, monkeypatch, verb, case):
    """Every case through run, a sample through the other verbs that take a spec."""
    monkeypatch.chdir(tmp_path)
    path = spec(tmp_path, "c.yaml", SPECS[case][0])
    argv = {"run": ["run", GAIT, "--controller", path, "--steps", "1"],
            "basin": ["basin", GAIT, "--controller", path, "-o", tmp_path / "b"],
            "table3": ["table3", GAIT, "--controller", path],
            "plot": ["plot", "eigenvalues", GAIT, "--controller", path, "-o", tmp_path / "e"]}[verb]
    refused(capsys, *argv, start=path, contains=SPECS[case][1])


@pytest.mark.parametrize("case", MODULES)
def test_user_module_errors_are_one_line(tmp_path, capsys, monkeypatch, case):
    monkeypatch.chdir(tmp_path)
    name = f"usermod_{abs(hash(case))}"
    (tmp_path / f"{name}.py").write_text(MODULES[case][0])
    path = spec(tmp_path, "user.yaml", f"class: {name}:Mine\nparams: {{}}\n")
    try:
        err = refused(capsys, "run", GAIT, "--controller", path, start=f"{path}: class: ",
                      contains=MODULES[case][1])
    finally:
        sys.modules.pop(name, None)
    assert name in err


def test_debug_prints_the_traceback(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "boom_mod.py").write_text("raise RuntimeError('boom')\n")
    path = spec(tmp_path, "user.yaml", "class: boom_mod:Mine\n")
    try:
        for argv in (["--debug", "run", GAIT, "--controller", path],
                     ["run", GAIT, "--controller", path, "--debug"]):
            assert exit_code(argv) == 2
            err = capsys.readouterr().err
            assert "Traceback" in err and "RuntimeError: boom" in err
            assert err.splitlines()[-1].startswith(f"{path}: class: cannot import module")
    finally:
        sys.modules.pop("boom_mod", None)


def test_non_finite_controls_end_the_run_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "nan_mod.py").write_text(textwrap.dedent("""\
        import numpy as np
        from hybridkit.controllers import Controller

        class Mine(Controller):
            def design(self, A, B):
                pass

            def control(self, k, x):
                return self.u_star * np.nan
        """))
    path = spec(tmp_path, "user.yaml", "class: nan_mod:Mine\n")
    try:
        assert exit_code(["run", GAIT, "--controller", path, "-o", tmp_path / "r.json"]) == 1
    finally:
        sys.modules.pop("nan_mod", None)
    err = capsys.readouterr().err.splitlines()[-1]
    assert err.startswith("hybridkit: Mine.control at step 0: expected 6 finite controls")
    assert not (tmp_path / "r.json").exists()


# id: (fallback file name, its text (None: no file), what the message says)
FALLBACKS = {
    "broken YAML": ("fb.yaml", "class: DLQR\nparams: {Q: [1, 1\n", "fb.yaml:3: not valid YAML"),
    "missing": ("none.yaml", None, "no file none.yaml"),
    "not UTF-8": ("fb.yaml", "class: DLQR\nparams: {R: \udcff}\n", "expected UTF-8 text"),
    "unreadable": ("fb.yaml", "class: DLQR\nparams: {R: 1}\n",
                   "fb.yaml: cannot be read (Permission denied)"),
    "raises at import": ("fb.yaml", "class: fb_boom:Law\n",
                         "fb.yaml: class: cannot import module 'fb_boom' (RuntimeError: boom)"),
    "another robot": ("fb.yaml", "class: DLQR\nparams: {Q: [1, 1, 1, 0.1, 0.1, 0.1], R: 1}\n",
                      "fb.yaml:2: params.Q: expected a number, 8 diagonal entries"),
    "plans on the map": ("fb.yaml", "class: StepMPC\nparams: {fallback: fb.yaml}\n",
                         "expected a law that does not plan on the map, got StepMPC"),
}


@pytest.mark.parametrize("case", FALLBACKS)
def test_step_mpc_fallback_is_checked_with_the_spec(tmp_path, capsys, monkeypatch, case):
    """A StepMPC ``fallback:`` spec is read and checked (against the gait's sizes) when the
    StepMPC spec is, before any work: exit 2 naming the spec and params.fallback (issue 28)."""
    monkeypatch.chdir(tmp_path)
    name, text, message = FALLBACKS[case]
    if text is not None:
        (tmp_path / name).write_text(text, errors="surrogateescape")
    (tmp_path / "fb_boom.py").write_text("raise RuntimeError('boom')\n")
    if case == "unreadable":                      # chmod 000 does not stop root
        read_bytes = Path.read_bytes

        def refuse(self):
            if self.name == name:
                raise PermissionError(13, "Permission denied", str(self))
            return read_bytes(self)
        monkeypatch.setattr(Path, "read_bytes", refuse)
    monkeypatch.setattr("hybridkit.control.closed_loop.design_controller", no_work)
    mpc = spec(tmp_path, "mpc.yaml", f"class: StepMPC\nparams:\n  horizon: 2\n  fallback: {name}\n")
    try:
        refused(capsys, "run", GAIT, "--controller", mpc, "-o", tmp_path / "run.json",
                start=f"{mpc}:4: params.fallback: ", contains=message)
    finally:
        sys.modules.pop("fb_boom", None)
    assert not (tmp_path / "run.json").exists()


def test_step_mpc_fallback_is_an_input(work, capsys, monkeypatch):
    """``run -o`` may replace neither the StepMPC spec's fallback spec nor the module of
    its class (issue 28)."""
    monkeypatch.setattr("hybridkit.control.closed_loop.design_controller", no_work)
    (work / "fb_law.py").write_text("from hybridkit.controllers import DLQR\n\n\n"
                                    "class Law(DLQR):\n    pass\n")
    user = spec(work, "user_fb.yaml", "class: fb_law:Law\nparams: {R: 1}\n")
    dlqr = work / "controllers/dlqr.yaml"
    before = snapshot(dlqr, user, work / "fb_law.py")
    try:
        for fallback, victim, what in ((dlqr, dlqr, "the StepMPC fallback spec"),
                                       (user, work / "fb_law.py",
                                        "the module of the StepMPC fallback spec")):
            mpc = spec(work, "mpc.yaml", f"class: StepMPC\nparams: {{fallback: {fallback}}}\n")
            refused(capsys, "run", GAIT, "--controller", mpc, "-o", victim,
                    start=f"{victim}: -o: refused: it is {what}, an input of this command")
    finally:
        sys.modules.pop("fb_law", None)
    assert snapshot(*before) == before


# -- robots ---------------------------------------------------------------------------------
ROBOTS = {
    "negative mass": ('<mass value="8"/>', '<mass value="-8"/>', "<link name='thigh_1'> <mass>"),
    "zero mass": ('<mass value="50"/>', '<mass value="0"/>', "<link name='hip'> <mass>: "
                  "attribute 'value': expected a mass > 0 kg"),
    "negative inertia": ('ixx="0.135" ixy="0"', 'ixx="-0.135" ixy="0"',
                         "<link name='thigh_1'> <inertia>: expected a positive semi-definite"),
    "triangle": ('<inertia ixx="0.146" ixy="0" ixz="0" iyy="0.146" iyz="0" izz="0"/>',
                 '<inertia ixx="0.146" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0"/>',
                 "<link name='shank_1'> <inertia>: expected principal moments that satisfy the "
                 "triangle inequality"),
    "indefinite off-diagonal": ('<inertia ixx="0.146" ixy="0" ixz="0" iyy="0.146" iyz="0" izz="0"/>',
                                '<inertia ixx="0.146" ixy="0.5" ixz="0" iyy="0.146" iyz="0" izz="0"/>',
                                "<link name='shank_1'> <inertia>: expected a positive "
                                "semi-definite"),
}


@pytest.mark.parametrize("case", ROBOTS)
def test_bad_masses_and_inertias_name_the_link(work, capsys, case):
    old, new, message = ROBOTS[case]
    urdf = work / "urdf/kneed_biped.urdf"
    assert old in urdf.read_text()
    urdf.write_text(urdf.read_text().replace(old, new, 1))
    refused(capsys, "validate", work / "gaits/running.yaml", start=work / "gaits/running.yaml",
            contains=f"kneed_biped.urdf: {message}")


@pytest.mark.parametrize("new, values", [('<limit effort="500" velocity="50"/>', "lower = 0, upper = 0"),
                                         ('<limit lower="1" upper="-1" effort="500" velocity="50"/>',
                                          "lower = 1, upper = -1")],
                         ids=["no range", "reversed"])
def test_a_joint_range_that_cannot_move_names_the_joint(work, capsys, new, values):
    """URDF limits are stops: a joint whose <limit> gives no range (lower and upper default to
    0) or a reversed one is refused, naming the joint, not failed at every step."""
    old = '<limit lower="-3.1416" upper="3.1416" effort="500" velocity="50"/>'
    urdf = work / "urdf/kneed_biped.urdf"
    urdf.write_text(urdf.read_text().replace(old, new, 1))
    refused(capsys, "validate", work / "gaits/running.yaml", start=work / "gaits/running.yaml",
            contains=f"kneed_biped.urdf: <joint name='hip_1'> <limit>: {values}: the limits are "
                     "stops the joint cannot pass (both are 0 when not given); expected lower < upper")


@pytest.mark.parametrize("old, new, key, position", [
    ("locked: {knee_1: 0.0}", "locked: {knee_1: 1.0e+308}", "modes.unlocked.locked.knee_1",
     "1e+308"),
    ("locked: {knee_1: 0.0}", "locked: {knee_1: 1.0}", "modes.unlocked.locked.knee_1", "1"),
    ("fixed: {knee_1: upper, knee_2: upper}", "fixed: {knee_1: upper, knee_2: -3}",
     "section.fixed.knee_2", "-3"),
], ids=["1e308", "beyond the upper stop 0", "fixed below the lower stop"])
def test_a_weld_beyond_the_stops_is_refused(tmp_path, capsys, old, new, key, position):
    """A joint locked (or fixed at the section) at a value beyond its URDF stops is refused
    by validate, naming the key and the stops (issue 28)."""
    for sub, name in (("gaits", "kneed_walker.yaml"), ("urdf", "kneed_walker.urdf")):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / name).write_text((ROOT / sub / name).read_text())
    graph = tmp_path / "gaits/kneed_walker.yaml"
    assert old in graph.read_text()
    graph.write_text(graph.read_text().replace(old, new, 1))
    joint = key.rsplit(".", 1)[1]
    refused(capsys, "validate", graph, start=graph,
            contains=f": {key}: expected a position within the URDF stops of joint '{joint}', "
                     f"[-2.5, 0] rad (a joint cannot be held beyond them), got {position} rad")


def test_point_masses_and_rods_are_valid(capsys):
    """Zero principal moments (a point mass, a thin rod about its axis) are accepted: both
    shipped robots use them."""
    assert main(["validate", str(GRAPH)]) == 0
    assert main(["validate", str(ROOT / "gaits" / "compass_gait.yaml")]) == 0
    capsys.readouterr()


# -- starts no step can take, and steps that end ---------------------------------------------
@pytest.mark.parametrize("offset, message", [
    ("dhip_1=1e300", "dhip_1 = 1e+300: expected an offset within +-1000 rad/s"),
    ("dknee_2=-1001", "dknee_2 = -1001: expected an offset within +-1000 rad/s"),
    ("hip_1=7", "hip_1 = 7: expected an offset within +-6.2832 rad, the range between the "
                "joint's URDF stops [-3.1416, 3.1416] rad"),
    ("knee_2=-1e308", "knee_2 = -1e+308: expected an offset within +-6.2832 rad"),
], ids=["rate 1e300", "rate -1001", "angle 7", "angle -1e308"])
def test_offsets_no_start_can_take_are_refused(tmp_path, capsys, monkeypatch, offset, message):
    """``run --offset`` beyond a rate no leg joint reaches, or an angle offset beyond the
    joint's range between its stops: exit 2 before any work (the controller is not even
    designed), nothing run or written (issue 28; a rate of 1e300 ran for minutes)."""
    import hybridkit.control.closed_loop as closed_loop
    monkeypatch.setattr(closed_loop, "design_controller", no_work)
    refused(capsys, "run", GAIT, "--controller", DLQR, "--offset", offset, "-o",
            tmp_path / "run.json", start=f"{GAIT}: --offset: {message}")
    assert not (tmp_path / "run.json").exists()


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")
def test_a_huge_start_is_a_failed_step_not_a_hang(capsys):
    """A finite start whose derivative overflows (a rate of 1e300 rad/s) fails its step at
    once (the integrator's step size was NaN, its loop of rejected steps endless); a run from
    a huge perturbation falls at step 0, and the command line refuses --perturb beyond +-1."""
    gait = load_gait(GAIT)
    sim = simulate.Simulator(gait.system)
    x = gait.x.copy()
    x[4] = 1e300
    end = sim.step(*sim.section_map.to_full(x), gait.u, 0.0, simulate.StepRecord())
    assert end.status is Status.INTEGRATION and "not a number" in end.message
    from hybridkit.control.closed_loop import design_controller, run_closed_loop
    controller, _ = load_controller(DLQR)
    design_controller(controller, gait)
    run = run_closed_loop(gait, controller, 1e300, 5)
    assert run.status.value == "fell" and len(run.steps) == 1
    refused(capsys, "run", GAIT, "--controller", DLQR, "--perturb=1e300",
            contains="expected a relative perturbation in [-1, 1]")


def test_a_step_has_a_bounded_number_of_integrator_steps(monkeypatch):
    """Past MAX_INTEGRATOR_STEPS accepted steps a step fails (integration_failed): any finite
    start ends in bounded time. The shipped gaits take at most about 200."""
    gait = load_gait(GAIT)
    sim = simulate.Simulator(gait.system)
    assert sim.run(gait.x, gait.u).status is Status.OK
    monkeypatch.setattr(simulate, "MAX_INTEGRATOR_STEPS", 10)
    run = sim.run(gait.x, gait.u)
    assert run.status is Status.INTEGRATION
    assert "more than 10 integrator steps in one step" in run.message


# -- hostile files --------------------------------------------------------------------------
def gait_with(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "g.json"
    path.write_text(text)
    return path


def test_hostile_gait_files(tmp_path, capsys):
    base = dict(GAIT_DATA, graph=str(GRAPH))
    huge = json.dumps(base).replace(f'"period": {base["period"]}', '"period": ' + "7" * 5000)
    cases = {
        "5000-digit integer": (huge, "an integer of 5000 digits"),
        "400-digit number in x": (json.dumps(base).replace(
            json.dumps(base["x"][0]), "1" + "0" * 400, 1), "an integer of 401 digits"),
        "nested": ("[" * 100000, "not valid JSON"),
        "NaN in x": (json.dumps(dict(base, x=[float("nan")] * 8)), "x[0]: expected a finite"),
        "NUL in graph": (json.dumps(dict(base, graph="a\0b")), "graph: mode graph"),
        "long format": (json.dumps(dict(base, format="x" * 100000)), "format: expected"),
        "graph is a folder": (json.dumps(dict(base, graph=str(tmp_path))), "not found"),
    }
    for name, (text, message) in cases.items():
        path = gait_with(tmp_path, text)
        for argv in (["gait", "check", path], ["play", path, "--html", tmp_path / "p.html"],
                     ["run", path, "--controller", DLQR]):
            refused(capsys, *argv, start=path, contains=message)


# id: (file name, its text, what the message says)
NOT_GRAPHS = {
    "big text": ("big.txt", ("lorem ipsum hunter2 " * 100 + "\n") * 2000,
                 "1: expected a mapping, got text (a YAML scalar)"),
    "another YAML": ("system.yaml", "password: hunter2\nmodes: lorem\n",
                     "1: missing key 'format'"),
    "duplicate keys": ("system.yaml", "hunter2: 1\nhunter2: 2\n", "1: missing key 'format'"),
    "another format": ("netplan.yaml", "format: lorem-2\npassword: hunter2\n",
                       "1: format: expected 'hybridkit.graph/1', got the format of another kind "
                       "of file"),
    "a list": ("list.yaml", "- hunter2\n- lorem\n", "1: expected a mapping, got list"),
    "not YAML": ("setup.cfg", "[lorem]\npassword = hunter2: x\n", "2: not valid YAML: "),
    "a gait file": ("gait.json", json.dumps(GAIT_DATA),
                    "1: format: expected 'hybridkit.graph/1', got 'hybridkit.gait/1'"),
}


@pytest.mark.parametrize("case", NOT_GRAPHS)
def test_a_graph_that_is_not_one_quotes_none_of_it(tmp_path, capsys, case):
    """A gait whose graph (reached through ../) is not a mode graph: one line naming that
    file and what a mode graph is, quoting no line of a file of another format (issue 28)."""
    name, text, message = NOT_GRAPHS[case]
    (tmp_path / name).write_text(text)
    (tmp_path / "gaits").mkdir()
    path = tmp_path / "gaits" / "g.json"
    path.write_text(json.dumps(dict(GAIT_DATA, graph=f"../{name}")))
    graph = tmp_path / "gaits" / ".." / name
    for argv in (["gait", "check", path], ["run", path, "--controller", DLQR]):
        err = refused(capsys, *argv, start=f"{graph}:{message}")
        if case != "a gait file":
            assert "hunter2" not in err and "lorem" not in err
            assert err.endswith("; a mode graph is a YAML mapping with "
                                "'format: hybridkit.graph/1'\n")


def test_deep_yaml_is_one_line(tmp_path, capsys):
    graph = tmp_path / "deep.yaml"
    graph.write_text("a: " + "[" * 5000 + "]" * 5000 + "\n")
    refused(capsys, "validate", graph, start=graph)


# -- what hybridkit writes: strict JSON, the umask's mode, no temporaries ---------------------
def strict_loads(text: str):
    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def test_json_is_strict_and_says_why(tmp_path):
    path = tmp_path / "r.json"
    write_json_atomic(path, {"status": "diverged", "perturb": float("inf"),
                             "steps": [{"k": 0, "x": [1.0, float("nan")], "status": "ok"}]})
    data = strict_loads(path.read_text())
    assert data["perturb"] is None and data["non_finite"] == ["perturb"]
    assert data["steps"][0] == {"k": 0, "x": [1.0, None], "status": "non_finite",
                                "non_finite": ["x[1]"]}
    assert data["status"] == "diverged"


def test_what_run_writes_play_reads_back(tmp_path, capsys):
    run = tmp_path / "run.json"
    assert main(["run", str(GAIT), "--controller", str(DLQR), "--steps", "1", "-o", str(run),
                 "--json"]) == 0
    strict_loads(capsys.readouterr().out)
    strict_loads(run.read_text())
    assert main(["play", str(run), "--html", str(tmp_path / "run.html")]) == 0
    capsys.readouterr()


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002])
def test_files_get_the_umask_mode(tmp_path, umask):
    old = os.umask(umask)
    try:
        write_json_atomic(tmp_path / "a.json", {"a": 1})
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.json").stat().st_mode) == 0o666 & ~umask


def test_failed_write_leaves_no_temporary(tmp_path):
    with pytest.raises(RuntimeError), atomic_open(tmp_path / "a.txt") as fh:
        fh.write("half")
        raise RuntimeError("killed")
    assert list(tmp_path.iterdir()) == []


def test_sigterm_removes_the_temporary(tmp_path):
    script = textwrap.dedent(f"""\
        import os, signal, time
        from hybridkit.files import atomic_open, sigterm_as_exit
        with sigterm_as_exit(), atomic_open({str(tmp_path / 'out.txt')!r}) as fh:
            fh.write("half")
            fh.flush()
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(30)
        """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 143, done.stderr
    assert list(tmp_path.iterdir()) == []


def test_console_script_prints_no_traceback(tmp_path):
    """The installed command, from a clean process: one line, exit 2."""
    (tmp_path / "boom_cs.py").write_text("raise ZeroDivisionError('on import')\n")
    path = spec(tmp_path, "user.yaml", "class: boom_cs:Mine\n")
    done = subprocess.run([sys.executable, "-m", "hybridkit.cli", "run", str(GAIT),
                           "--controller", str(path), "-o", str(GAIT)], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert done.stderr.startswith(f"{path}: class: cannot import module 'boom_cs' "
                                  "(ZeroDivisionError: on import)")


# -- property: the loaders raise a hybridkit error or succeed, nothing else -----------------
VALUES = st.recursive(
    st.none() | st.booleans() | st.integers() | st.integers(10 ** 300, 10 ** 320)
    | st.floats() | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner,
                                                                max_size=3),
    max_leaves=6)
PROPERTY = settings(max_examples=int(os.environ.get("HYBRIDKIT_EXAMPLES", 100)), deadline=None,
                    derandomize=not os.environ.get("HYBRIDKIT_EXAMPLES"),
                    suppress_health_check=[HealthCheck.function_scoped_fixture,
                                           HealthCheck.too_slow])


def key_paths(doc, prefix=()):
    if isinstance(doc, dict):
        items = doc.items()
    elif isinstance(doc, list):
        items = enumerate(doc)
    else:
        return
    for key, value in items:
        yield prefix + (key,)
        yield from key_paths(value, prefix + (key,))


@st.composite
def mutated(draw, doc):
    """``doc`` with one to three keys or elements replaced by any JSON value, or removed."""
    doc = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        paths = list(key_paths(doc))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        if draw(st.booleans()):
            parent[path[-1]] = draw(VALUES)
        else:
            del parent[path[-1]]
    return doc


def loads_cleanly(load, path) -> None:
    try:
        load(path)
    except HybridkitError:
        pass


GAIT_DOC = dict(GAIT_DATA, graph=str(GRAPH))
RUN_DOC = {"format": "hybridkit.run/1", "gait": str(GAIT),
           "controller": {"class": "DLQR", "params": {}}, "perturb": 0.0,
           "steps": [{"k": 0, "x": GAIT_DATA["x"], "u": GAIT_DATA["u"], "error": 0.0,
                      "status": "ok"},
                     {"k": 1, "x": GAIT_DATA["x"], "u": None, "error": 0.0, "status": "ok"}],
           "settled_at": 0, "status": "settled"}
GRAPH_DOC = dict(yaml.safe_load(GRAPH.read_text()), robot=str(URDF))
SPEC_DOC = {"format": "hybridkit.controller/1", "class": "PolePlacement",
            "params": {"radius": 0.2, "eigenvectors": "auto", "starts": 6, "state_weight": 0.0}}


@PROPERTY
@given(doc=mutated(GAIT_DOC))
def test_property_gait_files(tmp_path, doc):
    (tmp_path / "g.json").write_text(json.dumps(doc))
    loads_cleanly(load_gait, tmp_path / "g.json")


@PROPERTY
@given(doc=mutated(RUN_DOC))
def test_property_run_files(tmp_path, doc):
    (tmp_path / "r.json").write_text(json.dumps(doc))
    loads_cleanly(load_source, tmp_path / "r.json")


@PROPERTY
@given(doc=mutated(GRAPH_DOC))
def test_property_mode_graphs(tmp_path, doc):
    (tmp_path / "g.yaml").write_text(json.dumps(doc))             # JSON is YAML
    loads_cleanly(load_graph, tmp_path / "g.yaml")


@PROPERTY
@given(doc=mutated(SPEC_DOC) | st.fixed_dictionaries(
    {"class": st.sampled_from(["PolePlacement", "DLQR", "LinearOGY", "NonlinearOGY",
                               "DelayedFeedback"]),
     "params": st.dictionaries(st.sampled_from(["radius", "poles", "Q", "R", "C", "K", "index",
                                                "candidates", "seed", "starts", "select",
                                                "eigenvectors", "state_weight"]), VALUES,
                               max_size=3)}))
def test_property_controller_specs(tmp_path, doc):
    (tmp_path / "c.yaml").write_text(json.dumps(doc))
    loads_cleanly(lambda p: load_controller(p, n_state=8, n_controls=6), tmp_path / "c.yaml")


@PROPERTY
@given(text=st.text(max_size=200) | st.binary(max_size=200).map(lambda b: b.decode("latin-1")))
def test_property_raw_bytes(tmp_path, text):
    """Any text at all as a gait, run file, graph or spec."""
    (tmp_path / "f").write_text(text, encoding="utf-8", errors="surrogateescape")
    for load in (load_gait, load_source, load_graph, load_controller,
                 lambda p: read_json_object(p, "file")):
        loads_cleanly(load, tmp_path / "f")


def test_robust_redesign_needs_robust_and_a_state_feedback_gain(capsys):
    """--robust-redesign without --robust, or with a controller that has no gain K to
    redesign (the open-loop spec), is refused naming the flag or the spec's class."""
    refused(capsys, "gait", "solve", GRAPH, "--robust-redesign", start=str(GRAPH),
            contains="--robust-redesign: it redesigns the gain of --robust's branches")
    open_loop = ROOT / "controllers" / "open_loop.yaml"
    refused(capsys, "gait", "solve", GRAPH, "--robust", "0.05", "--robust-redesign",
            "--robust-controller", open_loop, start=str(open_loop),
            contains="class: --robust-redesign redesigns a state-feedback gain K")


@pytest.mark.parametrize("option", [["--robust-contraction", "2"], ["--robust-steps", "2"],
                                    ["--robust-within-effort"], ["--robust-rounds", "0"],
                                    ["--robust-controller", "controllers/dlqr.yaml"]],
                         ids=lambda o: o[0])
def test_robust_options_without_robust_are_refused(capsys, option):
    """An option of --robust's check and branches given without --robust would be ignored:
    it is refused, naming the option, before anything is solved."""
    refused(capsys, "gait", "solve", GRAPH, *option, start=str(GRAPH),
            contains=f"{option[0]}: it sets --robust's closed-loop check and branches")


def test_robust_from_warm_start_needs_robust_and_a_warm_start(capsys):
    """--robust-from-warm-start hands a warm start to --robust's rounds: without either it
    is refused, naming the flag."""
    refused(capsys, "gait", "solve", GRAPH, "--robust-from-warm-start", start=str(GRAPH),
            contains="--robust-from-warm-start: it hands the warm start to --robust's rounds")
    refused(capsys, "gait", "solve", GRAPH, "--robust", "0.05", "--robust-from-warm-start",
            start=str(GRAPH), contains="expected --robust P and --warm-start with it")


@pytest.mark.parametrize("value,message", [
    ("knee_1_motor=300", "expected PHASE:MOTOR=NM, got 'knee_1_motor=300'"),
    ("swim:knee_1_motor=300", "unknown control phase 'swim'; expected one of stance, flight"),
    ("section:hip_motor=300", "unknown control phase 'section'; expected one of stance, flight"),
    ("flight:ankle=300", "flight:ankle: unknown motor 'ankle'; expected one of hip_motor, "
                         "knee_1_motor"),
    ("flight:knee_1_motor=900", "flight:knee_1_motor: expected a positive torque of at most "
                                "the URDF effort 500, got 900.0"),
], ids=["no phase", "phase", "not a control phase", "motor", "above the URDF"])
def test_max_torque_of_names_phase_and_motor(capsys, value, message):
    """--max-torque-of PHASE:MOTOR=NM with an unknown phase or motor, or a bound above the
    motor's URDF effort, is refused before anything is solved, naming the option and what
    was expected."""
    refused(capsys, "gait", "solve", GRAPH, "--max-torque-of", value, start=str(GRAPH),
            contains=f"--max-torque-of: {message}")


@pytest.mark.parametrize("value", ["flight:knee_1_motor=0", "flight:knee_1_motor=-5",
                                   "flight:knee_1_motor=nan", "flight:knee_1_motor=inf"])
def test_max_torque_of_needs_a_positive_number(capsys, tmp_path, monkeypatch, value):
    monkeypatch.chdir(tmp_path)
    err = refused(capsys, "gait", "solve", GRAPH, "--max-torque-of", value,
                  start="hybridkit gait")
    assert "argument --max-torque-of: expected PHASE:MOTOR=NM with a positive number of N m" in err
    assert list(tmp_path.iterdir()) == []


def test_max_torque_of_twice_is_refused(capsys):
    refused(capsys, "gait", "solve", GRAPH, "--max-torque-of", "flight:hip_motor=300",
            "--max-torque-of", "flight:hip_motor=250", start=str(GRAPH),
            contains="--max-torque-of: flight:hip_motor given twice")


@pytest.mark.parametrize("option", [["--clearance", "0.05"], ["--max-torque", "200"],
                                    ["--max-torque-of", "flight:knee_1_motor=300"],
                                    ["--touchdown-impulse", "20"], ["--min-duration", "stance=0.05"],
                                    ["--max-duration", "flight=0.15"], ["--urdf-velocity"]],
                         ids=lambda o: o[0])
def test_period_refuses_the_constraints_newton_does_not_hold(capsys, option):
    """--period 2 is Newton's method on the two-step map: an NLP constraint given with it would
    be recorded in the provenance and not met; it is refused, naming the option."""
    refused(capsys, "gait", "solve", GRAPH, "--period", "2", *option, start=str(GRAPH),
            contains=f"{option[0]}: --period 2: the gait is solved by Newton's method on the map, "
                     "which holds the periodicity and the speed only")


# -- a warm start of another robot or size (issue 28 item 3) ---------------------------------
@pytest.mark.parametrize("graph, warm, named", [
    ("running.yaml", "hopper_2ms.json", "robot 'hopper'"),          # another robot
    ("hopper.yaml", "running_level.json", "robot 'kneed_biped'"),
    ("kneed_walker.yaml", "compass_gait.json", "robot 'compass_gait'")])
def test_a_warm_start_of_another_robot_is_refused(tmp_path, capsys, monkeypatch, graph, warm,
                                                  named):
    """It was exit 1, 'unexpected error: ValueError: cannot reshape array of size 2 into
    shape (1,3)'; now the warm start's file is named, with its robot and the expected one,
    before any work and with nothing written."""
    import hybridkit.gait.solve as solve
    monkeypatch.setattr(solve, "solve_gait", no_work)
    out = tmp_path / "out.json"
    err = refused(capsys, "gait", "solve", ROOT / "gaits" / graph, "--warm-start",
                  ROOT / "gaits" / warm, "-o", out, start=ROOT / "gaits" / warm,
                  contains=named)
    assert "graph: the warm start is a gait of" in err and not out.exists()


def test_a_warm_start_with_another_state_size_is_refused(tmp_path, capsys):
    data = copy.deepcopy(GAIT_DATA)
    data["graph"] = str(ROOT / "gaits" / "running.yaml")
    data["x"] = data["x"][:6] + [0.0] * 4              # a 10-state section
    warm = tmp_path / "warm.json"
    warm.write_text(json.dumps(data))
    refused(capsys, "gait", "solve", ROOT / "gaits" / "running.yaml", "--warm-start", warm,
            start=warm, contains="x: expected")
