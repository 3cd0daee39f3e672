"""Playback defaults that the library and the ``play`` verb share.

A module of constants, importing nothing: :mod:`hybridkit.viz.cli` reads them while the
command line's parser is built, without loading NumPy, Pinocchio or meshcat.
"""

__all__ = ["DEFAULT_FPS", "DEFAULT_GAIT_STEPS"]

DEFAULT_GAIT_STEPS = 4
"""Periods of a gait file that ``play`` (and :func:`~hybridkit.viz.load_playback`) simulate
without ``--steps``."""
DEFAULT_FPS = 200.0
"""Frames per second of simulated time (``play --fps``; the HTML animation of
``hybridkit run --html``)."""
