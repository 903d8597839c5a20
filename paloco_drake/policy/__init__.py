"""Torch policy modules (torch only: importable without pydrake or mujoco)."""

from paloco_drake.policy.default_pose import DefaultPosePolicy

__all__ = ["DefaultPosePolicy"]
