"""``hybridkit reproduce``: every experiment of the paper, cached, with a side-by-side report.

:func:`reproduce` runs the steps of :mod:`.experiments` through the content-hashed cache of
:mod:`.cache` and writes the report of :mod:`.report`; :mod:`.paper` holds the paper's numbers.
It loads on first use (PEP 562): the command line's parser imports only :mod:`.cli`.
"""

__all__ = ["reproduce"]


def __getattr__(name: str):
    if name != "reproduce":
        raise AttributeError(f"module 'hybridkit.reproduce' has no attribute '{name}'")
    from .pipeline import reproduce
    return reproduce
