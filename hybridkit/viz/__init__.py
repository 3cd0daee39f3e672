"""Playback of runs and gaits: meshcat scenes, live viewing on 127.0.0.1, standalone HTML.

Names load on first use (PEP 562): meshcat and SciPy are imported only when a scene is built,
a run is replayed or a viewer is shown, not by the command line's parser.
"""

from ..lazy import lazy_exports

_EXPORTS = {
    ".meshcat_player": ("LoopbackServer", "MeshcatPlayer", "html_document", "write_html"),
    ".playback": ("Frames", "Playback", "load_playback"),
    ".scene": ("Scene", "build_scene"),
}
__all__, __getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
