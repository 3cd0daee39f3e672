"""Playback of runs and gaits: meshcat scenes, live viewing on 127.0.0.1, standalone HTML.

meshcat is imported only when a scene is built or shown.
"""

from .meshcat_player import LoopbackServer as LoopbackServer
from .meshcat_player import MeshcatPlayer as MeshcatPlayer
from .meshcat_player import html_document as html_document
from .meshcat_player import write_html as write_html
from .playback import Frames as Frames
from .playback import Playback as Playback
from .playback import load_playback as load_playback
from .scene import Scene as Scene
from .scene import build_scene as build_scene
