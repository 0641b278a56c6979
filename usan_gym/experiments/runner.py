"""Run episodes of an agent in an env and record metrics and an animation."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from usan_gym import agents
from usan_gym.agent import Agent, SensorSpec
from usan_gym.agents import DwaAgent, RandomAgent, UsanAgent
from usan_gym.envs.render import TopDownPicture
from usan_gym.experiments.animation import FrameRecorder, planner_horizon
from usan_gym.experiments.video import save_animation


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
        metrics: ``info["episode_metrics"]`` at the end.
        contexts: ``info["context"]`` at every step (reset included).
        frames: Animation frames (usan_gym.experiments.animation) when recorded.
        trace: Per-step records of the agent's decisions (the steps whose ``step_trace()`` is not empty)
            with the true context beside them.
        path: (T, 2) robot positions [m].
        final_view: The scene at the end without the robot and its path, with its extent, when asked
            for (the trajectory figures draw the paths over it).
        wall_s: Wall-clock seconds of the episode.
        reward_terms: Each reward term summed over the episode (``info["rewards"]``; the terms add up to
            ``total_reward`` up to rounding).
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
    trace: list[dict[str, Any]] = field(default_factory=list)
    path: np.ndarray | None = None
    final_view: TopDownPicture | None = None
    wall_s: float = 0.0
    reward_terms: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The record without frames, JSON-ready."""
        return {
            "env": self.env_id, "agent": self.agent, "seed": self.seed, "steps": self.steps,
            "total_reward": self.total_reward, "reward_terms": self.reward_terms, "outcome": self.outcome,
            "metrics": self.metrics, "contexts_visited": list(dict.fromkeys(self.contexts)),
        }


def _sensors(env: gym.Env) -> SensorSpec:
    """The sensor geometry of the env's robot, from its scenario."""
    return SensorSpec.from_scenario(env.unwrapped.scenario)


def usan_agent(env: gym.Env, seed: int, **kwargs: Any) -> Agent:
    """The USAN agent (shipped CNN and SVM) for the env's robot; ``kwargs`` pick an ablation or a ``config``."""
    return UsanAgent.pretrained(limits=env.unwrapped.limits, sensors=_sensors(env), **kwargs)


def _dwa(env: gym.Env, seed: int) -> Agent:
    """The DWA baseline for the env's robot."""
    return DwaAgent(env.unwrapped.limits, _sensors(env))


def _random(env: gym.Env, seed: int) -> Agent:
    """The random policy, seeded."""
    return RandomAgent(seed)


def _sb3(algo: str) -> Callable[[gym.Env, int], Agent]:
    """Factory of the shipped SB3 policy of ``algo`` for the env (its own, else the mixed-context one)."""

    def factory(env: gym.Env, seed: int) -> Agent:
        # agents.Sb3Agent loads on first use: stable-baselines3 and torch cost about a second to import
        env_id = env.spec.id if env.spec is not None else agents.MIXED_ENV_ID
        return agents.Sb3Agent.pretrained(algo, env_id, seed=seed)

    return factory


#: Agent name -> factory(env, seed). The ``usan_*`` variants are the ablations (docs/architecture.md, "Baselines").
AGENT_FACTORIES: dict[str, Callable[[gym.Env, int], Agent]] = {
    "usan": usan_agent,
    "usan_oracle": lambda env, seed: usan_agent(env, seed, context_source="oracle"),
    "usan_weighted_sum": lambda env, seed: usan_agent(env, seed, method="weighted_sum"),
    "usan_all_objectives": lambda env, seed: usan_agent(env, seed, selection="all_objectives"),
    "usan_no_social": lambda env, seed: usan_agent(env, seed, selection="no_social"),
    "usan_fixed_context": lambda env, seed: usan_agent(env, seed, selection="fixed"),
    "usan_shuffled_context": lambda env, seed: usan_agent(env, seed, selection="shuffled"),
    "usan_no_route": lambda env, seed: usan_agent(env, seed, social_detours=False),
    # The planner baselines go for USAN's join goal in JoinGroup / JoinQueue; dwa_literal_goal for the literal goal.
    "dwa": lambda env, seed: DwaAgent(env.unwrapped.limits, _sensors(env), agents.JoinGoal()),
    "dwa_literal_goal": _dwa,
    "ros_dwa": lambda env, seed: agents.RosDwaAgent(env.unwrapped.limits, _sensors(env), agents.JoinGoal()),
    "social_dwa": lambda env, seed: agents.RosDwaAgent(env.unwrapped.limits, _sensors(env), agents.JoinGoal(),
                                                       agents.SOCIAL_LAYERS),
    "ppo": _sb3("ppo"),
    # PPO that observes USAN's perceived social goal (usan_gym.agents.social_goal_feature).
    "ppo_social_goal": lambda env, seed: agents.Sb3Agent.pretrained("ppo", seed=seed, name="ppo_social_goal",
                                                                    dt=_sensors(env).dt),
    "sac": _sb3("sac"),
    "random": _random,
    # Reference policies of the reward audit (usan_gym.experiments.reward_audit).
    "stand_still": lambda env, seed: agents.StandStillAgent(env.unwrapped.limits),
    "goal_seeker": lambda env, seed: agents.GoalSeekingAgent(env.unwrapped.limits),
}

