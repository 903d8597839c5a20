"""Torch policy modules (torch only: importable without pydrake or mujoco)."""

from paloco_drake.policy.default_pose import DefaultPosePolicy
from paloco_drake.policy.history_mlp import HistoryMlpPolicy

__all__ = ["DefaultPosePolicy", "HistoryMlpPolicy"]
