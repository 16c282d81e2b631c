"""A CARLO world: entities, a clock, and collision queries."""
from __future__ import annotations

from .entities import Entity


class World:
    def __init__(self, dt: float, width: float, height: float, ppm: float = 8):
        self.dt = dt
        self.width, self.height, self.ppm = width, height, ppm
        self.t = 0.0
        self.static_agents: list[Entity] = []
        self.dynamic_agents: list[Entity] = []
        self.visualizer = None

    def add(self, entity: Entity):
        (self.dynamic_agents if entity.movable else self.static_agents).append(entity)

    @property
    def agents(self) -> list[Entity]:
        return self.static_agents + self.dynamic_agents

    def tick(self):
        for agent in self.dynamic_agents:
            agent.tick(self.dt)
        self.t += self.dt

    def collision_exists(self, agent: Entity | None = None) -> bool:
        """Whether `agent` (or, if None, any collidable dynamic entity) overlaps another."""
        if agent is not None:
            return agent.collidable and any(
                other is not agent and other.collidable and agent.collidesWith(other)
                for other in self.agents)
        for i, first in enumerate(self.dynamic_agents):
            if not first.collidable:
                continue
            for other in self.dynamic_agents[i + 1:] + self.static_agents:
                if other.collidable and first.collidesWith(other):
                    return True
        return False

    def render(self, text: str | None = None):
        """Draw the world in a matplotlib window (created on first call)."""
        from .rendering import WorldRenderer

        if self.visualizer is None:
            self.visualizer = WorldRenderer(self, mode="human")
        if text is not None:
            self.visualizer.write(text)
        self.visualizer.draw()

    def close(self):
        if self.visualizer is not None:
            self.visualizer.close()
            self.visualizer = None
