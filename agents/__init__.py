"""Agents that act on usan-gym observations: each is a :class:`usan_gym.agent.Agent` (SB3's ``predict``).

Names load on first use, so that ``import usan_gym.agents`` stays light (torch only when the CNN is used).
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS: dict[str, str] = {
    "RandomAgent": "usan_gym.agents.random_agent",
    "StandStillAgent": "usan_gym.agents.reference",
    "GoalSeekingAgent": "usan_gym.agents.reference",
    "FormationClassifier": "usan_gym.agents.formation",
    "group_people": "usan_gym.agents.formation",
    "circularity": "usan_gym.agents.formation",
    "linearity": "usan_gym.agents.formation",
    "ObjectTracker": "usan_gym.agents.localization",
    "localize_objects": "usan_gym.agents.localization",
    "ObjectiveSelector": "usan_gym.agents.selector",
    "UsanAgent": "usan_gym.agents.usan_agent",
    "DwaAgent": "usan_gym.agents.dwa",
    "JoinGoal": "usan_gym.agents.dwa",
    "LiteralGoal": "usan_gym.agents.dwa",
    "RosDwaAgent": "usan_gym.agents.ros_dwa",
    "Costmap": "usan_gym.agents.costmap",
    "plan_path": "usan_gym.agents.navfn",
    "SOCIAL_LAYERS": "usan_gym.agents.social_layers",
    "TrajectoryPlanner": "usan_gym.agents.planner",
    "PlanRecord": "usan_gym.agents.planner",
    "Scene": "usan_gym.agents.scene",
    "PerceivedGroup": "usan_gym.agents.scene",
    "CorridorEstimate": "usan_gym.agents.scene",
    "Perception": "usan_gym.agents.perception",
    "Percept": "usan_gym.agents.perception",
    "SocialGoalFilter": "usan_gym.agents.social_goals",
    "RouteStage": "usan_gym.agents.route",
    "UsanConfig": "usan_gym.agents.usan_config",
    "OBJECTIVES": "usan_gym.agents.objectives",
    "paccet_scores": "usan_gym.agents.paccet",
    "pareto_front_mask": "usan_gym.agents.paccet",
    "weighted_sum_scores": "usan_gym.agents.paccet",
    "group_join_pose": "usan_gym.agents.social_goals",
    "queue_join_point": "usan_gym.agents.social_goals",
    "ContextClassifier": "usan_gym.agents.context_cnn",
    "Sb3Agent": "usan_gym.agents.sb3",
    "MIXED_ENV_ID": "usan_gym.agents.sb3",
    "load_selector_config": "usan_gym.agents.selector",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'usan_gym.agents' has no attribute {name!r}")
