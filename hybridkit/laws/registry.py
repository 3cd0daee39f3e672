"""Control-law kinds by name: the graph reader looks up a mode's ``law: {type: ...}`` here.

A new kind is a :class:`~hybridkit.laws.base.ControlLaw` subclass plus one
:func:`register_law` call (usable as a class decorator), from the library or from a user's
module imported before the graph is loaded, as for guards and resets.
"""

from __future__ import annotations

from ..events.registry import register_kind
from .base import ControlLaw
from .pd import PDLaw
from .virtual_constraints import VirtualConstraintsLaw

__all__ = ["LAW_KINDS", "register_law", "unregister_law"]

LAW_KINDS: dict[str, type[ControlLaw]] = {}
"""Control-law classes by their ``kind``."""


def register_law(cls: type[ControlLaw]) -> type[ControlLaw]:
    """Make ``cls`` the law of ``law: {type: <cls.kind>}``."""
    return register_kind(LAW_KINDS, ControlLaw, cls, "control law")


def unregister_law(kind: str) -> None:
    """Forget a registered law kind (KeyError if unknown)."""
    del LAW_KINDS[kind]


register_law(PDLaw)
register_law(VirtualConstraintsLaw)
