"""A physical pendulum that strikes the Go1's trunk from its right: a bob on a massless rod hung from a universal joint.

Why a universal joint. A rigid rod on a revolute joint swings in one fixed plane: the robot walks
along +x through that plane, so while the bob presses on the trunk's side the trunk slides past
it and friction drags the bob (and the robot) backwards along x, which no plane-bound bob can
follow. A rope-like pendulum lets the bob move along the robot's path during the contact, as a real
hanging weight does: here a rigid, massless rod whose pivot turns about two axes (swing across the
walk, and along it), so the bob reaches every direction below the pivot but cannot spin about its
own rod. A ball joint, which also lets it spin, failed as a judge: the strike's friction spun the
bob about its rod at about 30 rad/s, and after the contact Drake's discrete step fed that spin into
the swing (the bob's energy, 2 J after the strike, doubled every 0.1 s without any contact) until
the rod looped over the pivot and the ball joint's angles reached their singularity. A rope's
twist is not what the protocol measures; the swing is. The rod has no collision geometry; the bob
collides with the robot only (not the ground, not the terrain boxes).

Geometry (defaults): rod 2.65 m from pivot to bob centre, released at rest 1.75 m to the side of
the pivot, so the bob falls h = L - sqrt(L^2 - 1.75^2) = 0.66 m and passes the bottom at
sqrt(2 g h) = 3.60 m/s. The pivot is placed when the bob is released, a quarter period (the exact
large-amplitude one) before the hit (``PendulumModel.pivot_for_strike``, from the trunk's pose at the hit):
the bob swings along the trunk's horizontal +y, and at the bottom of its swing its centre is level with
the trunk's centre of mass, along the walk and in height, and its leading surface 2 cm inside the trunk's right
face. That is where and along which the impulse protocol pushes (paloco_drake.systems.force_disturbance, at
the trunk's centre of mass along its horizontal +y), so the two protocols differ in the hit's physics, not its aim. A
hit a few centimetres behind the centre of mass yaws the walking robot by tenths of a radian (about 0.6
N m s of angular impulse for 12 N s at 5 cm), which LO, measured along a line fixed at the hit, then shows
as walking off the line. The bob's path at that height passes close to the right thighs: a robot that
stands low (trunk near 0.29 m) has its front-right thigh in the path in some phases of its gait, and there the
bob strikes the thigh first, from above, pressing the robot down (the evaluation's first_strike_trunk_impulse and
first_strike_vertical_impulse say, per trial, where it struck).

Contact. The bob's material is stiff (1e7 N/m point stiffness, in series with the robot's 2e5 N/m)
and has zero relaxation time of its own. Drake's SAP sums the two geometries' relaxation times,
so a hit dissipates as the robot's own contacts do (tau = 0.02 s), which makes it close to
perfectly inelastic: the delivered impulse is near the inelastic bound m_bob M / (m_bob + M) dv.
A real bottle or sandbag hitting a robot's shell is far from elastic, and the trunk's 0.02 s
is the one relaxation time this project has measured against MuJoCo (paloco_drake.scene).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import (
    CollisionFilterDeclaration,
    Cylinder,
    GeometryId,
    GeometrySet,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.multibody.tree import (
    Body,
    FixedOffsetFrame,
    ModelInstanceIndex,
    SpatialInertia,
    UnitInertia,
    UniversalJoint,
)
from pydrake.systems.framework import BasicVector, Context, InputPort, LeafSystem, OutputPort

from paloco_drake.models.go1 import constants
from paloco_drake.rotations import yaw_from_quaternion
from paloco_drake.scene import ContactParameters, Go1Model, TerrainModel, contact_properties

PARKED_PIVOT_W = np.array([0.0, 20.0, 3.0])
"""m; where the pendulum hangs, locked, before it is aimed (far from the robot)."""
GRAVITY = constants.STANDARD_GRAVITY
"""m/s^2; Drake's default gravity magnitude."""
PENDULUM_MASSES = (2.2, 4.6)
"""kg; the two bobs of the protocol."""
MAX_BOB_MASS = 20.0
"""kg; heavier bobs are refused (far beyond the protocol; the Go1 itself weighs 12.7 kg)."""


