"""Playback (hybridkit.viz): re-simulated frames, the meshcat scene, the standalone HTML file
(rendered in headless Chromium), the loopback-only live server, ``hybridkit play``."""

import asyncio
import base64
import json
import os
import shutil
import socket
import subprocess
import threading
import urllib.request
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from hybridkit import load_graph
from hybridkit.cli import main
from hybridkit.gait.file import Gait, load_gait
from hybridkit.map.poincare import PoincareMap
from hybridkit.model.terrain import to_plane
from hybridkit.simulation.trajectory import ReplayWarning, trajectory_of
from hybridkit.viz import (
    LoopbackServer,
    MeshcatPlayer,
    build_scene,
    load_playback,
    write_html,
)
from hybridkit.viz.meshcat_player import animation_command, html_document, viewer_js
from hybridkit.viz.playback import from_trajectory
from hybridkit.viz.scene import COLORS, ROOT

REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "tests" / "data"
GAIT = REPO / "gaits" / "running_level.json"
SLOPE_GAIT = REPO / "gaits" / "running_slope5.json"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_FLAGS = ["--headless=new", "--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader",
                  "--ignore-gpu-blocklist", "--disable-dev-shm-usage", "--hide-scrollbars",
                  "--window-size=800,600"]


@pytest.fixture(scope="module")
def gait():
    return load_gait(GAIT)


@pytest.fixture(scope="module")
def playback():
    return load_playback(GAIT, steps=2)


@pytest.fixture(scope="module")
def frames(playback):
    return playback.frames(200)


@pytest.fixture(scope="module")
def scene(playback, frames):
    return build_scene(playback, frames)


# -- trajectories ---------------------------------------------------------------------------
def test_gait_playback_lands_one_step_length_apart(gait, playback):
    """Two periods of the level gait: take-off/touchdown alternate, each touchdown is on the
    terrain, and the touchdowns are one and two step vectors of P(x*, u*) from the start."""
    assert playback.status == "ok" and playback.steps == 2
    events = playback.events()
    assert [e.kind for e in events] == ["take-off", "touchdown"] * 2
    step = PoincareMap(gait.system)(gait.x, gait.u).step_vector
    touchdowns = [to_plane(e.p_WF) for e in events if e.kind == "touchdown"]
    np.testing.assert_allclose(touchdowns[0], step, atol=1e-9)
    np.testing.assert_allclose(touchdowns[1], 2 * step, atol=1e-8)
    take_off = events[0]
    assert take_off.time == pytest.approx(playback.segments[0].t[-1])
    assert np.linalg.norm(take_off.p_WF) < 1e-9            # the stance foot left from the origin


def test_frames_are_uniform_and_keep_the_stance_foot_pinned(playback, frames):
    """Frames every 1/fps s; modes switch at the events; interpolating q between the
    integrator's samples keeps the pinned stance foot within 1 mm of the ground."""
    np.testing.assert_allclose(np.diff(frames.t), 1 / 200, rtol=1e-9)
    assert frames.t[-1] <= playback.duration + 1e-12 < frames.t[-1] + 1 / 200
    t_off = playback.events()[0].time
    stance = np.array(frames.mode) == "stance"
    assert np.array_equal(stance[frames.t < t_off], np.ones(np.sum(frames.t < t_off), bool))
    model = playback.system.robot.model
    data = model.createData()
    foot = playback.system.robot.frame_id("foot_1")
    first = frames.t < t_off
    heights = []
    for q in frames.q[first]:
        pin.framesForwardKinematics(model, data, q)
        heights.append(data.oMf[foot].translation.copy())
    assert np.max(np.abs(heights)) < 1e-3
    np.testing.assert_array_equal(frames.q[0], playback.segments[0].q[0])