#: What ``usan-gym evaluate`` and ``usan-gym report`` run by default: USAN, its ablations, the baselines.
DEFAULT_AGENTS: tuple[str, ...] = ("usan", "usan_oracle", "usan_weighted_sum", "usan_all_objectives",
                                   "usan_no_social", "usan_fixed_context", "usan_shuffled_context", "usan_no_route",
                                   "dwa", "dwa_literal_goal", "ros_dwa", "social_dwa", "ppo", "ppo_social_goal",
                                   "sac")


#: The envs the social-goal PPO was trained on (the mixed env's two join scenarios).
SOCIAL_GOAL_POLICY_ENVS: tuple[str, ...] = ("usan/JoinGroup-v0", "usan/JoinQueue-v0")


def applies(name: str, env_id: str) -> bool:
    """Whether agent ``name`` has a row in ``env_id``: an RL policy only where it was trained.

    ``ppo`` / ``sac`` run the policy trained on that env, else the mixed-context one; an env with
    neither gets no row (a policy trained on another env is never presented as that env's row).
    ``ppo_social_goal`` runs in the join tasks it was trained on. Every other agent runs everywhere.
    """
    if name in ("ppo", "sac"):
        trained = agents.Sb3Agent.shipped()[name]
        return env_id in trained or agents.MIXED_ENV_ID in trained
    if name == "ppo_social_goal":
        return env_id in SOCIAL_GOAL_POLICY_ENVS
    return True


def make_agent(name: str, env: gym.Env, seed: int) -> Agent:
    """An agent by name (see :data:`AGENT_FACTORIES`), built for ``env``'s robot (limits and sensors)."""
    if name not in AGENT_FACTORIES:
        raise ValueError(f"unknown agent {name!r}; available: {sorted(AGENT_FACTORIES)}")
    return AGENT_FACTORIES[name](env, seed)


def run_episode(env: gym.Env, agent: Agent, env_id: str, agent_name: str, seed: int,
                record_frames: bool = False, final_view: bool = False) -> EpisodeRecord:
    """Run one episode to its end (terminated or truncated).

    Agents see observations only. The protocol's hooks: ``reset()`` before the episode,
    ``observe_info(info)`` with each step's ``info`` (only the oracle-context ablation uses it) and
    ``step_trace()`` after each decision (kept when not empty).

    Args:
        env: A usan-gym env (any render mode: frames and views are drawn on request).
        agent: The :class:`~usan_gym.agent.Agent`.
        env_id: Name for the record.
        agent_name: Name for the record.
        seed: Reset seed.
        record_frames: Keep animation frames, one per state, each showing the decision taken in it.
        final_view: Keep the scene at the end (no robot, no path) for trajectory plots.
    """
    started = time.perf_counter()
    obs, info = env.reset(seed=seed)
    base = env.unwrapped
    agent.reset()
    contexts, frames, trace = [info["context"]], [], []
    path = [base.state.robot_pose[:2].copy()]
    state, start, total, steps = None, True, 0.0, 0
    terms: dict[str, float] = {}
    recorder = FrameRecorder(env, f"{agent_name} on {env_id}, seed {seed}", planner_horizon(agent)) \
        if record_frames else None
    while True:
        agent.observe_info(info)
        action, state = agent.predict(obs, state=state, episode_start=np.array([start]), deterministic=True)
        decision = agent.step_trace()
        if decision:
            trace.append({"t": steps * base.dt, "context": info["context"],
                          "visual_context": info["visual_context"], **decision})
        if recorder is not None:
            frames.append(recorder.frame(obs, info, decision, action))
        start = False
        obs, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        for term, value in info["rewards"].items():
            terms[term] = terms.get(term, 0.0) + float(value)
        steps += 1
        contexts.append(info["context"])
        path.append(base.state.robot_pose[:2].copy())
        if terminated or truncated:
            break
    if recorder is not None:
        frames.append(recorder.frame(obs, info))
    view = base.scene_picture() if final_view else None
    return EpisodeRecord(env_id, agent_name, seed, steps, total, info["outcome"], info["episode_metrics"], contexts,
                         frames, trace, np.asarray(path), view, time.perf_counter() - started, terms)


def write_run(records: list[EpisodeRecord], out: Path, fps: float, video_format: str = "gif",
              scenario_overrides: Mapping[str, Any] | None = None) -> list[Path]:
    """Write ``metrics.json`` and one animation per recorded episode into ``out``; return the paths.

    ``scenario_overrides`` (the scene variant the episodes ran in, if any) is recorded in ``metrics.json``.
    """
    out.mkdir(parents=True, exist_ok=True)
    written = []
    metrics_path = out / "metrics.json"
    content: dict[str, Any] = {"episodes": [r.to_json() for r in records]}
    if scenario_overrides:
        content["scenario_overrides"] = dict(scenario_overrides)
    metrics_path.write_text(json.dumps(content, indent=2))
    written.append(metrics_path)
    for r in records:
        if r.frames:
            name = f"{r.env_id.replace('/', '_')}_{r.agent}_seed{r.seed}.{video_format}"
            written.append(save_animation(r.frames, out / name, fps))
    return written
