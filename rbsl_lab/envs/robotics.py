"""Importing Gymnasium-Robotics quietly.

``gymnasium_robotics`` prints a notice about its Adroit hand tasks to stderr on every import;
it does not concern the Fetch tasks, so rbsl_lab drops that notice before importing.
"""

from __future__ import annotations

from types import ModuleType


def import_gymnasium_robotics() -> ModuleType:
    """Import and return ``gymnasium_robotics`` without its Adroit notice on stderr."""
    import farama_notifications

    farama_notifications.notifications.pop("gymnasium_robotics", None)
    import gymnasium_robotics

    module: ModuleType = gymnasium_robotics
    return module


def register_plain_fetch() -> None:
    """Register the stock Gymnasium-Robotics tasks (``FetchPush-v4`` etc.) with Gymnasium."""
    import gymnasium as gym

    gym.register_envs(import_gymnasium_robotics())
