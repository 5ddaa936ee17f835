"""Fleets: many drones deconflicted in space and time (SPEC section 11).

Sits above the flight layer (it reads trajectories) and below experiments, export, viz and
the CLI.  ``deconflict(world, missions, separation)`` is the front door; ``check_conflicts``
the independent exact audit of separation, ``check_obstacles`` of the buildings; ``generate_fleet`` a seeded delivery-like fleet.
"""

from .conflicts import Conflict, ObstacleEntry, check_conflicts, check_obstacles
from .deconflict import DEFAULTS, DeconflictResult, deconflict, default_layers
from .generate import generate_fleet
from .io import (FLEET_FORMAT, PLANS_FORMAT, Fleet, Mission, Plan, PlansFile, Separation, fleet_from_dict,
                 load_fleet, load_plans, plans_from_dict)

__all__ = ["deconflict", "DeconflictResult", "DEFAULTS", "default_layers", "check_conflicts", "Conflict", "check_obstacles", "ObstacleEntry",
           "generate_fleet", "Fleet", "Mission", "Plan", "PlansFile", "Separation", "load_fleet", "load_plans",
           "fleet_from_dict", "plans_from_dict", "FLEET_FORMAT", "PLANS_FORMAT"]
