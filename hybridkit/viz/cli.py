"""``hybridkit play FILE`` and the ``--html`` export of ``hybridkit run`` (DESIGN.md section 4)."""

from __future__ import annotations

import argparse
import contextlib
import sys
from pathlib import Path

from ..argtypes import float_in, int_in
from ..errors import SpecError
from ..files import check_outputs, dumps_strict
from ..lazy import lazy_exports
from .defaults import DEFAULT_FPS, DEFAULT_GAIT_STEPS

__all__ = ["add_play_parser", "write_run_html"]

# write_run_html lives in the library (hybridkit.viz.meshcat_player); kept importable from here
__getattr__ = lazy_exports(__name__, {"hybridkit.viz.meshcat_player": ("write_run_html",)})[1]

MAX_FPS = 1000.0
MAX_FRAMES = 100_000
"""Most frames of one animation (about 2 minutes of simulated running at the default fps)."""
MAX_STEPS = 1000
RATES = (0.01, 100.0)


def add_play_parser(sub) -> None:
    """Register the ``play`` subcommand on the top-level subparsers ``sub``."""
    p = sub.add_parser("play", help="play a run or gait file in meshcat (127.0.0.1 only), "
                       "or export a standalone HTML animation")
    p.add_argument("file", help="run file (hybridkit run -o) or gait file (JSON)")
    p.add_argument("--rate", type=float_in(*RATES), default=1.0,
                   help="playback speed, 1 = real time (default 1; 0.25 = four times slower)")
    p.add_argument("--html", metavar="OUT.html", help="write a self-contained HTML animation "
                   "(no server; opens from disk) instead of live playback")
    p.add_argument("--steps", type=int_in(1, MAX_STEPS), help=f"gait files: periods to play "
                   f"(default {DEFAULT_GAIT_STEPS}, at most {MAX_STEPS})")
    p.add_argument("--fps", type=float_in(0.0, MAX_FPS, low_open=True), default=DEFAULT_FPS,
                   help=f"frames per second of simulated time (default {DEFAULT_FPS:g}, at most "
                   f"{MAX_FPS:g}; at most {MAX_FRAMES} frames in all)")
    p.add_argument("--no-wait", action="store_true",
                   help="live: start playing without waiting for a browser to connect")
    p.add_argument("--loop", action="store_true", help="live: repeat until Ctrl-C")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_play)


def _progress(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _play(args: argparse.Namespace) -> int:
    from ..gait.file import gait_inputs
    from ..simulation.trajectory import load_source, replay_warnings_to
    from .meshcat_player import write_scene_html
    from .playback import load_playback
    from .scene import build_scene

    path = Path(args.file)
    src = load_source(path)
    check_outputs(gait_inputs(src.gait) | {src.path: "the run file" if src.is_run else
                                           "the gait file"},
                  files=[("--html", args.html)] if args.html else [])
    with replay_warnings_to(_progress):               # a run that does not replay: one line
        playback = load_playback(path, steps=args.steps)
    if not playback.segments:
        print(f"{path}: nothing to play: {playback.message or 'no samples'}", file=sys.stderr)
        return 1
    if playback.duration * args.fps > MAX_FRAMES:
        raise SpecError(path, "", f"--fps {args.fps:g}: {playback.duration:.3g} s would take "
                        f"{playback.duration * args.fps:.3g} frames; expected at most "
                        f"{MAX_FRAMES} (lower --fps or --steps)")
    frames = playback.frames(args.fps)
    scene = build_scene(playback, frames)
    summary = {"file": str(path), "steps": playback.steps, "status": playback.status,
               "duration_s": playback.duration, "frames": len(frames.t), "fps": args.fps,
               "rate": args.rate, "deviation": playback.deviation}
    if args.html:
        summary["html"] = str(args.html)
        summary["html_bytes"] = write_scene_html(args.html, scene, args.rate)
    else:
        summary["url"] = _play_live(scene, args)
    if args.json:
        print(dumps_strict(summary))
        return 0
    ended = "" if playback.status == "ok" else f", ended by {playback.status} ({playback.message})"
    print(f"{path}: {playback.steps} steps, {playback.duration:.3f} s simulated{ended}; "
          f"{len(frames.t)} frames at {args.fps:g} fps, rate {args.rate:g}")
    if args.html:
        print(f"  animation written to {args.html} ({summary['html_bytes'] / 1e6:.2f} MB)")
    else:
        print(f"  played at {summary['url']}")
    return 0


def _play_live(scene, args) -> str:
    """Serve on 127.0.0.1, stream the scene (again and again with --loop); the viewer URL."""
    from meshcat import Visualizer

    from .meshcat_player import LoopbackServer, MeshcatPlayer

    with LoopbackServer() as server:
        with contextlib.redirect_stdout(sys.stderr):    # meshcat prints the URL on stdout
            visualizer = Visualizer(zmq_url=server.zmq_url)
        player = MeshcatPlayer(visualizer)
        player.load(scene)
        _progress(f"meshcat viewer at {server.web_url}")
        try:
            if not args.no_wait:
                _progress("waiting for a browser to open it (Ctrl-C to stop)")
                visualizer.wait()
            while True:
                player.play(scene, args.rate)
                if not args.loop:
                    break
        except KeyboardInterrupt:
            _progress("stopped")
        return server.web_url
