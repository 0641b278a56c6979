"""The one Gymnasium environment: a Pioneer 3-DX among people in a scenario's world.

``gym.make("usan/<Id>-v0")`` builds a :class:`SocialNavEnv` from a scenario YAML (see
``usan_gym.scenario``). Observation, action, reward and info (docs/architecture.md, "Environments"
and "Data flow"):

* action: ``Box(-1, 1, (2,), float32)`` -> (v, omega) through :class:`usan_gym.types.RobotLimits`
  (values outside [-1, 1] are clipped; NaN or inf raise ``ValueError``);
* observation: a ``Dict`` of the keys in ``observe`` (image, scan, people, people_mask, detections,
  detections_mask, goal, velocity);
* ``terminated`` on success or collision, ``truncated`` at ``task.max_episode_steps``;
* ``info``: ``context``, ``visual_context``, ``rewards`` (each weighted term), ``metrics`` (running),
  and at the end ``episode_metrics`` (the episode's metrics; not ``episode``, which Gymnasium's
  ``RecordEpisodeStatistics`` and SB3's ``Monitor`` own) and ``outcome``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from usan_gym.geometry import integrate_unicycle, world_to_frame, wrap_angle
from usan_gym.scenario import Scenario, load_scenario
from usan_gym.types import OBSERVATION_KEYS, Context

from . import display
from .builders import build_layout
from .display import DISPLAY_CAMERA_HEIGHT, camera_view
from .drawing import hstack, with_caption
from .layout import Layout
from .metrics import EpisodeMetrics
from .people import Crowd
from .render import TopDownPicture, TopDownRenderer, scene_bounds
from .state import WorldState
from .tracking import PeopleTracker, clutter_points, detections_from_segmentation
from .world import World

DETECTION_COLUMNS = 6
RENDER_SIZE = 480
RENDER_MIN_PX_PER_M = 24.0
PEOPLE_COLUMNS = 5


class SocialNavEnv(gym.Env):
    """Socially-aware navigation in one scenario (see module docstring).

    Args:
        scenario: A shipped scenario name, a YAML path, or a :class:`Scenario`.
        render_mode: None, "rgb_array" (top-down picture) or "human" (the same beside the camera in a
            window; where there is no display a :class:`~usan_gym.envs.display.NoDisplayWarning`
            naming DISPLAY says so and no frames are shown).
        observe: Observation keys to produce (default: the scenario's ``sensors.observe``). Leaving
            out "image" and "detections" skips rendering the camera, the costly part.
        scenario_overrides: Nested mapping merged over the scenario before validation.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}

    def __init__(self, scenario: str | Scenario = "hallway", render_mode: str | None = None,
                 observe: Sequence[str] | None = None,
                 scenario_overrides: Mapping[str, Any] | None = None) -> None:
        super().__init__()
        if isinstance(scenario, Scenario):
            if scenario_overrides:
                raise ValueError("scenario_overrides need a scenario name or path, not a Scenario object")
            self.scenario = scenario
        else:
            self.scenario = load_scenario(scenario, scenario_overrides)
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self._display_problem = display.display_problem() if render_mode == "human" else None
        if self._display_problem is not None:
            warnings.warn(f"{self._display_problem} No frames will be shown.", display.NoDisplayWarning, stacklevel=2)
        self.observe = self._check_observe(observe if observe is not None else self.scenario.sensors.observe)
        self.limits = self.scenario.limits
        self.dt = self.limits.dt
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.dt))}
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = self._make_observation_space()
        sensors = self.scenario.sensors
        self.world = World(sensors.camera, sensors.laser, self.limits.radius, self.scenario.people.radius)
        self.tracker = PeopleTracker(sensors.tracker, laser_fov_deg=sensors.laser.fov,
                                     people_radius=self.scenario.people.radius, dt=self.dt)
        self.layout: Layout | None = None
        self.crowd: Crowd | None = None
        self.metrics: EpisodeMetrics | None = None
        self.state: WorldState | None = None
        self.camera_frame: np.ndarray | None = None
        #: Body id per pixel (H, W) of the last frame, when the observation asked for detections (else None).
        self.camera_segmentation: np.ndarray | None = None
        self._renderer: TopDownRenderer | None = None
        self._window: display.Window | None = None
        self._path: list[np.ndarray] = []
        self._closed = False

    # ----------------------------------------------------------------------------- spaces
    @staticmethod
    def _check_observe(observe: Sequence[str]) -> tuple[str, ...]:
        if isinstance(observe, str):
            observe = [observe]
        keys = tuple(observe)
        bad = [k for k in keys if k not in OBSERVATION_KEYS]
        if bad or not keys:
            raise ValueError(f"observe must name some of {list(OBSERVATION_KEYS)}, got {list(keys)}")
        for key, partner in (("people", "people_mask"), ("detections", "detections_mask")):
            if (key in keys) != (partner in keys):
                keys = tuple(k for k in OBSERVATION_KEYS if k in keys or k in (key, partner))
        return tuple(k for k in OBSERVATION_KEYS if k in keys)

    def _make_observation_space(self) -> spaces.Dict:
        s = self.scenario.sensors
        k, d = s.tracker.max_people, s.detections.max_detections
        all_spaces = {
            "image": spaces.Box(0, 255, (s.camera.height, s.camera.width, 3), np.uint8),
            "scan": spaces.Box(0.0, s.laser.range_max, (s.laser.beams,), np.float32),
            "people": spaces.Box(-np.inf, np.inf, (k, PEOPLE_COLUMNS), np.float32),
            "people_mask": spaces.Box(0, 1, (k,), np.int8),
            "detections": spaces.Box(-np.inf, np.inf, (d, DETECTION_COLUMNS), np.float32),
            "detections_mask": spaces.Box(0, 1, (d,), np.int8),
            "goal": spaces.Box(-np.inf, np.inf, (2,), np.float32),
            "velocity": spaces.Box(-np.inf, np.inf, (2,), np.float32),
        }
        return spaces.Dict({key: all_spaces[key] for key in self.observe})

    # ----------------------------------------------------------------------------- episode
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        """Start an episode: sample the layout, build the world, place people and robot."""
        super().reset(seed=seed)
        self._ensure_open()
        rng = self.np_random
        self.layout = build_layout(self.scenario, rng)
        self.world.build(self.layout, rng, self.scenario.appearance)
        self.crowd = Crowd(self.layout, self.scenario.people, rng, self.dt, self.limits.radius)
        # the realistic tracker's false detections come from leg-like corners in the scan plane
        self.tracker.reset(rng, clutter_points(self.layout.boxes, self.scenario.sensors.laser.mount_height))
        self._pose = np.asarray(self.layout.robot_start, dtype=np.float64).copy()
        self._velocity = np.zeros(2)
        self._waypoint = 0
        self._steps = 0
        self._sync_world()
        self.state = self._snapshot()
        self.metrics = EpisodeMetrics(self.layout, self.limits.radius, self.scenario.people.radius, self.dt,
                                      stop_speed=self.scenario.task.stop_speed)
        self.metrics.reset(self.state)
        self._prev_goal_distance = self._progress_distance()
        self._path = [self._pose[:2].copy()]
        self._renderer = None
        obs = self._observation()
        return obs, self._info({})

    def step(self, action: np.ndarray) -> tuple[dict, float, bool, bool, dict]:
        """Advance one control period (docs/architecture.md, "Data flow")."""
        if self.state is None or self.layout is None:
            raise RuntimeError("call reset() before step()")
        self._ensure_open()
        a = self._validate_action(action)
        v_cmd, w_cmd = self.limits.denormalize(a)
        v, w = self.limits.apply_acceleration_limits(v_cmd, w_cmd, *self._velocity)
        self._velocity = np.array([v, w])
        self._pose = integrate_unicycle(self._pose, v, w, self.dt)
        self.crowd.step(self._pose[:2], self._velocity[0] * np.array([np.cos(self._pose[2]), np.sin(self._pose[2])]))
        self._sync_world()
        hit_person, hit_obstacle = self.world.robot_contacts()
        self._steps += 1
        reached_waypoint = self._advance_waypoint()
        self.state = self._snapshot()
        flags = self.metrics.update(self.state, self._queue_positions())
        success = self._success()
        terminated = bool(success or hit_person or hit_obstacle)
        truncated = bool(not terminated and self._steps >= self.scenario.task.max_episode_steps)
        rewards = self._rewards(flags, success, hit_person or hit_obstacle, reached_waypoint)
        self._path.append(self._pose[:2].copy())
        obs = self._observation()
        info = self._info(rewards)
        if terminated or truncated:
            outcome = ("success" if success else "collision_human" if hit_person
                       else "collision_obstacle" if hit_obstacle else "timeout")
            info["outcome"] = outcome
            info["episode_metrics"] = self.metrics.finalize(outcome, self.state)
        if self.render_mode == "human":
            self.render()
        return obs, float(sum(rewards.values())), terminated, truncated, info

    @staticmethod
    def _validate_action(action: Any) -> np.ndarray:
        try:
            a = np.asarray(action, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError) as err:
            raise ValueError(f"action must be 2 numbers (v, omega) in [-1, 1], got {action!r}") from err
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got shape {np.shape(action)}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()} (NaN or inf)")
        return np.clip(a, -1.0, 1.0)

    # ----------------------------------------------------------------------------- internals
    def _ensure_open(self) -> None:
        if self._closed:
            raise RuntimeError("this environment is closed")

    def _sync_world(self) -> None:
        self.world.set_robot_pose(self._pose)
        self.world.set_people(self.crowd.positions, self.crowd.headings, self.crowd.active)

    def _snapshot(self) -> WorldState:
        return WorldState(
            time=self._steps * self.dt, robot_pose=self._pose.copy(), robot_velocity=self._velocity.copy(),
            people_positions=self.crowd.positions.copy(), people_velocities=self.crowd.velocities.copy(),
            people_headings=self.crowd.headings.copy(), people_active=self.crowd.active.copy(),
            waypoint_index=self._waypoint, people_disturbance=self.crowd.disturbance.copy(),
            people_attending=self.crowd.attending,
        )

    def _queue_positions(self) -> list[np.ndarray]:
        return [self.crowd.positions[self.crowd.queue_members(q)] for q in range(len(self.layout.queues))]

    def social_goal(self) -> np.ndarray | None:
        """The ground-truth social goal (x, y[, yaw]) of a join task, or None for pass-through tasks."""
        if self.layout.task == "join_group":
            return self.layout.groups[0].social_goal.copy()
        if self.layout.task == "join_queue":
            return self.crowd.queue_tail_goal(0)
        return None

    def _goal_point(self) -> np.ndarray:
        """The literal goal the robot is told about (current waypoint, group centre or service point)."""
        return self.layout.waypoints[min(self._waypoint, len(self.layout.waypoints) - 1)]

    def _progress_distance(self) -> float:
        """Distance used for the progress reward: to the social goal in join tasks, else the waypoint."""
        target = self.social_goal()
        target = self._goal_point() if target is None else target[:2]
        return float(np.linalg.norm(target - self._pose[:2]))

    def _advance_waypoint(self) -> bool:
        if self.layout.task != "pass" or self._waypoint >= len(self.layout.waypoints) - 1:
            return False
        if np.linalg.norm(self._goal_point() - self._pose[:2]) <= self.scenario.task.goal_radius:
            self._waypoint += 1
            self._prev_goal_distance = self._progress_distance()
            return True
        return False

    def _success(self) -> bool:
        task = self.scenario.task
        xy = self._pose[:2]
        if self.layout.task == "pass":
            last = self._waypoint == len(self.layout.waypoints) - 1
            return bool(last and np.linalg.norm(self._goal_point() - xy) <= task.goal_radius)
        goal = self.social_goal()
        stopped = abs(self._velocity[0]) < task.stop_speed
        close = np.linalg.norm(goal[:2] - xy) <= task.join_radius
        if self.layout.task == "join_group":
            aligned = abs(float(wrap_angle(self._pose[2] - goal[2]))) <= np.radians(task.join_heading_tolerance)
            return bool(stopped and close and aligned)
        return bool(stopped and close)

    def _rewards(self, flags: Mapping[str, float], success: bool, collided: bool,
                 reached_waypoint: bool) -> dict[str, float]:
        """Each weighted reward term; violation terms are per second (times dt)."""
        w, dt = self.scenario.rewards, self.dt
        distance = self._progress_distance()
        progress = self._prev_goal_distance - distance
        self._prev_goal_distance = distance
        return {
            "progress": w.progress * progress,
            "success": w.success * float(success),
            "collision": w.collision * float(collided),
            "waypoint": w.waypoint * float(reached_waypoint),
            "intimate_space": w.intimate_space * flags["intimate"] * dt,
            "personal_space": w.personal_space * flags["personal"] * dt,
            "activity_zone": w.activity_zone * flags["activity_zone"] * dt,
            "o_space": w.o_space * flags["o_space"] * dt,
            "queue_cut": w.queue_cut * flags["queue_cut"],
            "left_side": w.left_side * flags["left_side"] * dt,
            "disturbance": w.disturbance * float(self.state.people_disturbance.sum()),
            "time": w.time * dt,
        }

    def _info(self, rewards: dict[str, float]) -> dict[str, Any]:
        context, visual = self._contexts()
        return {
            "context": context,
            "visual_context": visual,
            "rewards": rewards,
            "metrics": self.metrics.running(),
            "waypoint_index": self._waypoint,
        }

    def _contexts(self) -> tuple[str, str]:
        """Ground-truth (context, visual context) at the robot; one region test for both."""
        inside = np.flatnonzero(self.layout.regions_containing(self._pose[:2]))[::-1]
        regions = self.layout.regions
        default = self.layout.default_context.value
        context = regions[inside[0]].context.value if len(inside) else default
        visual = next((regions[i].context.value for i in inside
                       if regions[i].context not in (Context.O_FORMATION, Context.QUEUE)), default)
        return context, visual

    def _observation(self) -> dict[str, np.ndarray]:
        keys, obs = self.observe, {}
        rng = self.np_random
        want_seg = "detections" in keys
        if "image" in keys or want_seg:
            image, seg = self.world.camera_image(self._pose, segmentation=want_seg)
            self.camera_frame, self.camera_segmentation = image, seg
            if "image" in keys:
                obs["image"] = image
            if want_seg:
                dets, mask = detections_from_segmentation(seg, self.world.body_class,
                                                          self.scenario.sensors.detections, rng)
                obs["detections"], obs["detections_mask"] = dets, mask
        if "scan" in keys:
            obs["scan"] = self.world.scan(self._pose, rng)
        if "people" in keys:
            people, mask = self.tracker.observe(self._pose, self.crowd.positions, self.crowd.velocities,
                                                self.crowd.active, self.layout.wall_segments())
            obs["people"], obs["people_mask"] = people, mask
        if "goal" in keys:
            local = world_to_frame(self._goal_point(), self._pose)
            obs["goal"] = np.array([np.hypot(*local), np.arctan2(local[1], local[0])], dtype=np.float32)
        if "velocity" in keys:
            obs["velocity"] = self._velocity.astype(np.float32)
        return {k: obs[k] for k in keys}

    # ----------------------------------------------------------------------------- rendering
    def render(self) -> np.ndarray | None:
        """The top-down picture (:meth:`render_top_down`); in "human" mode shown in a window beside the camera.

        Returns:
            (H, W, 3) uint8 for "rgb_array"; None for "human" (and, with a warning, without a render mode).
        """
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array'")
            return None
        frame = self.render_top_down()
        if self.render_mode == "human":
            self._show(frame)
            return None
        return frame

    def render_top_down(self, plan: np.ndarray | None = None) -> np.ndarray:
        """Top-down picture (H, W, 3) uint8 of the scene (envs/render.py), the people, their zones, the robot and path.

        Args:
            plan: Optional (n, 2) world positions the robot plans to pass [m] (a planner's chosen
                trajectory), drawn over the path.
        """
        self._require_state("render_top_down")
        return self._top_down().render(self.state, np.asarray(self._path), plan=plan,
                                       queue_lines=self._queue_positions(), goal=self._render_goal())

    def scene_picture(self) -> TopDownPicture:
        """The scene now without the robot and its path (people, zones, walls), with its extent in metres."""
        self._require_state("scene_picture")
        renderer = self._top_down()
        return renderer.picture(self.state, queue_lines=self._queue_positions(), goal=self._render_goal(),
                                robot=False)

    def render_camera(self, height: int = DISPLAY_CAMERA_HEIGHT) -> np.ndarray:
        """The robot camera at display resolution (``height`` px), for pictures only (envs/display.py)."""
        self._require_state("render_camera")
        return camera_view(self.world, self._pose, height)

    def robot_camera(self) -> np.ndarray:
        """The robot camera's current image at the observation's resolution (rendered now if not observed)."""
        self._require_state("robot_camera")
        if "image" in self.observe and self.camera_frame is not None:
            return self.camera_frame
        image, _ = self.world.camera_image(self._pose, segmentation=False)
        return image

    def _require_state(self, name: str) -> None:
        if self.state is None:
            raise RuntimeError(f"call reset() before {name}()")

    def _top_down(self) -> TopDownRenderer:
        """This episode's renderer (built on first use after each reset)."""
        if self._renderer is None:
            xmin, ymin, xmax, ymax = scene_bounds(self.layout)
            # 480 px on the longer side, but at least 24 px/m so that a long building stays legible.
            ppm = max(RENDER_MIN_PX_PER_M, RENDER_SIZE / (max(xmax - xmin, ymax - ymin) + 1.0))
            self._renderer = TopDownRenderer(self.layout, self.limits.radius, self.scenario.people.radius,
                                             pixels_per_metre=ppm)
        return self._renderer

    def _render_goal(self) -> np.ndarray | None:
        """The goal the picture marks: the queue's tail (it moves); None otherwise (drawn by the layout)."""
        return self.social_goal() if self.layout.task == "join_queue" else None

    def _show(self, frame: np.ndarray) -> None:
        """Show the top-down picture beside the camera, under a line of text, in the window (if one can open)."""
        if self._display_problem is not None:
            return
        if self._window is None:
            try:
                self._window = display.window_factory(f"usan-gym: {self.scenario.name}", self.metadata["render_fps"])
            except display.DisplayUnavailableError as err:
                self._display_problem = str(err)
                warnings.warn(f"{err} No frames will be shown.", display.NoDisplayWarning, stacklevel=3)
                return
        camera = self.render_camera(max(160, min(DISPLAY_CAMERA_HEIGHT, frame.shape[0])))
        context, _ = self._contexts()
        text = (f"t {self.state.time:5.1f} s   context {context}   v {self._velocity[0]:+.2f} m/s   "
                f"omega {self._velocity[1]:+.2f} rad/s")
        self._window.show(with_caption(hstack([frame, camera]), text))

    def close(self) -> None:
        """Release the PyBullet client and temporary files; safe to call more than once."""
        if self._closed:
            return
        self._closed = True
        self.world.close()
        if self._window is not None:
            self._window.close()
            self._window = None
        super().close()
