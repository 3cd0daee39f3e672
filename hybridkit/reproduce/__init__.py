"""``hybridkit reproduce``: every experiment of the paper, cached, with a side-by-side report.

:func:`reproduce` runs the steps of :mod:`.experiments` through the content-hashed cache of
:mod:`.cache` and writes the report of :mod:`.report`; :mod:`.paper` holds the paper's numbers.
It loads on first use: the command line's parser imports only :mod:`.cli`.
"""

from ..lazy import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {".pipeline": ("reproduce",)})
