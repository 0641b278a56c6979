"""Shared types: contexts, robot limits, observation keys.

Everything here is plain numpy/stdlib so that agents can use it without the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import numpy as np


class Context(str, Enum):
    """Ground-truth and perceived interaction contexts (the paper's classes)."""

    ART_GALLERY = "art_gallery"
    HALLWAY = "hallway"
    OTHER = "other"
    VENDING_MACHINE = "vending_machine"
    O_FORMATION = "o_formation"
    QUEUE = "queue"


#: The CNN's four visual classes, in the order of its output units (alphabetical, as the paper's C1-C4).
VISUAL_CONTEXTS: tuple[Context, ...] = (
    Context.ART_GALLERY,
    Context.HALLWAY,
    Context.OTHER,
    Context.VENDING_MACHINE,
)

#: Every observation key an env can produce, in a fixed order.
OBSERVATION_KEYS: tuple[str, ...] = (
    "image",
    "scan",
    "people",
    "people_mask",
    "detections",
    "detections_mask",
    "goal",
    "velocity",
)

#: Camera detection classes, index = the class column of the `detections` observation.
DETECTION_CLASSES: tuple[str, ...] = ("artwork", "vending_machine", "person")

#: Episode outcomes reported in ``info["outcome"]``.
OUTCOMES: tuple[str, ...] = ("success", "collision_human", "collision_obstacle", "timeout")


@dataclass(frozen=True)
class RobotLimits:
    """Velocity and acceleration limits of a differential-drive robot (Pioneer 3-DX defaults).

    One instance is shared by the env's action clipping and a planner's dynamic window.

    Attributes:
        v_min: Minimum (most negative) forward speed [m/s].
        v_max: Maximum forward speed [m/s].
        omega_max: Maximum |angular speed| [rad/s].
        accel_max: Maximum |linear acceleration| [m/s^2].
        alpha_max: Maximum |angular acceleration| [rad/s^2].
        dt: Control period [s].
        radius: Footprint radius [m].
    """

    v_min: float = -0.2
    v_max: float = 0.8
    omega_max: float = 1.5
    accel_max: float = 1.0
    alpha_max: float = 3.0
    dt: float = 0.1
    radius: float = 0.26

    def __post_init__(self) -> None:
        if not self.v_min < self.v_max:
            raise ValueError(f"RobotLimits: v_min ({self.v_min}) must be below v_max ({self.v_max})")
        for name in ("omega_max", "accel_max", "alpha_max", "dt", "radius"):
            if not getattr(self, name) > 0:
                raise ValueError(f"RobotLimits: {name} must be positive, got {getattr(self, name)}")

    def denormalize(self, action: np.ndarray) -> tuple[float, float]:
        """Map a normalized action in [-1, 1]^2 to commanded (v [m/s], omega [rad/s]).

        -1 maps to ``v_min`` / ``-omega_max`` and +1 to ``v_max`` / ``omega_max`` (affine in v, so
        0 is not standstill when the range is asymmetric).
        """
        a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
        v = self.v_min + (a[0] + 1.0) * 0.5 * (self.v_max - self.v_min)
        return float(v), float(a[1] * self.omega_max)

    def normalize(self, v: float | np.ndarray, omega: float | np.ndarray) -> np.ndarray:
        """Inverse of :meth:`denormalize`: (v [m/s], omega [rad/s]) -> action in [-1, 1]^2 (float32)."""
        a0 = 2.0 * (np.asarray(v) - self.v_min) / (self.v_max - self.v_min) - 1.0
        a1 = np.asarray(omega) / self.omega_max
        return np.clip(np.stack([a0, a1], axis=-1), -1.0, 1.0).astype(np.float32)

    def dynamic_window(self, v: float, omega: float) -> tuple[float, float, float, float]:
        """Velocities reachable within one control period from (v, omega).

        Returns:
            (v_lo, v_hi, omega_lo, omega_hi) in m/s and rad/s, inside the absolute limits.
        """
        dv, dw = self.accel_max * self.dt, self.alpha_max * self.dt
        return (
            max(self.v_min, v - dv),
            min(self.v_max, v + dv),
            max(-self.omega_max, omega - dw),
            min(self.omega_max, omega + dw),
        )

    def apply_acceleration_limits(
        self, v_cmd: float, omega_cmd: float, v: float, omega: float
    ) -> tuple[float, float]:
        """Velocity actually reached after one period when commanding (v_cmd, omega_cmd) from (v, omega)."""
        v_lo, v_hi, w_lo, w_hi = self.dynamic_window(float(v), float(omega))
        # Scalar min/max: np.clip costs microseconds per scalar call, and this runs every env step.
        return min(max(float(v_cmd), v_lo), v_hi), min(max(float(omega_cmd), w_lo), w_hi)