@dataclass(frozen=True)
class PendulumConfig:
    """The pendulum's geometry and the bob's contact material."""

    bob_mass: float = 2.2
    """kg."""
    rod_length: float = 2.65
    """m; pivot to the bob's centre."""
    release_offset: float = 1.75
    """m; horizontal distance of the bob's centre from below the pivot at release (the robot's right)."""
    bob_radius: float = 0.06
    """m; a sphere the size of a 1.5 l bottle's width."""
    bob_stiffness: float = 1.0e7
    """N/m; in series with the robot geometry's 2e5 N/m."""
    bob_relaxation_time: float = 0.0
    """s; added to the robot geometry's 0.02 s by SAP (module docstring)."""
    bob_friction: float = 0.3
    """Coulomb coefficient on the bob (combined with the robot's 1.0 as 2ab/(a+b))."""
    reach_before_bottom: float = 0.02
    """m; the bob's leading surface would pass this far inside the trunk's right face at the bottom of its swing."""

    def __post_init__(self) -> None:
        for name in ("bob_mass", "rod_length", "release_offset", "bob_radius", "bob_stiffness"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"pendulum {name} must be positive and finite, got {value}")
        if self.bob_mass > MAX_BOB_MASS:
            raise ValueError(f"a pendulum bob of {self.bob_mass} kg is beyond the {MAX_BOB_MASS} kg limit")
        if not self.release_offset < self.rod_length:
            raise ValueError(f"the release offset {self.release_offset} m must be shorter than the rod")

    @property
    def release_angle(self) -> float:
        """rad; the rod's angle from the vertical at release."""
        return float(np.arcsin(self.release_offset / self.rod_length))

    @property
    def drop_height(self) -> float:
        """m; the bob's fall from release to the bottom of the swing."""
        return float(self.rod_length * (1.0 - np.cos(self.release_angle)))

    @property
    def bottom_speed(self) -> float:
        """m/s; sqrt(2 g h), the bob's speed at the bottom of a frictionless swing."""
        return float(np.sqrt(2.0 * GRAVITY * self.drop_height))

    @property
    def quarter_period(self) -> float:
        """s from release at rest to the bottom: sqrt(L/g) K(sin(theta0/2)), by the arithmetic-geometric mean."""
        k = np.sin(0.5 * self.release_angle)
        a, b = 1.0, np.sqrt(1.0 - k * k)
        for _ in range(20):
            a, b = 0.5 * (a + b), np.sqrt(a * b)
        return float(np.sqrt(self.rod_length / GRAVITY) * np.pi / (2.0 * a))

    @property
    def bob_rotational_inertia(self) -> float:
        """kg m^2; a solid sphere's 2/5 m r^2 about any axis through its centre."""
        return 0.4 * self.bob_mass * self.bob_radius**2


