"""Playback of runs and gaits: meshcat scenes, live viewing on 127.0.0.1, standalone HTML.

Names load on first use (PEP 562): meshcat and SciPy are imported only when a scene is built,
a run is replayed or a viewer is shown, not by the command line's parser.
"""

from importlib import import_module

_EXPORTS = {
    ".meshcat_player": ("LoopbackServer", "MeshcatPlayer", "html_document", "write_html"),
    ".playback": ("Frames", "Playback", "load_playback"),
    ".scene": ("Scene", "build_scene"),
}
__all__ = [name for names in _EXPORTS.values() for name in names]
_MODULE = {name: module for module, names in _EXPORTS.items() for name in names}


def __getattr__(name: str):
    if name not in _MODULE:
        raise AttributeError(f"module 'hybridkit.viz' has no attribute '{name}'")
    return getattr(import_module(_MODULE[name], __name__), name)
