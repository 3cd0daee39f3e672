"""Guard and reset kinds by name: the spec reader looks up a transition's ``type`` here.

A new kind is a :class:`~hybridkit.events.base.Guard` (or ``Reset``) subclass in its own
module plus one ``register_guard`` (``register_reset``) call, from the library or from a
user's module imported before the mode graph is loaded.
"""

from __future__ import annotations

from .base import Guard, Reset
from .contact_release import ContactRelease
from .joint_limit import JointLimit
from .lock_impact import LockImpact
from .plastic_impact import PlasticImpact
from .relabel import Relabel
from .touchdown import Touchdown

__all__ = ["GUARD_KINDS", "RESET_KINDS", "register_guard", "register_kind", "register_reset",
           "unregister_guard", "unregister_reset"]

GUARD_KINDS: dict[str, type[Guard]] = {}
"""Guard classes by their ``kind``."""
RESET_KINDS: dict[str, type[Reset]] = {}
"""Reset classes by their ``kind``."""


def register_kind(table: dict, base: type, cls: type, what: str | None = None) -> type:
    """Enter ``cls``, a subclass of ``base`` with a non-empty ``kind``, in ``table`` under its
    kind (the guards', resets' and control laws' registries); ``what`` names the kind in
    the error when another class holds that kind already (default: the base's name)."""
    if not (isinstance(cls, type) and issubclass(cls, base)):
        raise TypeError(f"expected a subclass of {base.__name__}, got {cls!r}")
    if not cls.kind or not isinstance(cls.kind, str):
        raise ValueError(f"{cls.__name__}.kind: expected a non-empty name, got {cls.kind!r}")
    if table.get(cls.kind, cls) is not cls:
        raise ValueError(f"{what or base.__name__.lower()} kind '{cls.kind}' is already registered "
                         f"to {table[cls.kind].__name__}")
    table[cls.kind] = cls
    return cls


def register_guard(cls: type[Guard]) -> type[Guard]:
    """Make ``cls`` the guard of ``type: <cls.kind>`` (usable as a class decorator)."""
    return register_kind(GUARD_KINDS, Guard, cls)


def register_reset(cls: type[Reset]) -> type[Reset]:
    """Make ``cls`` the reset of ``type: <cls.kind>`` (usable as a class decorator)."""
    return register_kind(RESET_KINDS, Reset, cls)


def unregister_guard(kind: str) -> None:
    """Forget a registered guard kind (KeyError if unknown)."""
    del GUARD_KINDS[kind]


def unregister_reset(kind: str) -> None:
    """Forget a registered reset kind (KeyError if unknown)."""
    del RESET_KINDS[kind]


for _cls in (ContactRelease, JointLimit, Touchdown):
    register_guard(_cls)
for _cls in (LockImpact, PlasticImpact, Relabel):
    register_reset(_cls)
