"""``hybridkit reproduce``: every experiment of the paper, cached, with a side-by-side report.

:func:`reproduce` runs the steps of :mod:`.experiments` through the content-hashed cache of
:mod:`.cache` and writes the report of :mod:`.report`; :mod:`.paper` holds the paper's numbers.
"""

from .pipeline import reproduce as reproduce

__all__ = ["reproduce"]
