"""Drake LeafSystems of the evaluation diagram, one per module."""

from paloco_drake.systems.foot_contact_sensor import FootContactSensor
from paloco_drake.systems.force_disturbance import ForceDisturbance
from paloco_drake.systems.heading_hold import HeadingHold
from paloco_drake.systems.observation_history import ObservationHistory
from paloco_drake.systems.pd_controller import PdController, PlantPdTarget, PrimitivePdController
from paloco_drake.systems.proprioceptive_observation import ProprioceptiveObservation
from paloco_drake.systems.torch_policy import TorchPolicy
from paloco_drake.systems.velocity_command_source import VelocityCommandSource

__all__ = [
    "FootContactSensor",
    "ForceDisturbance",
    "HeadingHold",
    "ObservationHistory",
    "PdController",
    "PlantPdTarget",
    "PrimitivePdController",
    "ProprioceptiveObservation",
    "TorchPolicy",
    "VelocityCommandSource",
]
