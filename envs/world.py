"""A small facade over one PyBullet DIRECT client: builds a :class:`Layout`, moves bodies, senses.

Every PyBullet call passes this world's client id, so many worlds can live in one process. The
robot and the people are kinematic: their poses are set each control step and pushed to PyBullet
when the camera renders (the only sensor that needs the 3D scene). The laser and the robot's
obstacle contacts are exact 2D computations on the scene's horizontal cross-sections
(:mod:`.planar`: every obstacle is a box standing on the floor, every person's laser-visible shape two
vertical leg cylinders), which is what a planar laser sees and what a footprint cylinder touches.
Whether the robot touches a person is decided on the metrics' body model
(:func:`usan_gym.envs.metrics.surface_distances`: the robot's footprint disc against each person's body
disc of ``people.radius``): a person's legs and torso would let the robot drive under a torso or between
legs. Images come from the Tiny renderer (no GPU, no window).
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from usan_gym.geometry import scan_angles
from usan_gym.scenario import AppearanceConfig, CameraConfig, LaserConfig, PeopleConfig
from usan_gym.types import DETECTION_CLASSES

from .layout import Layout
from .metrics import surface_distances
from .planar import PlanarSection, cast_circles
from .textures import generate_texture, write_texture

PARKED_Z = -50.0  # where people who left the scene are kept, out of every sensor's reach
PERSON_HEIGHT = 1.75
LEG_RADIUS = 0.07
LEG_OFFSET = 0.11
TEXTURE_SIZE = 64
ROBOT_BODY_HEIGHT = 0.24
ROBOT_BASE_Z = 0.14


@dataclass
class Lighting:
    """Per-episode light for the camera (Tiny renderer parameters)."""

    direction: tuple[float, float, float]
    color: tuple[float, float, float]
    ambient: float
    diffuse: float


def sample_lighting(appearance: AppearanceConfig, rng: np.random.Generator) -> Lighting:
    """Draw the episode's light from the scenario's ranges."""
    azimuth = rng.uniform(0, 2 * np.pi)
    elevation = np.radians(appearance.light_elevation.sample(rng))
    direction = (np.cos(azimuth) * np.cos(elevation), np.sin(azimuth) * np.cos(elevation), np.sin(elevation))
    warmth = rng.uniform(-0.1, 0.1)
    return Lighting(
        direction=tuple(float(v) for v in direction),
        color=(1.0, float(1.0 - abs(warmth) * 0.5), float(1.0 - warmth)),
        ambient=appearance.light_ambient.sample(rng),
        diffuse=appearance.light_diffuse.sample(rng),
    )


#: Triangles of a unit box's 6 faces over its 8 corners (bottom 0-3, top 4-7, counter-clockwise).
_BOX_FACES = np.array([
    (0, 2, 1), (0, 3, 2), (4, 5, 6), (4, 6, 7),
    (0, 1, 5), (0, 5, 4), (1, 2, 6), (1, 6, 5), (2, 3, 7), (2, 7, 6), (3, 0, 4), (3, 4, 7),
], dtype=np.int64)


def box_mesh(centers: np.ndarray, sizes: np.ndarray, yaws: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of many yawed boxes.

    Args:
        centers: (B, 3) box centres [m].
        sizes: (B, 3) full extents [m].
        yaws: (B,) orientations about z [rad].

    Returns:
        vertices (8B, 3) [m] and triangle indices (12B * 3,).
    """
    sign = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
    local = 0.5 * sign[None] * sizes[:, None, :2]  # (B, 4, 2)
    c, s = np.cos(yaws)[:, None], np.sin(yaws)[:, None]
    xy = np.stack([c * local[..., 0] - s * local[..., 1], s * local[..., 0] + c * local[..., 1]], axis=-1)
    xy = xy + centers[:, None, :2]
    z0 = (centers[:, 2] - sizes[:, 2] / 2)[:, None].repeat(4, axis=1)
    z1 = (centers[:, 2] + sizes[:, 2] / 2)[:, None].repeat(4, axis=1)
    bottom = np.concatenate([xy, z0[..., None]], axis=-1)
    top = np.concatenate([xy, z1[..., None]], axis=-1)
    vertices = np.concatenate([bottom, top], axis=1).reshape(-1, 3)
    indices = (_BOX_FACES[None] + 8 * np.arange(len(centers))[:, None, None]).reshape(-1)
    return vertices, indices


