"""Agents that act on usan-gym observations with an SB3-like ``predict`` interface."""

from usan_gym.agents.random_agent import RandomAgent

__all__ = ["RandomAgent"]