def test_run_file_is_resimulated(tmp_path, gait):
    """A run file written by hand (open loop, u = u*) re-simulates to its own section states;
    a tampered state shows up as the deviation, and play warns about it."""
    pmap = PoincareMap(gait.system)
    xs = [gait.x * 1.002]
    for _ in range(2):
        xs.append(pmap(xs[-1], gait.u).x_next)
    steps = [{"k": k, "x": list(x), "u": list(gait.u) if k < 2 else None, "error": 0.0,
              "status": "ok"} for k, x in enumerate(xs)]
    run = {"format": "hybridkit.run/1", "gait": str(GAIT), "steps": steps, "status": "not_settled"}
    path = tmp_path / "run.json"
    path.write_text(json.dumps(run))
    replay = load_playback(path)
    assert replay.steps == 2 and replay.status == "ok"
    assert replay.deviation < 1e-9
    steps[2]["x"][0] += 1e-3
    path.write_text(json.dumps(run))
    with pytest.warns(ReplayWarning, match="differ from the file's by up to 0.001"):
        assert load_playback(path).deviation == pytest.approx(1e-3, rel=1e-6)


def test_play_warns_when_a_run_does_not_resimulate(tmp_path, gait, capsys):
    run = {"format": "hybridkit.run/1", "gait": str(GAIT), "steps": [
        {"k": 0, "x": list(gait.x), "u": list(gait.u)}, {"k": 1, "x": list(gait.x + 0.01), "u": None}]}
    path = tmp_path / "run.json"
    path.write_text(json.dumps(run))
    assert main(["play", str(path), "--html", str(tmp_path / "run.html"), "--json"]) == 0
    out, err = capsys.readouterr()
    summary = json.loads(out)
    assert summary["steps"] == 1 and summary["deviation"] == pytest.approx(0.01 * np.sqrt(8), rel=1e-6)
    assert err.startswith(f"{path}: warning: the re-simulated section states differ")