def _person_colors(seed: int) -> list[list[float]]:
    """Clothes and skin colours of one person (legs, legs, torso, head, arms)."""
    rng = np.random.default_rng(seed)
    trousers = [*rng.uniform(0.05, 0.6, 3), 1.0]
    shirt = [*rng.uniform(0.1, 0.95, 3), 1.0]
    skin_tone = rng.uniform(0.3, 0.95)
    skin = [skin_tone, skin_tone * 0.78, skin_tone * 0.62, 1.0]
    return [trousers, trousers, shirt, skin, shirt]


class World:
    """The PyBullet side of one env. Create once, :meth:`build` per episode, :meth:`close` at the end."""

    def __init__(self, camera: CameraConfig, laser: LaserConfig, robot_radius: float,
                 person_radius: float = PeopleConfig().radius) -> None:
        """Open a DIRECT client for the sensors' configuration.

        Args:
            camera: The camera's configuration.
            laser: The laser's configuration.
            robot_radius: Robot footprint radius [m] (collisions, the laser's beam start).
            person_radius: Person body radius [m]: a person is touched when the footprint disc overlaps
                this disc (the metrics' body model).
        """
        self.client = p.connect(p.DIRECT)
        if self.client < 0:
            raise RuntimeError("PyBullet could not open a DIRECT client")
        self.camera_config = camera
        self.laser_config = laser
        self.robot_radius = robot_radius
        self.person_radius = float(person_radius)
        self._robot_pose = np.zeros(3)
        self._people_xy = np.zeros((0, 2))
        self._people_headings = np.zeros(0)
        self._people_parked = np.zeros(0, dtype=bool)  # who PyBullet holds below the floor
        self._bodies_synced = True  # whether PyBullet holds the poses last set (pushed before a render)
        self._laser_plane = PlanarSection([], laser.mount_height)
        self._footprint_band = PlanarSection([], 0.0)
        self._texture_dir = Path(tempfile.mkdtemp(prefix="usan_gym_textures_"))
        self._builds = 0
        self._layout: Layout | None = None
        self._scene_built = False
        self._pending_textures: dict[int, tuple[str, np.ndarray]] = {}
        self._robot_id = -1
        self._static_id = -1
        self._person_ids: list[int] = []
        self._body_class = np.full(1, -1, dtype=np.int64)
        self._box_body_ids = np.zeros(0, dtype=np.int64)
        self.lighting = Lighting((0.3, 0.3, 1.0), (1, 1, 1), 0.6, 0.5)
        self.camera_height = camera.mount_height
        self.camera_pitch = np.radians(camera.pitch)
        # scan_angles is linear in fov: bearings spaced in degrees, then converted, are bit-identical to the
        # beams the golden rollouts pin (linspace over radians differs from them in the last bit).
        angles = np.radians(scan_angles(laser.beams, laser.fov))
        self._beam_dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        self._beam_start = robot_radius + 0.01
        self._projection = p.computeProjectionMatrixFOV(
            fov=float(np.degrees(2 * np.arctan(np.tan(np.radians(camera.hfov) / 2) * camera.height / camera.width))),
            aspect=camera.width / camera.height, nearVal=camera.near, farVal=camera.far,
        )
        self._parked_pose = ([0.0, 0.0, PARKED_Z], [0.0, 0.0, 0.0, 1.0])
        self._people_visible: np.ndarray = np.zeros(0, dtype=bool)

    # ------------------------------------------------------------------ building
    def build(self, layout: Layout, rng: np.random.Generator, appearance: AppearanceConfig) -> None:
        """Replace the scene by ``layout``'s: static boxes, the robot and one body per person.

        Everything random is drawn here, in a fixed order (each textured box's pixels, then the light,
        then the camera's height and pitch), so ``rng`` leaves this call in the same state whatever is
        observed later. The PyBullet bodies themselves are created on first use (:meth:`ensure_scene`:
        a render, a pose query, a body id): the laser and the contacts are planar, so an env observing
        without the camera (RL on scans and tracks) never pays the 5-100 ms of body creation per reset.
        """
        self._builds += 1
        self._layout = layout
        # Textures are drawn in the boxes' order; wall/floor styles are shared per episode, objects unique.
        self._pending_textures = {}
        drawn: dict[object, tuple[str, np.ndarray]] = {}
        for i, box in enumerate(layout.boxes):
            if box.texture is None:
                continue
            key = (box.texture, i) if box.texture in ("painting", "machine") else box.texture
            if key not in drawn:
                drawn[key] = (f"e{self._builds}_b{i}", generate_texture(box.texture, rng, TEXTURE_SIZE))
            self._pending_textures[i] = drawn[key]
        self._scene_built = False
        # the robot at the origin, everyone out of the scene until set_people (ensure_scene pushes the poses)
        n_people = len(layout.people)
        self._robot_pose = np.zeros(3)
        self._people_xy = np.zeros((n_people, 2))
        self._people_headings = np.zeros(n_people)
        self._laser_plane = PlanarSection(layout.boxes, self.laser_config.mount_height)
        self._footprint_band = PlanarSection(layout.boxes, ROBOT_BASE_Z - ROBOT_BODY_HEIGHT / 2,
                                             ROBOT_BASE_Z + ROBOT_BODY_HEIGHT / 2)
        self._people_visible = np.zeros(n_people, dtype=bool)
        self.lighting = sample_lighting(appearance, rng)
        cam = self.camera_config
        self.camera_height = cam.mount_height + rng.uniform(-1, 1) * cam.mount_height_jitter
        self.camera_pitch = np.radians(cam.pitch + rng.uniform(-1, 1) * cam.pitch_jitter)

    def ensure_scene(self) -> None:
        """Create the PyBullet bodies of the layout last built, if not done yet (see :meth:`build`).

        Raises:
            RuntimeError: Before the first :meth:`build`.
        """
        if self._scene_built:
            return
        if self._layout is None:
            raise RuntimeError("World.build() must come before the PyBullet scene is used")
        c, layout = self.client, self._layout
        p.resetSimulation(physicsClientId=c)
        p.setGravity(0, 0, 0, physicsClientId=c)
        for f in self._texture_dir.glob("*.png"):
            f.unlink()
        # PyBullet keeps a client's textures by file name over resetSimulation: a name reused by a later
        # episode would load the earlier episode's pixels, so every build gets its own names.
        classes: dict[int, int] = {}
        loaded: dict[str, int] = {}
        self._static_id = self._make_static_mesh(layout)
        box_bodies = []
        for i, box in enumerate(layout.boxes):
            half = [s / 2 for s in box.size]
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=list(box.color), physicsClientId=c)
            quat = p.getQuaternionFromEuler([0, 0, box.yaw])
            body = p.createMultiBody(0, -1, vis, list(box.center), quat, physicsClientId=c)
            box_bodies.append(body)
            if i in self._pending_textures:
                name, pixels = self._pending_textures[i]
                if name not in loaded:
                    loaded[name] = p.loadTexture(str(write_texture(pixels, self._texture_dir, name)),
                                                 physicsClientId=c)
                # Textures are tinted by the colour: keep the base colour light so the pattern shows.
                p.changeVisualShape(body, -1, textureUniqueId=loaded[name], rgbaColor=[*np.clip(
                    np.asarray(box.color[:3]) * 0.5 + 0.5, 0, 1), 1.0], physicsClientId=c)
            if box.kind in DETECTION_CLASSES:
                classes[body] = DETECTION_CLASSES.index(box.kind)
        self._box_body_ids = np.asarray(box_bodies, dtype=np.int64)  # body id of each layout box, in order
        self._robot_id = self._make_robot()
        self._person_ids = [self._make_person(spec.color_seed) for spec in layout.people]
        for pid in self._person_ids:
            classes[pid] = DETECTION_CLASSES.index("person")
        n = max([self._robot_id, *self._person_ids, *classes.keys()]) + 1
        self._body_class = np.full(n, -1, dtype=np.int64)
        for body, cls in classes.items():
            self._body_class[body] = cls
        self._pending_textures = {}
        self._scene_built = True
        # PyBullet now holds the robot at the origin and everyone parked: push the poses last set
        self._people_parked = np.ones(len(self._person_ids), dtype=bool)
        self._bodies_synced = False

    @property
    def robot_id(self) -> int:
        """The robot's PyBullet body id (builds the scene if needed)."""
        self.ensure_scene()
        return self._robot_id

    @property
    def static_id(self) -> int:
        """The body id of the static collision mesh, -1 without colliding boxes (builds the scene if needed)."""
        self.ensure_scene()
        return self._static_id

    @property
    def person_ids(self) -> list[int]:
        """Each person's body id, in the layout's order (builds the scene if needed)."""
        self.ensure_scene()
        return self._person_ids

    @property
    def box_body_ids(self) -> np.ndarray:
        """(B,) body id of each layout box, in order (builds the scene if needed)."""
        self.ensure_scene()
        return self._box_body_ids

    @property
    def body_class(self) -> np.ndarray:
        """(N,) detection class index per body id, -1 for none (builds the scene if needed)."""
        self.ensure_scene()
        return self._body_class

    def _make_static_mesh(self, layout: Layout) -> int:
        """One static triangle-mesh body holding the collision geometry of every colliding box.

        The boxes' visuals are separate collision-free bodies. The env's laser and contacts are planar
        (:mod:`.planar`); this mesh keeps PyBullet's scene complete for its own queries (``rayTest``,
        contacts: tests/envs/test_planar.py checks the planar scan against it), one BVH for all boxes.
        """
        boxes = [b for b in layout.boxes if b.collides]
        if not boxes:
            return -1
        centers = np.array([b.center for b in boxes], dtype=np.float64)
        sizes = np.array([b.size for b in boxes], dtype=np.float64)
        yaws = np.array([b.yaw for b in boxes], dtype=np.float64)
        vertices, indices = box_mesh(centers, sizes, yaws)
        col = p.createCollisionShape(p.GEOM_MESH, vertices=vertices.tolist(), indices=indices.tolist(),
                                     flags=p.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=self.client)
        return p.createMultiBody(0, col, -1, physicsClientId=self.client)

    def _make_robot(self) -> int:
        """Pioneer 3-DX: a red body on two wheels with a caster; collision = the footprint cylinder."""
        c = self.client
        r = self.robot_radius
        # The footprint cylinder spans z in [0.02, 0.26] m, below the laser plane (0.35 m by default):
        # the laser cannot see the robot's own body (World.robot_contacts uses the same band).
        col = p.createCollisionShape(p.GEOM_CYLINDER, radius=r, height=ROBOT_BODY_HEIGHT, physicsClientId=c)
        vis = p.createVisualShapeArray(
            shapeTypes=[p.GEOM_BOX, p.GEOM_CYLINDER, p.GEOM_CYLINDER, p.GEOM_BOX, p.GEOM_BOX],
            halfExtents=[[0.2275, 0.1905, 0.09], [0, 0, 0], [0, 0, 0], [0.2, 0.17, 0.01], [0.03, 0.03, 0.4]],
            radii=[0, 0.0975, 0.0975, 0, 0], lengths=[0, 0.05, 0.05, 0, 0],
            rgbaColors=[[0.75, 0.08, 0.08, 1], [0.05, 0.05, 0.05, 1], [0.05, 0.05, 0.05, 1],
                        [0.1, 0.1, 0.1, 1], [0.3, 0.3, 0.3, 1]],
            visualFramePositions=[[0, 0, 0.01], [0, 0.21, -0.04], [0, -0.21, -0.04], [0, 0, 0.11], [0.1, 0, 0.5]],
            visualFrameOrientations=[[0, 0, 0, 1], p.getQuaternionFromEuler([np.pi / 2, 0, 0]),
                                     p.getQuaternionFromEuler([np.pi / 2, 0, 0]), [0, 0, 0, 1], [0, 0, 0, 1]],
            physicsClientId=c,
        )
        return p.createMultiBody(1.0, col, vis, [0, 0, ROBOT_BASE_Z], physicsClientId=c)

    def _make_person(self, color_seed: int) -> int:
        """A person: two legs (what the laser sees), torso, head and arms (what the camera sees)."""
        c = self.client
        leg_len, torso_h = 0.85, 0.6
        shapes = [p.GEOM_CYLINDER, p.GEOM_CYLINDER, p.GEOM_BOX, p.GEOM_SPHERE, p.GEOM_BOX]
        half = [[0, 0, 0], [0, 0, 0], [0.12, 0.21, torso_h / 2], [0, 0, 0], [0.06, 0.27, 0.27]]
        radii = [LEG_RADIUS, LEG_RADIUS, 0, 0.11, 0]
        lengths = [leg_len, leg_len, 0, 0, 0]
        pos = [[0, LEG_OFFSET, leg_len / 2], [0, -LEG_OFFSET, leg_len / 2], [0, 0, leg_len + torso_h / 2],
               [0, 0, leg_len + torso_h + 0.14], [0, 0, leg_len + torso_h / 2 + 0.02]]
        vis = p.createVisualShapeArray(shapes, halfExtents=half, radii=radii, lengths=lengths,
                                       rgbaColors=_person_colors(color_seed), visualFramePositions=pos,
                                       physicsClientId=c)
        col = p.createCollisionShapeArray(shapes[:3], halfExtents=half[:3], radii=radii[:3], lengths=lengths[:3],
                                          collisionFramePositions=pos[:3], physicsClientId=c)
        return p.createMultiBody(1.0, col, vis, [0, 0, PARKED_Z], physicsClientId=c)

    # ------------------------------------------------------------------ moving
    def set_robot_pose(self, pose: np.ndarray) -> None:
        """Place the robot at (x [m], y [m], yaw [rad])."""
        self._robot_pose = np.array([float(pose[0]), float(pose[1]), float(pose[2])])
        self._bodies_synced = False

    def set_people(self, positions: np.ndarray, headings: np.ndarray, active: np.ndarray) -> None:
        """Set every person's pose (positions (P, 2) [m], headings (P,) [rad]); inactive people leave the scene."""
        self._people_visible = np.asarray(active, dtype=bool).copy()
        self._people_xy = np.asarray(positions, dtype=np.float64).reshape(-1, 2).copy()
        self._people_headings = np.asarray(headings, dtype=np.float64).reshape(-1).copy()
        self._bodies_synced = False

    def sync_bodies(self) -> None:
        """Push the poses last set to PyBullet (before a render); inactive people are parked below the floor."""
        self.ensure_scene()
        if self._bodies_synced:
            return
        c, pose = self.client, self._robot_pose
        p.resetBasePositionAndOrientation(self._robot_id, [pose[0], pose[1], ROBOT_BASE_Z],
                                          p.getQuaternionFromEuler([0, 0, pose[2]]), physicsClientId=c)
        half = 0.5 * self._people_headings
        quats = np.stack([np.zeros_like(half), np.zeros_like(half), np.sin(half), np.cos(half)], axis=1)
        for i, pid in enumerate(self._person_ids):
            if self._people_visible[i]:
                p.resetBasePositionAndOrientation(pid, [float(self._people_xy[i, 0]), float(self._people_xy[i, 1]),
                                                        0.0], quats[i].tolist(), physicsClientId=c)
            elif not self._people_parked[i]:
                p.resetBasePositionAndOrientation(pid, *self._parked_pose, physicsClientId=c)
        self._people_parked = ~self._people_visible
        self._bodies_synced = True

    def person_pose(self, index: int) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        """Person ``index``'s body position [m] and orientation quaternion as PyBullet holds them after a sync."""
        self.sync_bodies()
        position, orientation = p.getBasePositionAndOrientation(self.person_ids[index], physicsClientId=self.client)
        return position, orientation

    def leg_centers(self) -> np.ndarray:
        """Centres (2A, 2) [m] of the active people's leg cylinders, at +-``LEG_OFFSET`` across each heading."""
        visible = self._people_visible
        heading = self._people_headings[visible]
        across = LEG_OFFSET * np.stack([-np.sin(heading), np.cos(heading)], axis=1)
        xy = self._people_xy[visible]
        return np.concatenate([xy + across, xy - across])

    def robot_contacts(self) -> tuple[bool, bool]:
        """Whether the robot touches (a person, an obstacle) now.

        A person is touched when the surface distance of :func:`usan_gym.envs.metrics.surface_distances`
        (footprint disc of ``robot_radius`` against body disc of ``person_radius``, the model every
        proxemic metric uses) is <= 0 m; an obstacle when the footprint disc comes within 0.1 mm of a box
        that spans part of the footprint cylinder's height (z 0.02-0.26 m; :class:`.planar.PlanarSection`).
        """
        xy = self._robot_pose[:2]
        distances = surface_distances(xy, self._people_xy, self._people_visible, self.robot_radius,
                                      self.person_radius)
        hit_person = bool(np.any(distances <= 0.0))
        return hit_person, self._footprint_band.disc_touches(xy, self.robot_radius)

    # ------------------------------------------------------------------ sensing
    def scan(self, pose: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Laser ranges (N,) [m] from the robot centre; no return reads range_max.

        Beams start just outside the robot's body (``robot_radius`` + 1 cm) and end at ``range_max``;
        each reads the first box edge or leg cylinder it meets in the scan plane, plus N(0, noise_std^2)
        where it hits something.
        """
        cfg = self.laser_config
        ranges = self._cast(pose)
        hit = ranges < cfg.range_max
        if cfg.noise_std > 0:
            ranges = ranges + rng.normal(0.0, cfg.noise_std, len(ranges)) * hit
        return np.clip(ranges, 0.0, cfg.range_max).astype(np.float32)

    def _cast(self, pose: np.ndarray) -> np.ndarray:
        """Noise-free range (N,) [m] of every beam from ``pose``, at most ``range_max``."""
        c, s = np.cos(pose[2]), np.sin(pose[2])
        dirs = self._beam_dirs @ np.array([[c, s], [-s, c]])
        walls = self._laser_plane.cast(pose, dirs, self._beam_start)
        legs = cast_circles(pose, dirs, self._beam_start, self.leg_centers(), LEG_RADIUS)
        return np.minimum(np.minimum(walls, legs), self.laser_config.range_max)

    def camera_image(self, pose: np.ndarray, segmentation: bool) -> tuple[np.ndarray, np.ndarray | None]:
        """Render the robot camera: RGB (H, W, 3) uint8 and, when asked, the body-id buffer (H, W)."""
        cfg = self.camera_config
        self.sync_bodies()
        c, s = np.cos(pose[2]), np.sin(pose[2])
        eye = [pose[0] + 0.1 * c, pose[1] + 0.1 * s, self.camera_height]
        drop = np.tan(self.camera_pitch)
        target = [eye[0] + c, eye[1] + s, eye[2] - drop]
        view = p.computeViewMatrix(eye, target, [0, 0, 1], physicsClientId=self.client)
        light = self.lighting
        flags = 0 if segmentation else p.ER_NO_SEGMENTATION_MASK
        _, _, rgba, _, seg = p.getCameraImage(
            cfg.width, cfg.height, view, self._projection, lightDirection=list(light.direction),
            lightColor=list(light.color), lightAmbientCoeff=light.ambient, lightDiffuseCoeff=light.diffuse,
            lightSpecularCoeff=0.05, shadow=0, renderer=p.ER_TINY_RENDERER, flags=flags,
            physicsClientId=self.client,
        )
        rgb = np.asarray(rgba, dtype=np.uint8).reshape(cfg.height, cfg.width, 4)[..., :3]
        seg_arr = np.asarray(seg, dtype=np.int64).reshape(cfg.height, cfg.width) if segmentation else None
        return np.ascontiguousarray(rgb), seg_arr

    def bare_sensor_call(self, pose: np.ndarray) -> Callable[[], None]:
        """A function making only the raw sensor computations of one step.

        That is PyBullet's camera render with the segmentation buffer and the laser's noise-free ray
        cast: the benchmark's reference cost.
        """
        cam = self.camera_config
        self.sync_bodies()
        c, s = np.cos(pose[2]), np.sin(pose[2])
        eye = [pose[0] + 0.1 * c, pose[1] + 0.1 * s, self.camera_height]
        view = p.computeViewMatrix(eye, [eye[0] + c, eye[1] + s, eye[2] - np.tan(self.camera_pitch)], [0, 0, 1],
                                   physicsClientId=self.client)
        light = self.lighting
        pose = np.asarray(pose, dtype=np.float64).copy()

        def call() -> None:
            p.getCameraImage(cam.width, cam.height, view, self._projection, lightDirection=list(light.direction),
                             lightColor=list(light.color), lightAmbientCoeff=light.ambient,
                             lightDiffuseCoeff=light.diffuse, lightSpecularCoeff=0.05, shadow=0,
                             renderer=p.ER_TINY_RENDERER, physicsClientId=self.client)
            self._cast(pose)

        return call

    # ------------------------------------------------------------------ closing
    def close(self) -> None:
        """Disconnect the client and delete the texture files; safe to call twice."""
        if self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:
                pass
            self.client = -1
        shutil.rmtree(self._texture_dir, ignore_errors=True)

