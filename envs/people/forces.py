"""The social force model's terms, vectorized over walkers and sources (complex numbers ``x + i y``).

Helbing & Molnar's relaxation towards the desired velocity, Johansson & Helbing's anticipating
elliptical repulsion between bodies (people and the robot) with a keep-right sidestep, and the
exponential repulsion from the closest point of every obstacle box. 2D vectors are held as complex
numbers (a rotation is a product, a dot product ``a . b = Re(a conj(b))``), which halves the number of
numpy calls. World-frame metres, seconds.
"""

from __future__ import annotations

import numpy as np

from usan_gym.envs.layout import Layout
from usan_gym.scenario import SocialForceConfig

#: Look-ahead of the relative step in the elliptical repulsion (Johansson & Helbing's dt) [s].
LOOKAHEAD: float = 2.0
#: Weight of the sidestep (tangential) part of the repulsion from bodies ahead (see :func:`pair_repulsion`).
SIDESTEP: float = 1.0
#: A walker passes a body ahead on the right unless it is already this far to its left [m].
KEEP_RIGHT_TIE: float = 0.1


def as_complex(xy: np.ndarray) -> np.ndarray:
    """View a C-contiguous float64 (N, 2) array as complex (N,) ``x + i y`` (shared memory, no copy)."""
    return xy.view(np.complex128).reshape(xy.shape[:-1])


