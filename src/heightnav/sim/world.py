"""The World: a scenario compiled once, for every consumer.

:func:`build_world` loads and validates a scenario once and builds from it everything
that is not plain settings: the map's obstacles and regions, the recorded people's table,
the kernels' :class:`~heightnav.sim.state.Params`, the robot's limits and the padded
sizes. The env, the planners, the networks, the deploy observer and the Gymnasium spaces
all take the :class:`World` (``env.world``); none of them reads or validates the
scenario again.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from ..config import (
    ScenarioConfig,
    human_capacity,
    load_scenario,
    max_obstacle_circles,
    max_obstacles,
    max_world_obstacles,
)
from ..crowds.table import ReplayTable, scenario_replay
from ..maps.layout import MapLayout, scenario_layout
from .state import Params, make_params


class RobotLimits(NamedTuple):
    """The robot's body and command limits (from ``robot.*``), as every consumer reads them."""

    radius: float
    max_speed: float
    max_rotation: float
    delta_speed: float
    delta_rotation: float
    goal_radius: float
    reverse: bool = True
    """False: v stays in [0, max_speed] (``robot.reverse``)."""


@dataclass(frozen=True, eq=False)
class World:
    """A validated scenario and what is built from it; make one with :func:`build_world`."""

    cfg: ScenarioConfig
    """The validated settings (the world's own copy: editing it changes nothing built)."""
    layout: MapLayout
    """The map's obstacles and regions (empty arrays for the random arena)."""
    replay: ReplayTable
    """The recorded people (an empty table without ``humans.replay``)."""
    robot: RobotLimits
    params: Params
    """The kernels' settings."""
    human_capacity: int
    """Human slots of the simulator (the most humans an episode can hold)."""
    max_humans: int
    """Padded size of the observed human set."""
    max_obstacles: int
    """Rectangles the robot's map of an episode can hold: the map's plus the random ones."""
    max_world_obstacles: int
    """Rectangles the true world can hold: those plus the unmapped ones (``drift``)."""
    max_obstacle_circles: int
    """Padded size of the obstacle-circle observation."""

    @property
    def arena_half(self) -> float:
        """Half side of the square arena (m): walls at +- this."""
        return self.params.half


def build_world(scenario: str | Path | ScenarioConfig | World = "train",
                overrides: dict[str, Any] | list[str] | None = None) -> World:
    """The :class:`World` of a scenario name, YAML path or config (validated here, once);
    a :class:`World` without overrides is returned as it is."""
    if isinstance(scenario, World):
        if not overrides:
            return scenario
        scenario = scenario.cfg
    return compile_world(load_scenario(scenario, overrides))


def compile_world(cfg: ScenarioConfig) -> World:
    """The :class:`World` of a config :func:`~heightnav.config.load_scenario` returned
    (no validation here: :func:`build_world` is the entry for everything else)."""
    layout = scenario_layout(cfg)
    replay = scenario_replay(cfg)
    r = cfg.robot
    robot = RobotLimits(r.radius, r.max_speed, r.max_rotation, r.delta_speed,
                        r.delta_rotation, cfg.goal_radius, r.reverse)
    capacity = human_capacity(cfg, replay)
    return World(cfg=cfg, layout=layout, replay=replay, robot=robot,
                 params=make_params(cfg, robot), human_capacity=capacity,
                 max_humans=cfg.sensors.max_humans or capacity,
                 max_obstacles=max_obstacles(cfg, layout),
                 max_world_obstacles=max_world_obstacles(cfg, layout),
                 max_obstacle_circles=max_obstacle_circles(cfg, layout))
