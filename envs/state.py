"""Snapshot of the dynamic world at one control step (what metrics and rendering read)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class WorldState:
    """Ground truth at one instant, world frame.

    Attributes:
        time: Time since reset [s].
        robot_pose: (3,) x [m], y [m], yaw [rad].
        robot_velocity: (2,) forward speed v [m/s], angular speed omega [rad/s].
        people_positions: (P, 2) [m] (inactive rows are meaningless).
        people_velocities: (P, 2) [m/s].
        people_headings: (P,) [rad].
        people_active: (P,) bool: False for people who have left the scene.
        waypoint_index: Index of the tour waypoint the robot is heading for.
        people_disturbance: (P,) velocity change the robot forced on each person in the step that led
            here [m/s] (``Crowd.disturbance``; empty when not simulated).
        people_attending: (P,) bool: people in the scene and not walking out of it (``Crowd.attending``);
            an activity zone exists while its person attends. None: the same as ``people_active``.
    """

    time: float
    robot_pose: np.ndarray
    robot_velocity: np.ndarray
    people_positions: np.ndarray
    people_velocities: np.ndarray
    people_headings: np.ndarray
    people_active: np.ndarray
    waypoint_index: int = 0
    people_disturbance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    people_attending: np.ndarray | None = None

    @property
    def attending(self) -> np.ndarray:
        """(P,) bool: :attr:`people_attending`, or :attr:`people_active` where it is not given."""
        return self.people_active if self.people_attending is None else self.people_attending

    @property
    def robot_xy(self) -> np.ndarray:
        """(2,) robot position [m]."""
        return self.robot_pose[:2]

    @property
    def robot_velocity_xy(self) -> np.ndarray:
        """(2,) robot velocity in the world frame [m/s]."""
        v, yaw = self.robot_velocity[0], self.robot_pose[2]
        return np.array([v * np.cos(yaw), v * np.sin(yaw)])
