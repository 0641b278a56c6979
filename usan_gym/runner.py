"""Run episodes of an agent in an env and record metrics and an animation."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np


@dataclass
class EpisodeRecord:
    """One finished episode.

    Attributes:
        env_id: The env id.
        agent: The agent's name.
        seed: The reset seed.
        steps: Control steps taken.
        total_reward: Sum of rewards.
        outcome: success / collision_human / collision_obstacle / timeout.
        metrics: ``info["episode"]`` at the end.
        contexts: ``info["context"]`` at every step (reset included).
        frames: Animation frames (top-down beside camera) when recorded.
    """

    env_id: str
    agent: str
    seed: int
    steps: int
    total_reward: float
    outcome: str
    metrics: dict[str, float]
    contexts: list[str] = field(default_factory=list)
    frames: list[np.ndarray] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        """The record without frames, JSON-ready."""
        return {
            "env": self.env_id, "agent": self.agent, "seed": self.seed, "steps": self.steps,
            "total_reward": self.total_reward, "outcome": self.outcome, "metrics": self.metrics,
            "contexts_visited": list(dict.fromkeys(self.contexts)),
        }


def make_agent(name: str, env: gym.Env, seed: int) -> Any:
    """An agent by name (``random`` for now; the USAN and baseline agents join here)."""
    from usan_gym.agents import RandomAgent

    agents: dict[str, Callable[[], Any]] = {"random": lambda: RandomAgent(seed)}
    if name not in agents:
        raise ValueError(f"unknown agent {name!r}; available: {sorted(agents)}")
    return agents[name]()


def run_episode(env: gym.Env, agent: Any, env_id: str, agent_name: str, seed: int,
                record_frames: bool = False) -> EpisodeRecord:
    """Run one episode to its end (terminated or truncated).

    Args:
        env: A usan-gym env (made with ``render_mode="rgb_array"`` when frames are recorded).
        agent: Anything with ``predict(obs, state, episode_start, deterministic) -> (action, state)``.
        env_id: Name for the record.
        agent_name: Name for the record.
        seed: Reset seed.
        record_frames: Keep top-down + camera frames for an animation.
    """
    from usan_gym.envs.render import compose_side_by_side

    obs, info = env.reset(seed=seed)
    base = env.unwrapped
    contexts, frames = [info["context"]], []
    state, start, total, steps = None, True, 0.0, 0

    def grab() -> None:
        if record_frames:
            frames.append(compose_side_by_side(env.render(), base.robot_camera()))

    grab()
    while True:
        action, state = agent.predict(obs, state=state, episode_start=np.array([start]), deterministic=True)
        start = False
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        steps += 1
        contexts.append(info["context"])
        grab()
        if terminated or truncated:
            break
    return EpisodeRecord(env_id, agent_name, seed, steps, total, info["outcome"], info["episode"], contexts, frames)


def write_run(records: list[EpisodeRecord], out: Path, fps: float, video_format: str = "gif") -> list[Path]:
    """Write ``metrics.json`` and one animation per recorded episode into ``out``; return the paths."""
    from usan_gym.video import save_animation

    out.mkdir(parents=True, exist_ok=True)
    written = []
    metrics_path = out / "metrics.json"
    metrics_path.write_text(json.dumps({"episodes": [r.to_json() for r in records]}, indent=2))
    written.append(metrics_path)
    for r in records:
        if r.frames:
            name = f"{r.env_id.replace('/', '_')}_{r.agent}_seed{r.seed}.{video_format}"
            written.append(save_animation(r.frames, out / name, fps))
    return written
