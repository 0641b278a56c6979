"""The simulator and the one Gymnasium environment (see ``SocialNavEnv``)."""

from usan_gym.envs.social_nav_env import SocialNavEnv

__all__ = ["SocialNavEnv"]
