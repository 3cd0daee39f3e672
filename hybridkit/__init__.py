"""hybridkit: hybrid dynamics and limit-cycle control of legged robots.

A robot is a URDF with spring and motor annotations (:class:`Robot`); its gait is a YAML mode
graph (:func:`load_graph` -> :class:`HybridSystem`); :func:`simulate` runs it step by step.
"""

from .errors import HybridkitError as HybridkitError
from .errors import SimulationError as SimulationError
from .errors import SpecError as SpecError
from .errors import UrdfError as UrdfError
from .graph import HybridSystem as HybridSystem
from .results import HybridTrajectory as HybridTrajectory
from .results import Status as Status
from .robot import Robot as Robot
from .section import SectionMap as SectionMap
from .simulate import Simulator as Simulator
from .simulate import Tolerances as Tolerances
from .simulate import simulate as simulate
from .spec import load_graph as load_graph
from .terrain import Terrain as Terrain

__version__ = "0.1.0"
