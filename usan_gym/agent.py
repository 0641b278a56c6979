"""What every agent is to the rest of the project: the :class:`Agent` protocol and the robot's sensor geometry.

An agent maps observations to actions with Stable-Baselines3's ``predict`` signature, so an SB3 model,
the USAN agent and the planner baselines are interchangeable in the runner, the evaluation and the
bench. The episode hooks are part of the protocol (not probed with ``hasattr``): :class:`BaseAgent`
gives each a no-op default, so an agent only writes the hooks it uses.

:class:`SensorSpec` is what a robot's configuration tells its software about its sensors (laser field
of view and range, camera field of view, control period): agents get it at construction, like the
:class:`~usan_gym.types.RobotLimits`, instead of hard-coding those numbers.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from usan_gym.scenario import Scenario


@runtime_checkable
class Agent(Protocol):
    """An observation -> action policy with episode hooks."""

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """One control decision: the normalized action (2,) in [-1, 1] and the recurrent state (SB3's signature)."""
        ...

    def reset(self) -> None:
        """Forget the last episode (called before each episode)."""
        ...

    def seed(self, seed: int) -> None:
        """Seed the agent's own randomness for the coming episode."""
        ...

    def observe_info(self, info: Mapping[str, Any]) -> None:
        """The env's ``info`` of the current step: only oracle ablations may use it."""
        ...

    def step_trace(self) -> dict[str, Any]:
        """The last decision as JSON-ready data (objectives, perceived contexts, ...); {} when none."""
        ...


class BaseAgent:
    """No-op defaults of the :class:`Agent` hooks; subclasses implement ``predict`` and what they need."""

    def predict(self, observation: Mapping[str, np.ndarray], state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """One control decision (subclasses implement it)."""
        raise NotImplementedError

    def reset(self) -> None:
        """Nothing to forget."""

    def seed(self, seed: int) -> None:
        """No randomness of its own."""

    def observe_info(self, info: Mapping[str, Any]) -> None:
        """Ignores the env's ``info`` (only oracle ablations read it)."""

    def step_trace(self) -> dict[str, Any]:
        """No decision trace."""
        return {}


@dataclass(frozen=True)
class SensorSpec:
    """The robot's sensor geometry as its configuration states it.

    Attributes:
        scan_fov: Laser field of view [rad]; beams run counter-clockwise from -scan_fov/2.
        scan_range: Laser maximum range [m] (a beam with no return reads this).
        camera_hfov: Camera horizontal field of view [rad].
        dt: Control period [s].
    """

    scan_fov: float = math.radians(270.0)
    scan_range: float = 10.0
    camera_hfov: float = math.radians(60.0)
    dt: float = 0.1

    @classmethod
    def from_scenario(cls, scenario: Scenario) -> SensorSpec:
        """The sensors of a scenario (what ``env.unwrapped.scenario`` was built from)."""
        sensors = scenario.sensors
        return cls(scan_fov=math.radians(sensors.laser.fov), scan_range=float(sensors.laser.range_max),
                   camera_hfov=math.radians(sensors.camera.hfov), dt=float(scenario.robot.dt))