# -- the scene ------------------------------------------------------------------------------
def test_scene_colours_the_stance_leg_and_follows_the_robot(playback, frames, scene):
    stance = np.array(frames.mode) == "stance"
    for link in ("hip-knee_1", "knee_1-foot_1"):            # leg 1 is the stance leg (relabelled)
        np.testing.assert_array_equal(scene.visible[f"{ROOT}/robot/{link}/stance"], stance)
        np.testing.assert_array_equal(scene.visible[f"{ROOT}/robot/{link}/swing"], ~stance)
    assert not any("knee_2" in p for p in scene.visible)
    paths = [c.path.lower() for c in scene.commands if type(c).__name__ == "SetObject"]
    robot = playback.system.robot
    for item in (*robot.springs, *robot.motors):
        assert sum(p.endswith("/" + item.name) for p in paths) == 1
    assert sum("/events/" in p for p in paths) == len(playback.events())
    com_paths = [p for p in paths if "/com_path/" in p]
    assert len(com_paths) == len(playback.segments)
    assert {p.rsplit("_", 1)[1] for p in com_paths} == {"stance", "flight"}
    # the scene root moves so that the centre of mass stays above the view's centre
    root = scene.transforms[ROOT]
    com = np.einsum("nij,nj->ni", root, np.column_stack((frames.p_WC, np.ones(len(frames.t)))))
    np.testing.assert_allclose(com[:, 0], 0.0, atol=1e-12)
    # a link node sits at the knee, its axis y 0.5 m along the shank to the foot
    model, data = robot.model, robot.model.createData()
    shank = scene.transforms[f"{ROOT}/robot/knee_1-foot_1"]
    assert f"{ROOT}/robot/knee_1-foot_1/stance/body" not in scene.transforms   # rigid: static
    for n in (0, len(frames.t) // 2, len(frames.t) - 1):
        pin.framesForwardKinematics(model, data, frames.q[n])
        knee, foot = (data.oMf[robot.frame_id(f)].translation for f in ("knee_1", "foot_1"))
        np.testing.assert_allclose((shank[n] @ [0, 0, 0, 1])[:3], knee, atol=1e-12)
        np.testing.assert_allclose((shank[n] @ [0, 0.5, 0, 1])[:3], foot, atol=1e-12)


def test_scene_stretches_a_prismatic_leg_to_its_current_length():
    """The hopper's sleeve runs from the body to the prismatic joint: in every frame its
    cylinder is scaled to the current length 0.3 m + q_leg and its end cap is at the joint;
    the exported animation carries the scale (the rigid rod to the foot has none)."""
    system = load_graph(DATA / "hopper.yaml")
    gait = Gait(DATA / "hopper.json", system, np.array([0.05, -0.08, 0.0, 0.0]), np.zeros(4), 1, {})
    frames = (pb := from_trajectory(gait.path, trajectory_of(gait))).frames(200)
    scene = build_scene(pb, frames)
    robot = system.robot
    model, data = robot.model, robot.model.createData()
    node = f"{ROOT}/robot/body-leg"
    lengths = 0.3 + frames.q[:, robot.coordinate("leg")]
    assert np.ptp(lengths) > 0.05
    for colour in ("stance", "swing"):
        body = scene.transforms[f"{node}/{colour}/body"]
        cap = scene.transforms[f"{node}/{colour}/end_cap"]
        ones = np.ones_like(lengths)
        np.testing.assert_allclose(np.linalg.norm(body[:, :3, :3], axis=1),
                                   np.column_stack((ones, lengths, ones)), atol=1e-12)
        np.testing.assert_allclose(body[:, 1, 3], lengths / 2, atol=1e-12)   # from the body on
        for n in (0, len(frames.t) // 3, len(frames.t) - 1):
            pin.framesForwardKinematics(model, data, frames.q[n])
            joint = data.oMf[robot.frame_id("leg")].translation
            np.testing.assert_allclose((scene.transforms[node][n] @ cap[n])[:3, 3], joint,
                                       atol=1e-12)
    assert f"{ROOT}/robot/leg-foot/stance/body" not in scene.transforms
    tracks = {a["path"]: {t["name"]: t for t in a["clip"]["tracks"]}
              for a in animation_command(scene).lower()["animations"]}
    assert set(tracks[f"{node}/stance/body"]) == {".position", ".quaternion", ".scale"}
    scale = [k["value"] for k in tracks[f"{node}/stance/body"][".scale"]["keys"]]
    np.testing.assert_allclose(np.array(scale)[:, 1], lengths, atol=1e-12)
    assert ".scale" not in tracks[node]


def test_terrain_tiles_lie_on_the_slope():
    """On the 5 degree gait every tile's top face is on the terrain line Y = X tan(phi)."""
    pb = load_playback(SLOPE_GAIT, steps=1)
    scene = build_scene(pb, pb.frames(100))
    terrain = pb.system.terrain
    tiles = [c for c in scene.commands if "/terrain/" in c.path.lower()]
    assert len(tiles) == 2
    for c in tiles:
        vertices = c.object.geometry.vertices.astype(float)
        heights = vertices[:, [0, 2]] @ terrain.normal
        top = heights > -0.005
        np.testing.assert_allclose(heights[top], 0.0, atol=1e-6)
        np.testing.assert_allclose(heights[~top], -0.02, atol=1e-6)


# -- standalone HTML ------------------------------------------------------------------------
def test_html_is_self_contained(tmp_path, scene):
    out = tmp_path / "gait.html"
    size = write_html(out, scene, rate=0.5)
    text = out.read_text()
    assert size == out.stat().st_size and sorted(os.listdir(tmp_path)) == ["gait.html"]
    js = viewer_js()
    assert js[:2000].replace("</script", "<\\/script") in text
    page = text.replace(js.replace("</script", "<\\/script"), "")
    assert "src=" not in page and "<link" not in page and "http" not in page
    import umsgpack
    blobs = json.loads(page.split("for (const blob of ")[1].split(")")[0])
    commands = [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]
    animation = commands[-1]
    assert animation["type"] == "set_animation" and animation["options"]["play"] is True
    clips = {a["path"]: a["clip"] for a in animation["animations"]}
    assert set(clips) == set(scene.transforms) | set(scene.visible)
    clip = clips[f"{ROOT}/robot/knee_1-foot_1"]
    assert clip["fps"] == pytest.approx(scene.fps * 0.5)
    assert {t["name"]: len(t["keys"]) for t in clip["tracks"]} == {
        ".position": scene.n_frames, ".quaternion": scene.n_frames}
    flips = clips[f"{ROOT}/robot/knee_1-foot_1/stance"]["tracks"][0]
    assert flips["name"] == ".visible"
    assert [k["value"] for k in flips["keys"]] == [True, False, True, False, False]
    assert flips["keys"][-1]["time"] == scene.n_frames - 1              # as long as the rest


def _hue_pixels(png: Path, color: int, tolerance: float = 10.0) -> int:
    """Pixels of ``png`` with the hue of ``color`` (degrees +- tolerance), saturated and lit."""
    from matplotlib.colors import rgb_to_hsv
    from PIL import Image
    hsv = rgb_to_hsv(np.asarray(Image.open(png).convert("RGB"), dtype=float) / 255)
    target = rgb_to_hsv(np.array([(color >> 16) & 255, (color >> 8) & 255, color & 255]) / 255)[0]
    dh = np.abs(hsv[..., 0] - target)
    dh = np.minimum(dh, 1 - dh) * 360
    return int(np.sum((dh < tolerance) & (hsv[..., 1] > 0.5) & (hsv[..., 2] > 0.25)))


def _screenshot(tmp_path: Path, page: Path, budget_ms: int) -> Path:
    png = tmp_path / f"{page.stem}_{budget_ms}.png"
    subprocess.run([CHROMIUM, *CHROMIUM_FLAGS, f"--user-data-dir={tmp_path / 'profile'}",
                    f"--screenshot={png}", f"--virtual-time-budget={budget_ms}", page.as_uri()],
                   check=True, capture_output=True, timeout=180)
    return png


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (CI installs Debian's chromium)")
def test_html_renders_the_robot_in_headless_chromium(tmp_path, capsys):
    """The exported page draws the robot with no server: stance leg, swing leg and springs
    are on the screenshot; later the animation has moved on (the stance leg is gone in flight)."""
    page = tmp_path / "gait.html"
    assert main(["play", str(GAIT), "--steps", "1", "--rate", "0.01", "--html", str(page)]) == 0
    assert "animation written to" in capsys.readouterr().out
    early = _screenshot(tmp_path, page, 500)                 # 0.005 s simulated: stance
    for part in ("stance_leg", "swing_leg", "spring"):
        assert _hue_pixels(early, COLORS[part]) > 150, part
    late = _screenshot(tmp_path, page, 8000)                 # 0.08 s simulated: flight
    assert _hue_pixels(late, COLORS["stance_leg"]) < 20
    assert _hue_pixels(late, COLORS["swing_leg"]) > 300


# -- live playback --------------------------------------------------------------------------
def _listening(pid: int) -> list[str]:
    """IP addresses that process ``pid`` listens on (TCP, from /proc)."""
    inodes = {os.readlink(fd)[8:-1] for fd in Path(f"/proc/{pid}/fd").iterdir()
              if os.readlink(fd).startswith("socket:[")}
    out = []
    for table, family in (("tcp", socket.AF_INET), ("tcp6", socket.AF_INET6)):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            fields = line.split()
            if fields[3] == "0A" and fields[9] in inodes:        # state LISTEN
                raw = bytes.fromhex(fields[1].split(":")[0])
                raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
                out.append(socket.inet_ntop(family, raw))
    return out


@pytest.mark.skipif(not Path("/proc/self/net/tcp").exists(), reason="needs Linux /proc")
def test_live_server_listens_on_loopback_only_and_streams(scene):
    """meshcat's own bridge serves HTTP on all interfaces; ours only on 127.0.0.1. A browser
    (a WebSocket client here) gets the scene, the streamed frames and the animation."""
    import tornado.websocket
    import umsgpack
    from meshcat import Visualizer

    with LoopbackServer() as server:
        addresses = _listening(server.pid)
        assert len(addresses) == 2 and set(addresses) == {"127.0.0.1"}     # ZeroMQ and HTTP
        assert server.zmq_url.startswith("tcp://127.0.0.1:")
        assert server.web_url.startswith("http://127.0.0.1:")
        with urllib.request.urlopen(server.web_url, timeout=10) as page:
            assert "main.min.js" in page.read().decode()
        visualizer = Visualizer(zmq_url=server.zmq_url)
        player = MeshcatPlayer(visualizer)
        player.load(scene)
        received = []

        async def browser():
            ws = await tornado.websocket.websocket_connect(
                server.web_url.replace("http://", "ws://").replace("/static/", "/"))
            while (message := await ws.read_message()) is not None:
                received.append(umsgpack.unpackb(message)["type"])
                if received[-1] == "set_animation":
                    break
            ws.close()

        client = threading.Thread(target=lambda: asyncio.run(browser()))
        client.start()
        assert visualizer.wait() == "ok"
        sent = player.play(scene, rate=20.0)
        client.join(30)
    assert 1 <= sent <= scene.n_frames
    n_objects = sum(type(c).__name__ == "SetObject" for c in scene.commands)
    assert received.count("set_object") == n_objects
    assert received.count("set_transform") >= sent * len(scene.transforms)
    assert received[-1] == "set_animation"


def test_play_live_json(capsys):
    assert main(["play", str(GAIT), "--steps", "1", "--no-wait", "--rate", "50", "--json"]) == 0
    out, err = capsys.readouterr()
    assert out.count("\n") == 1
    summary = json.loads(out)
    assert summary["url"].startswith("http://127.0.0.1:") and summary["steps"] == 1
    assert "meshcat viewer at http://127.0.0.1:" in err


def test_run_html(tmp_path, capsys):
    out = tmp_path / "run.html"
    code = main(["run", str(GAIT), "--controller", str(REPO / "controllers" / "dlqr.yaml"),
                 "--steps", "2", "--html", str(out), "--json"])
    assert code == 0
    stdout, err = capsys.readouterr()
    assert len(json.loads(stdout)["errors"]) == 3
    assert f"animation written to {out}" in err
    assert out.read_text().startswith("<!DOCTYPE html>") and out.stat().st_size > 500_000


# -- bad input ------------------------------------------------------------------------------
def _run_file(tmp_path, gait, **change):
    data = {"format": "hybridkit.run/1", "gait": str(GAIT),
            "steps": [{"k": 0, "x": list(gait.x), "u": list(gait.u)},
                      {"k": 1, "x": list(gait.x), "u": list(gait.u)},
                      {"k": 2, "x": list(gait.x), "u": None}]}
    data.update(change)
    return data


@pytest.mark.parametrize("case, key", [
    ("not json", "not valid JSON"),
    ("format", "format: expected 'hybridkit.run/1'"),
    ("gait", "gait: gait file 'missing.json' not found"),
    ("short x", "steps[1].x: expected a list of 8 finite numbers"),
    ("u null", "steps[0].u: expected the controls of the step"),
    ("steps option", "steps: a run file plays the steps it stores"),
])
def test_bad_input_exits_2_naming_file_and_key(tmp_path, gait, capsys, case, key):
    data = _run_file(tmp_path, gait)
    argv = []
    if case == "format":
        data["format"] = "hybridkit.runs/9"
    elif case == "gait":
        data["gait"] = "missing.json"
    elif case == "short x":
        data["steps"][1]["x"] = [0.0] * 7
    elif case == "u null":
        data["steps"][0]["u"] = None
    elif case == "steps option":
        argv = ["--steps", "3"]
    path = tmp_path / "run.json"
    path.write_text("{oops" if case == "not json" else json.dumps(data))
    html = tmp_path / "run.html"
    assert main(["play", str(path), "--html", str(html), *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert err.startswith(f"{path}") and key in err
    assert not html.exists()


def test_unwritable_html_exits_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    target = blocker / "gait.html"                       # a folder that is a file
    assert main(["play", str(GAIT), "--steps", "1", "--html", str(target)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{target}: --html: cannot be written") and err.count("\n") == 1


def test_html_document_escapes_the_title(scene):
    assert "<title>a&lt;b&gt;</title>" in html_document(scene, title="a<b>")
