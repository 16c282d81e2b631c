"""CARLO, the 2D driving simulator of CS237B HW3, as the course used it.

`import carlo` gives CARLO's public names, the three scenario environments, their batched
twins, and registers the course's Gymnasium ids. No TensorFlow is imported here.
"""
import gymnasium as _gym

from .agents import Car, CircleBuilding, Painting, Pedestrian, RectangleBuilding, RingBuilding
from .entities import CircleEntity, Entity, RectangleEntity, RingEntity, bicycle_step
from .geometry import Circle, Line, Point, Rectangle, Ring
from .scenarios import (SCENARIOS, CarloScenario, CircularroadScenario, IntersectionScenario,
                        LanechangeScenario)
from .vector import (CarloVectorEnv, CircularroadVectorEnv, IntersectionVectorEnv,
                     LanechangeVectorEnv)
from .world import World

ENV_IDS = {
    "intersection": "intersectionScenario-v0",
    "lanechange": "lanechangeScenario-v0",
    "circularroad": "circularroadScenario-v0",
}


def _register():
    """Register the course's ids once (importing twice does not warn)."""
    for name, env_id in ENV_IDS.items():
        if env_id in _gym.registry:
            continue
        cls = SCENARIOS[name]
        vector_cls = {"intersection": "IntersectionVectorEnv", "lanechange": "LanechangeVectorEnv",
                      "circularroad": "CircularroadVectorEnv"}[name]
        _gym.register(id=env_id, entry_point=f"carlo.scenarios:{cls.__name__}",
                      vector_entry_point=f"carlo.vector:{vector_cls}")


_register()

__all__ = [
    "Point", "Line", "Rectangle", "Circle", "Ring", "Entity", "RectangleEntity", "CircleEntity",
    "RingEntity", "Car", "Pedestrian", "RectangleBuilding", "CircleBuilding", "RingBuilding",
    "Painting", "World", "bicycle_step", "CarloScenario", "IntersectionScenario",
    "LanechangeScenario", "CircularroadScenario", "SCENARIOS", "CarloVectorEnv",
    "IntersectionVectorEnv", "LanechangeVectorEnv", "CircularroadVectorEnv", "ENV_IDS",
]