@dataclass
class PendulumModel:
    """What add_pendulum added (before Finalize), with the pivot placement and the release."""

    config: PendulumConfig
    model_instance: ModelInstanceIndex
    bob: Body
    joint: UniversalJoint
    """The pivot: its first angle swings the rod across the walk, its second along it (add_pendulum)."""
    pivot_frame: FixedOffsetFrame
    bob_geometry_id: GeometryId

    def pivot_for_strike(
        self, X_WB_hit: RigidTransform, p_BoBcm_B: np.ndarray, trunk_half_width: float
    ) -> tuple[np.ndarray, float]:
        """(p_W_pivot m, swing_yaw rad) that bring the bob, at the bottom of its swing, to the trunk's centre of
        mass as seen from its right: level with it along the walk and in height, reach_before_bottom inside the
        trunk's right face (trunk_half_width m along -y_B from the trunk origin), swinging along the trunk's
        horizontal +y. X_WB_hit: the trunk's pose at the hit; p_BoBcm_B: its centre of mass in the trunk frame."""
        config = self.config
        swing_yaw = float(yaw_from_quaternion(X_WB_hit.rotation().ToQuaternion().wxyz()))
        y_horizontal_W = np.array([-np.sin(swing_yaw), np.cos(swing_yaw), 0.0])
        p_WBcm = X_WB_hit.multiply(np.asarray(p_BoBcm_B, dtype=float))
        # The right face's lateral place relative to the centre of mass (which sits off the trunk's mid-plane).
        face_lateral = float((X_WB_hit.translation() - p_WBcm) @ y_horizontal_W) - trunk_half_width
        p_W_bottom = p_WBcm + y_horizontal_W * (face_lateral - config.bob_radius + config.reach_before_bottom)
        return p_W_bottom + np.array([0.0, 0.0, config.rod_length]), swing_yaw

    def hold(
        self, plant: MultibodyPlant, plant_context: Context, p_W_pivot: np.ndarray, swing_yaw: float = 0.0
    ) -> None:
        """Places the pivot at p_W_pivot, its swing plane turned swing_yaw (rad) about world z (0: the bob swings
        along world +y), and holds the bob at rest at its release pose (joint locked)."""
        R_WP = RotationMatrix.MakeZRotation(swing_yaw)
        self.pivot_frame.SetPoseInParentFrame(plant_context, RigidTransform(R_WP, np.asarray(p_W_pivot, dtype=float)))
        # The rod runs along the pivot frame's -z turned by R_x(a) R_y(b) for the joint's angles (a, b): at
        # (-theta0, 0) the bob hangs theta0 from the vertical towards the pivot frame's -y (the robot's right).
        self.joint.set_angles(plant_context, np.array([-self.config.release_angle, 0.0]))
        self.joint.set_angular_rates(plant_context, np.zeros(2))
        self.joint.Lock(plant_context)

    def release(self, plant_context: Context) -> None:
        self.joint.Unlock(plant_context)


def add_pendulum(
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    config: PendulumConfig,
    go1: Go1Model | None,
    terrain: TerrainModel | None,
    contact: ContactParameters | None = None,
) -> PendulumModel:
    """Adds the pendulum to a plant that is not finalized; its bob collides with the Go1's geometries only."""
    contact = contact if contact is not None else ContactParameters()
    instance = plant.AddModelInstance("pendulum")
    inertia = SpatialInertia(
        config.bob_mass, np.zeros(3), UnitInertia.SolidSphere(config.bob_radius)
    )  # the rod is massless
    bob = plant.AddRigidBody("bob", instance, inertia)
    # The pivot frame F: z_F up, x_F along the walk, y_F the swing's direction (PendulumModel.hold turns it about
    # world z by the swing's yaw). The joint turns the rod's frame M about x_F (the swing across the walk), then
    # about y_M (the bob's sway along the walk); neither can spin the bob about its rod, and the two axes stay
    # perpendicular, so the joint has no singular configuration.
    pivot = plant.AddFrame(FixedOffsetFrame("pivot", plant.world_frame(), RigidTransform(PARKED_PIVOT_W)))
    # M sits at the pivot, rod_length above the bob's centre along M's z.
    rod_top = plant.AddFrame(
        FixedOffsetFrame("rod_top", bob.body_frame(), RigidTransform([0.0, 0.0, config.rod_length]))
    )
    joint = plant.AddJoint(UniversalJoint("pivot_joint", pivot, rod_top))
    bob_material = ContactParameters(
        point_contact_stiffness=config.bob_stiffness,
        relaxation_time=config.bob_relaxation_time,
        hunt_crossley_dissipation=contact.hunt_crossley_dissipation,
        robot_friction=config.bob_friction,
    )
    bob_id = plant.RegisterCollisionGeometry(
        bob, RigidTransform(), Sphere(config.bob_radius), "bob", contact_properties(bob_material, config.bob_friction)
    )
    plant.RegisterVisualGeometry(bob, RigidTransform(), Sphere(config.bob_radius), "bob_visual", [0.8, 0.2, 0.2, 1.0])
    rod_pose = RigidTransform([0.0, 0.0, 0.5 * config.rod_length])
    plant.RegisterVisualGeometry(bob, rod_pose, Cylinder(0.005, config.rod_length), "rod_visual", [0.3, 0.3, 0.3, 1.0])
    if terrain is not None:
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(GeometrySet(bob_id), GeometrySet(list(terrain.geometry_ids)))
        )
    return PendulumModel(config, instance, bob, joint, pivot, bob_id)


