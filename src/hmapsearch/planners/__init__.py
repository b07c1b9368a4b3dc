"""Planners: the interface, the registry by name and the built-in planners."""

from hmapsearch.planners.base import Planner, SimState, compiled_kind
from hmapsearch.planners.beam import BeamPlanner
from hmapsearch.planners.lookahead import GreedyPlanner, PPPPlanner
from hmapsearch.planners.registry import (
    get_planner,
    import_planners,
    planner_class,
    planner_names,
)
from hmapsearch.planners.simple import (
    ExhaustiveExpandingPlanner,
    ExhaustiveRoadPlanner,
    LawnmowerPlanner,
    RandomPlanner,
)

__all__ = [
    "BeamPlanner",
    "ExhaustiveExpandingPlanner",
    "ExhaustiveRoadPlanner",
    "GreedyPlanner",
    "LawnmowerPlanner",
    "PPPPlanner",
    "Planner",
    "RandomPlanner",
    "SimState",
    "compiled_kind",
    "get_planner",
    "import_planners",
    "planner_class",
    "planner_names",
]
