"""Planners: the interface, the registry by name and the built-in planners."""

from hmapsearch.planners.base import Planner, SimState, get_planner, planner_names
from hmapsearch.planners.lookahead import GreedyPlanner, PPPPlanner
from hmapsearch.planners.simple import (
    ExhaustiveExpandingPlanner,
    ExhaustiveRoadPlanner,
    LawnmowerPlanner,
    RandomPlanner,
)

__all__ = [
    "ExhaustiveExpandingPlanner",
    "ExhaustiveRoadPlanner",
    "GreedyPlanner",
    "LawnmowerPlanner",
    "PPPPlanner",
    "Planner",
    "RandomPlanner",
    "SimState",
    "get_planner",
    "planner_names",
]
