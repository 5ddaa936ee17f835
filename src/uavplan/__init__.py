"""uavplan: 3D UAV path planning in cities (dRRT and friends)."""

from .api import PlanResult, plan
from .errors import InputError
from .world import Box, Prism, VoxelGrid, World, load_world, paper_city, random_city
from . import planners

__version__ = "0.1.0"

__all__ = ["plan", "PlanResult", "World", "Box", "Prism", "VoxelGrid", "load_world", "paper_city",
           "random_city", "InputError", "planners", "__version__"]
