"""The course's three scenarios as Gymnasium environments."""
from .base import CarloScenario
from .circularroad import CircularroadScenario
from .intersection import IntersectionScenario
from .lanechange import LanechangeScenario

SCENARIOS = {cls.name: cls for cls in (IntersectionScenario, LanechangeScenario, CircularroadScenario)}