class ContactForceMeter(LeafSystem):
    """The total contact force that the geometries of set A exert on those of set B, from the contact results.

    .. pydrake_system::
        name: ContactForceMeter
        input_ports:
        - contact_results    # the plant's ContactResults
        output_ports:
        - force_on_B_W       # N, world frame, summed over the A-B contact points
    """

    def __init__(self, geometries_A: tuple[GeometryId, ...], geometries_B: tuple[GeometryId, ...]):
        super().__init__()
        self._A, self._B = frozenset(geometries_A), frozenset(geometries_B)
        self._contact_results = self.DeclareAbstractInputPort("contact_results", AbstractValue.Make(ContactResults()))
        self._force = self.DeclareVectorOutputPort("force_on_B_W", 3, self._calc_force)

    def get_contact_results_input_port(self) -> InputPort:
        return self._contact_results

    def get_force_on_B_W_output_port(self) -> OutputPort:
        return self._force

    def _calc_force(self, context: Context, output: BasicVector) -> None:
        results: ContactResults = self._contact_results.Eval(context)
        force = np.zeros(3)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            pair = info.point_pair()
            # contact_force() is the force on the body of geometry B of the pair.
            if pair.id_A in self._A and pair.id_B in self._B:
                force += info.contact_force()
            elif pair.id_B in self._A and pair.id_A in self._B:
                force -= info.contact_force()
        output.SetFromVector(force)


class BodyMotion(LeafSystem):
    """A body's centre-of-mass position and velocity and its angular velocity, from the plant's body outputs.

    .. pydrake_system::
        name: BodyMotion
        input_ports:
        - body_poses                 # the plant's body poses
        - body_spatial_velocities    # the plant's body spatial velocities
        output_ports:
        - motion                     # [p_WBcm (m), v_WBcm_W (m/s), w_WB_W (rad/s)]
    """

    def __init__(self, body: Body):
        super().__init__()
        self._body_index = int(body.index())
        self._p_BoBcm_B = np.asarray(body.default_com())
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()])
        )
        self._motion = self.DeclareVectorOutputPort("motion", 9, self._calc_motion)

    def get_body_poses_input_port(self) -> InputPort:
        return self._poses

    def get_body_spatial_velocities_input_port(self) -> InputPort:
        return self._velocities

    def get_motion_output_port(self) -> OutputPort:
        return self._motion

    def _calc_motion(self, context: Context, output: BasicVector) -> None:
        X_WB = self._poses.Eval(context)[self._body_index]
        V_WB = self._velocities.Eval(context)[self._body_index]
        p_BoBcm_W = X_WB.rotation().multiply(self._p_BoBcm_B)
        V_WBcm = V_WB.Shift(p_BoBcm_W)
        output.SetFromVector(
            np.concatenate([X_WB.multiply(self._p_BoBcm_B), V_WBcm.translational(), V_WB.rotational()])
        )


def bob_energy(config: PendulumConfig, motion: np.ndarray, pivot_height: float) -> np.ndarray:
    """J; the bob's kinetic plus potential energy (zero at the swing's bottom), from BodyMotion samples (..., 9)."""
    motion = np.asarray(motion)
    kinetic = 0.5 * config.bob_mass * np.sum(motion[..., 3:6] ** 2, axis=-1)
    kinetic = kinetic + 0.5 * config.bob_rotational_inertia * np.sum(motion[..., 6:9] ** 2, axis=-1)
    potential = config.bob_mass * GRAVITY * (motion[..., 2] - (pivot_height - config.rod_length))
    return kinetic + potential
