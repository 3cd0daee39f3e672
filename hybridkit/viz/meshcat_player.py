"""Meshcat output of a :class:`Scene`: a self-contained HTML animation, or live playback.

The HTML file inlines meshcat's JavaScript viewer (``viewer/dist/main.min.js`` of the meshcat
package) and the scene's commands (msgpack, base64), so it opens from disk with no server and
no download. Live playback starts a meshcat server bound to 127.0.0.1 only
(:mod:`hybridkit.viz.server`) and streams the frames in real time (or slowed by ``rate``).
"""

from __future__ import annotations

import base64
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..errors import HybridkitError, SpecError
from ..files import write_bytes_atomic
from .defaults import DEFAULT_FPS
from .scene import Scene, build_scene

__all__ = ["LoopbackServer", "MeshcatPlayer", "animation_command", "html_document", "write_html",
           "write_run_html", "write_scene_html"]

HTML_REPETITIONS = 1000
"""Times the exported animation loops (the viewer's Animations panel can restart it)."""


def animation_command(scene: Scene, rate: float = 1.0, *, play: bool = True,
                      repetitions: int = 1):
    """A meshcat SetAnimation of the scene's frames, lasting duration / ``rate`` seconds."""
    from meshcat.animation import Animation, AnimationClip, js_quaternion
    from meshcat.commands import SetAnimation
    from meshcat.path import Path as MeshcatPath

    fps = scene.fps * rate
    animation = Animation(default_framerate=fps)
    for p, matrices in scene.transforms.items():
        clip = animation.clips[MeshcatPath().append(p)] = AnimationClip(fps=fps)
        clip.tracks["position"] = _track("position", "vector3", [list(m[:3, 3]) for m in matrices])
        clip.tracks["quaternion"] = _track("quaternion", "quaternion",
                                           [js_quaternion(m) for m in matrices])
        scale = np.linalg.norm(matrices[:, :3, :3], axis=1)    # a stretched link (no rotation)
        if not np.allclose(scale, 1.0):
            clip.tracks["scale"] = _track("scale", "vector3", scale.tolist())
    for p, flags in scene.visible.items():
        # keys where the value changes, and at the last frame: every clip must last as long
        # as the others, or the looping mixer would restart the short ones early
        changes = [0] + [int(i) for i in np.flatnonzero(flags[1:] != flags[:-1]) + 1]
        if changes[-1] != len(flags) - 1:
            changes.append(len(flags) - 1)
        clip = animation.clips.setdefault(MeshcatPath().append(p), AnimationClip(fps=fps))
        clip.tracks["visible"] = _track("visible", "boolean", [bool(flags[i]) for i in changes], changes)
    return SetAnimation(animation, play=play, repetitions=repetitions)


def _track(name: str, jstype: str, values: list, frames: list | None = None):
    from meshcat.animation import AnimationTrack
    return AnimationTrack(name, jstype, list(range(len(values))) if frames is None else frames,
                          [[float(a) for a in v] if isinstance(v, list) else v for v in values])


def _pack(command) -> bytes:
    """msgpack of a command, floats in single precision (what WebGL draws with)."""
    import umsgpack
    return umsgpack.packb(command.lower(), force_float_precision="single")


def viewer_js() -> str:
    """meshcat's bundled JavaScript viewer, read from the installed meshcat package."""
    import meshcat
    return (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text()


def html_document(scene: Scene, rate: float = 1.0, *, title: str = "hybridkit",
                  play: bool = True) -> str:
    """A standalone HTML page (meshcat viewer inlined) that plays the scene's animation."""
    commands = [*scene.commands, animation_command(scene, rate, play=play,
                                                   repetitions=HTML_REPETITIONS)]
    blobs = json.dumps([base64.b64encode(_pack(c)).decode("ascii") for c in commands])
    js = viewer_js().replace("</script", "<\\/script")
    return f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{_escape(title)}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}</style>
