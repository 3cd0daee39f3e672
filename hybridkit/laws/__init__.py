"""Control laws inside the modes (issue 30): torque laws tau_law(q, v, t) that add to the
step-to-step controls, one module per kind, found by name (:mod:`.registry`)."""

from .base import ControlLaw
from .bezier import bezier
from .pd import PDLaw
from .phase import Phase
from .registry import LAW_KINDS, register_law, unregister_law
from .virtual_constraints import VirtualConstraintsLaw

__all__ = ["ControlLaw", "PDLaw", "Phase", "VirtualConstraintsLaw", "LAW_KINDS", "bezier",
           "register_law", "unregister_law"]