class ObstacleField:
    """The colliding boxes of a layout as oriented rectangles, for vectorized closest-point queries.

    The closest point of a rectangle's boundary is the closest point over its four footprint edges
    (:meth:`Layout.obstacle_segments`); working in each box's own frame gets it, and the inside/outside
    sign, without a loop over edges. Each box acts through its own closest point, so a person between
    two walls feels both.
    """

    def __init__(self, layout: Layout) -> None:
        """Collect centres, half extents and orientations of every colliding box.

        Args:
            layout: The episode's layout; boxes with ``collides`` False (floors) are left out.
        """
        boxes = [b for b in layout.boxes if b.collides]
        self.count: int = len(boxes)
        self.center: np.ndarray = np.array([complex(*b.center[:2]) for b in boxes], dtype=np.complex128)
        self.half_x: np.ndarray = np.array([0.5 * b.size[0] for b in boxes], dtype=np.float64)
        self.half_y: np.ndarray = np.array([0.5 * b.size[1] for b in boxes], dtype=np.float64)
        self.rot: np.ndarray = np.exp(1j * np.array([b.yaw for b in boxes], dtype=np.float64))

    def geometry(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Outward normals and signed distances from every box to every point.

        In box b's frame (``l = (z - c_b) conj(e^{i yaw_b})``, half extents h) the signed distance is the
        box SDF ``d = |max(q, 0)| + min(max(q_x, q_y), 0)`` with ``q = |l| - h`` per axis; the normal is
        ``sign(l) max(q, 0) / |max(q, 0)|`` outside and ``sign(l)`` along the axis of least penetration
        inside, rotated back by ``e^{i yaw_b}``.

        Args:
            z: (N,) complex query points [m].

        Returns:
            normals (N, B) complex: unit vectors from the box towards the point (out of the box).
            distances (N, B): signed distance from the box boundary [m], negative inside.
        """
        local = (z[:, None] - self.center[None, :]) * self.rot.conj()[None, :]
        lx, ly = local.real, local.imag
        qx, qy = np.abs(lx) - self.half_x, np.abs(ly) - self.half_y
        ox, oy = np.maximum(qx, 0.0), np.maximum(qy, 0.0)
        out = np.hypot(ox, oy)
        outside = out > 0.0
        inv = 1.0 / np.maximum(out, 1e-12)
        gx = np.where(outside, ox * inv, qx >= qy) * np.sign(lx)
        gy = np.where(outside, oy * inv, qy > qx) * np.sign(ly)
        normals = (gx + 1j * gy) * self.rot[None, :]
        return normals, out + np.minimum(np.maximum(qx, qy), 0.0)


def driving_acceleration(
    z: np.ndarray, v: np.ndarray, goals: np.ndarray, speeds: np.ndarray, tau: float
) -> tuple[np.ndarray, np.ndarray]:
    """Relaxation towards the desired velocity: ``a = (v0 e - v) / tau``, ``e = (g - x) / |g - x|``.

    Args:
        z: (W,) complex walker positions x [m].
        v: (W,) complex velocities [m/s].
        goals: (W,) complex current waypoints g [m].
        speeds: (W,) preferred speeds v0 [m/s].
        tau: Relaxation time [s].

    Returns:
        acceleration (W,) complex [m/s^2] and the desired directions e (W,) complex (zero at the goal).
    """
    to_goal = goals - z
    e = to_goal / np.maximum(np.abs(to_goal), 1e-9)
    return (speeds * e - v) / tau, e


# Long only for its docstring: the model's formulas stand next to the 18 lines that compute them.
def pair_repulsion(
    z: np.ndarray,
    v: np.ndarray,
    e: np.ndarray,
    sources: np.ndarray,
    source_velocities: np.ndarray,
    mask: np.ndarray,
    strength: np.ndarray,
    fall_off: np.ndarray,
    contact: np.ndarray,
    anisotropy: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Anisotropic, anticipating exponential repulsion of walkers from bodies (people and the robot).

    For walker i and source j, with ``r = x_i - x_j``, ``d = |r|`` and the relative step
    ``y = (v_j - v_i) dt_la`` (dt_la = :data:`LOOKAHEAD`), Johansson & Helbing's elliptical semi-minor
    axis is ``b = sqrt((d + |r - y|)^2 - |y|^2) / 2`` (``b = d`` when nobody moves). The effective
    distance is ``d_e = min(d, b)`` (never weaker than the circular model) with the normal ``n = r / d``
    if ``d <= b``, else the ellipse normal ``r/d + (r - y)/|r - y|`` normalized. Then

    ``f_ij = A_j exp((c_j - d_e) / B_j) w_ij [n + kappa max(cos phi, 0)^2 sigma_ij t_i]``,

    ``w_ij = lambda + (1 - lambda)(1 + cos phi)/2`` (Helbing's anisotropy), ``cos phi = -n . e_i``, c_j the
    contact distance (sum of radii), ``t_i = (e_y, -e_x)`` the walker's right-hand side and
    kappa = :data:`SIDESTEP`. The sidestep acts only on bodies ahead; its side
    ``sigma_ij = sign(tie - l_ij)``, with ``l_ij = e_i x r = Im(conj(e_i) r)`` the walker's offset to the
    left of the source and tie = :data:`KEEP_RIGHT_TIE`, keeps the side the walker is already on and
    passes nearly head-on bodies on the right. It breaks the symmetry a purely radial force gets stuck
    in (two people head-on, a robot straight ahead); the elliptical distance makes walkers react to
    approaching bodies early enough to keep clear of them.

    Args:
        z: (W,) complex walker positions [m].
        v: (W,) complex walker velocities [m/s].
        e: (W,) complex desired directions (unit or zero).
        sources: (Q,) complex source positions [m].
        source_velocities: (Q,) complex source velocities [m/s].
        mask: (W, Q) bool: which pairs interact.
        strength: (Q,) A_j [m/s^2].
        fall_off: (Q,) B_j [m].
        contact: (Q,) c_j [m].
        anisotropy: lambda in [0, 1], the weight of sources straight behind.

    Returns:
        A tuple (total, from_last): (W,) complex acceleration [m/s^2] from all sources, and (W,) complex the
        part of it due to the last source (the crowd puts the robot there: what walkers spend keeping clear
        of the robot).
    """
    r = z[:, None] - sources[None, :]
    y = (source_velocities[None, :] - v[:, None]) * LOOKAHEAD
    d = np.maximum(np.abs(r), 1e-9)
    ahead = r - y
    d_ahead = np.maximum(np.abs(ahead), 1e-9)
    s = d + d_ahead
    b = 0.5 * np.sqrt(np.maximum(s * s - (y * y.conj()).real, 0.0))
    radial = r / d
    bisector = radial + ahead / d_ahead
    b_len = np.abs(bisector)
    n = np.where((b < d) & (b_len > 1e-6), bisector / np.maximum(b_len, 1e-9), radial)
    e_conj = e.conj()[:, None]
    cos_phi = -(n * e_conj).real
    weight = (0.5 * (1.0 + anisotropy)) + (0.5 * (1.0 - anisotropy)) * cos_phi
    mag = (strength * np.exp((contact - np.minimum(d, b)) / fall_off)) * weight * mask
    side = np.sign(KEEP_RIGHT_TIE - (r * e_conj).imag)
    radial_part = mag * n
    sidestep_part = mag * np.maximum(cos_phi, 0.0) ** 2 * side
    bias = SIDESTEP * sidestep_part.sum(axis=1)
    total = radial_part.sum(axis=1) - 1j * bias * e
    return total, radial_part[:, -1] - 1j * (SIDESTEP * sidestep_part[:, -1]) * e


def obstacle_repulsion(
    normals: np.ndarray, distances: np.ndarray, radius: float, cfg: SocialForceConfig
) -> np.ndarray:
    """Exponential repulsion from the closest point of every obstacle box.

    ``f_ib = A_w exp((r - d_ib) / B_w) n_ib`` summed over boxes b (d_ib signed, negative inside).

    Args:
        normals: (W, B) complex outward unit normals from :meth:`ObstacleField.geometry`.
        distances: (W, B) signed distances [m].
        radius: Body radius r [m].
        cfg: A_w = wall_strength [m/s^2], B_w = wall_range [m].

    Returns:
        (W,) complex acceleration [m/s^2].
    """
    return (cfg.wall_strength * np.exp((radius - distances) / cfg.wall_range) * normals).sum(axis=1)