</head>
<body>
<div id="meshcat-pane"></div>
<script>{js}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
for (const blob of {blobs}) {{
  viewer.handle_command_bytearray(Uint8Array.from(atob(blob), c => c.charCodeAt(0)));
}}
</script>
</body>
</html>
"""


def _escape(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def write_html(path: str | Path, scene: Scene, rate: float = 1.0, *, title: str = "hybridkit",
               play: bool = True) -> int:
    """Write :func:`html_document` atomically (temporary file + rename); returns its size in bytes."""
    text = html_document(scene, rate, title=title, play=play).encode("utf-8")
    write_bytes_atomic(path, text)
    return len(text)


def write_scene_html(path: str | Path, scene: Scene, rate: float = 1.0) -> int:
    """:func:`write_html` titled with the file's name (``play --html``); its size in bytes.
    A file that cannot be written is a SpecError naming it."""
    try:
        return write_html(path, scene, rate, title=Path(path).name)
    except OSError as exc:
        raise SpecError(path, "", f"cannot write the HTML file ({exc.strerror or exc})") from None


def write_run_html(path: str | Path, playback, rate: float = 1.0) -> int:
    """Write the HTML animation of a :class:`~hybridkit.viz.playback.Playback` at
    :data:`~hybridkit.viz.defaults.DEFAULT_FPS` (``hybridkit run --html``, the reproduction's
    animations); its size in bytes."""
    return write_scene_html(path, build_scene(playback, playback.frames(DEFAULT_FPS)), rate)


class LoopbackServer:
    """A meshcat server (ZeroMQ + HTTP/WebSocket) in a subprocess, listening on 127.0.0.1 only;
    it stops with :meth:`close` or when this process exits.

    ``zmq_url`` is where a :class:`meshcat.Visualizer` connects, ``web_url`` what a browser
    opens. Use as a context manager, or call :meth:`close`.
    """

    def __init__(self):
        self._log = tempfile.TemporaryFile()          # noqa: SIM115 (closed by close())
        self.process = subprocess.Popen([sys.executable, "-u", "-m", "hybridkit.viz.server"],
                                        stdout=subprocess.PIPE, stderr=self._log,
                                        start_new_session=True)
        urls = {}
        while len(urls) < 2:
            line = self.process.stdout.readline().decode()
            if not line:
                self.close()
                self._log.seek(0)
                err = self._log.read().decode().strip().splitlines()
                raise HybridkitError("the meshcat server did not start"
                                     + (f": {err[-1]}" if err else ""))
            key, _, value = line.strip().partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]

    @property
    def pid(self) -> int:
        return self.process.pid

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.process.stdout.close()
        self._log.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class MeshcatPlayer:
    """Live playback of a :class:`Scene` in a meshcat viewer (``visualizer`` a
    :class:`meshcat.Visualizer` connected to a server)."""

    def __init__(self, visualizer):
        self.window = visualizer.window

    def load(self, scene: Scene) -> None:
        """Send the scene's geometry and its first frame."""
        for command in scene.commands:
            self.window.send(command)

    def play(self, scene: Scene, rate: float = 1.0, *, tick: float = 1 / 60) -> int:
        """Stream the frames in wall-clock time scaled by ``rate``; returns frames sent.

        Afterwards the animation is loaded, paused, in the viewer's Animations panel, so it
        can be replayed and scrubbed in the browser.
        """
        from meshcat.commands import SetProperty, SetTransform
        from meshcat.path import Path as MeshcatPath

        paths = {p: MeshcatPath().append(p) for p in (*scene.transforms, *scene.visible)}
        shown = {p: None for p in scene.visible}
        start, sent, last = time.monotonic(), 0, -1
        while last < scene.n_frames - 1:
            i = min(int((time.monotonic() - start) * rate * scene.fps), scene.n_frames - 1)
            if i > last:
                for p, matrices in scene.transforms.items():
                    self.window.send(SetTransform(matrices[i], paths[p]))
                for p, flags in scene.visible.items():
                    if shown[p] != bool(flags[i]):
                        shown[p] = bool(flags[i])
                        self.window.send(SetProperty("visible", shown[p], paths[p]))
                sent, last = sent + 1, i
            time.sleep(tick)
        self.window.send(animation_command(scene, rate, play=False))
        return sent
