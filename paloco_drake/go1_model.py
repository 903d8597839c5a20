"""A Go1 model file a lab brings (URDF, SDF or MJCF), loaded into a Drake plant and found by the Go1's names.

``add_go1(plant, scene_graph, model_file=Go1ModelFile(PATH))`` (paloco_drake.scene) loads the file through
``load_go1_model`` and finds its parts with ``find_go1_parts``; the project's own ``go1.xml`` goes through the same
two steps. What the file must hold, and what is adapted:

- Joints: the 12 revolute joints named with a leg prefix (FR, FL, RR, RL) and hip, thigh or calf (or knee) as
  words of the name (``FR_calf_joint``, ``leg_FR_calf``; case does not matter), each leg a chain trunk -> hip ->
  thigh -> calf. The trunk is the hip joints' parent body; it floats (or is welded, without offset, to a body
  that floats, as Unitree's URDF welds ``trunk`` to ``base``).
- Feet: per leg a sphere collision geometry, the most distal one (farthest from the calf joint) of the calf and
  the bodies welded to it (Unitree's URDF has a foot link), or the one named in ``feet`` ({"FR": NAME, ...}).
  A foot that is not a sphere is refused with what to give instead. Other collision geometry (boxes, cylinders,
  capsules, meshes, which Drake's point contact takes as their convex hulls) is kept; every robot geometry gets
  the project's contact material (paloco_drake.scene), the robot does not collide with itself.
- Actuators: always the project's: one torque actuator per joint in the project's joint order with the project's
  torque limits (paloco_drake.models.go1.constants); a file's own actuators on those joints (an MJCF position
  servo, a URDF transmission) are replaced, keeping their rotor inertia and gear ratio (MJCF armature), and
  joints without one get one. The PD, the observation and the action mapping are the project's.
- Joint damping: the file's is kept (``joint_damping="zero"`` removes it); a scenario's ``joint_damping`` replaces
  it for a run.
- Mesh files: a mesh file that cannot be found is an error naming it, unless ``missing_meshes="drop"`` leaves the
  geometries that use it out (MJCF and URDF; MuJoCo Menagerie's Go1 ships its visual meshes in a folder of their
  own).

Each adaptation is said in ``Go1Parts.notes`` (simulate prints them). A file that cannot be a Go1 is a
``Go1ModelError`` whose one line names what is missing.
"""

from __future__ import annotations

import re
import tempfile
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import (
    Box,
    Capsule,
    Convex,
    Cylinder,
    Ellipsoid,
    GeometryId,
    Mesh,
    Role,
    SceneGraph,
    Shape,
    Sphere,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import Body, Joint, ModelInstanceIndex

from paloco_drake.models.go1 import constants

__all__ = [
    "Go1ModelError",
    "Go1ModelFile",
    "Go1Parts",
    "MISSING_MESH_CHOICES",
    "JOINT_DAMPING_CHOICES",
    "check_go1_model",
    "find_go1_parts",
    "load_go1_model",
    "set_go1_actuators",
    "set_go1_joint_damping",
]

MODEL_SUFFIXES = {".urdf": "urdf", ".sdf": "sdf", ".xml": "mjcf", ".mjcf": "mjcf"}
MISSING_MESH_CHOICES = ("refuse", "drop")
JOINT_DAMPING_CHOICES = ("file", "zero")
KIND_WORDS = {"hip": ("hip",), "thigh": ("thigh",), "calf": ("calf", "knee")}
"""The words that name each joint kind of a leg (Menagerie's classes call the calf joint the knee)."""
WELD_TOLERANCE = 1e-9
"""m and rad; a weld from the floating body to the trunk must be the identity within this."""


class Go1ModelError(ValueError):
    """A model file that cannot be loaded as a Go1; the message is one line that names what is missing."""


@dataclass(frozen=True)
class Go1ModelFile:
    """A Go1 model file and how to read it (module docstring)."""

    path: Path
    feet: tuple[tuple[str, str], ...] = ()
    """(leg, collision geometry name) pairs naming foot spheres, e.g. (("FR", "FR_foot"),); legs left out are found."""
    package_paths: tuple[tuple[str, str], ...] = ()
    """(package name, folder) pairs for a URDF's package:// mesh paths."""
    missing_meshes: str = "refuse"
    """One of MISSING_MESH_CHOICES: a mesh file that cannot be found is an error, or its geometries are left out."""
    joint_damping: str = "file"
    """One of JOINT_DAMPING_CHOICES: keep the file's joint damping, or set it to zero."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", Path(self.path))
        if self.missing_meshes not in MISSING_MESH_CHOICES:
            raise Go1ModelError(f"missing_meshes must be one of {MISSING_MESH_CHOICES}, got {self.missing_meshes!r}")
        if self.joint_damping not in JOINT_DAMPING_CHOICES:
            raise Go1ModelError(f"joint_damping must be one of {JOINT_DAMPING_CHOICES}, got {self.joint_damping!r}")
        for leg, _ in self.feet:
            if leg not in constants.LEG_NAMES:
                raise Go1ModelError(f"a foot is named for leg {leg!r}; the legs are {', '.join(constants.LEG_NAMES)}")

    @staticmethod
    def with_feet(path: str | Path, feet: Mapping[str, str] | None = None, **options) -> Go1ModelFile:
        return Go1ModelFile(Path(path), tuple(sorted((feet or {}).items())), **options)

    @property
    def format(self) -> str:
        return MODEL_SUFFIXES.get(self.path.suffix.lower(), "unknown")


@dataclass
class Go1Parts:
    """What find_go1_parts found in a parsed (not finalized) Go1, in the project's order."""

    joints: tuple[Joint, ...]
    """The 12 joints, constants.JOINT_NAMES order."""
    trunk: Body
    """The hip joints' parent body (forces act at its centre of mass)."""
    floating_body: Body
    """The body that floats: the trunk, or a body welded to it without offset."""
    thighs: tuple[Body, ...]
    calves: tuple[Body, ...]
    foot_geometry_ids: tuple[GeometryId, ...]
    p_CalfFoot_Calf: np.ndarray
    """m; (4, 3) foot sphere centres in their calf frames, leg order."""
    foot_radii: np.ndarray
    """m; (4,)."""
    trunk_geometry_ids: tuple[GeometryId, ...]
    thigh_geometry_ids: tuple[tuple[GeometryId, ...], ...]
    """Per leg, the thigh's collision geometries."""
    calf_geometry_ids: tuple[tuple[GeometryId, ...], ...]
    """Per leg, the calf's collision geometries (and those of bodies welded to it), the foot left out."""
    trunk_half_width: float
    """m; how far the trunk's collision geometry reaches along -y of the trunk frame (its right side)."""
    notes: list[str]


def _words(name: str) -> set[str]:
    return {word for word in re.split(r"[^a-z0-9]+", name.lower()) if word}


def _mesh_references_mjcf(root: ElementTree.Element, folder: Path) -> list[tuple[ElementTree.Element, Path]]:
    compiler = root.find("compiler")
    mesh_folder = folder
    if compiler is not None:
        mesh_folder = folder / (compiler.get("meshdir") or compiler.get("assetdir") or "")
    return [(mesh, mesh_folder / mesh.get("file")) for mesh in root.iter("mesh") if mesh.get("file")]


def _urdf_mesh_path(filename: str, folder: Path, package_paths: dict[str, str]) -> Path | None:
    """The file of a URDF mesh filename (None: a package:// name that package_paths does not give)."""
    if filename.startswith("package://"):
        package, _, rest = filename.removeprefix("package://").partition("/")
        return Path(package_paths[package]) / rest if package in package_paths else None
    return Path(filename.removeprefix("file://")) if filename.startswith("file://") else folder / filename


def _adapted_text(model_file: Go1ModelFile, notes: list[str]) -> str | None:
    """The file's text with the geometries of missing meshes left out (missing_meshes="drop") and the remaining
    mesh paths made absolute; None when the file can be parsed as it is. Raises Go1ModelError for a missing mesh
    under missing_meshes="refuse"."""
    if model_file.format not in ("mjcf", "urdf"):
        return None
    try:
        root = ElementTree.parse(model_file.path).getroot()
    except ElementTree.ParseError as error:
        raise Go1ModelError(f"{model_file.path} is not readable XML ({error})") from None
    folder = model_file.path.resolve().parent
    packages = dict(model_file.package_paths)
    missing: list[str] = []
    if model_file.format == "mjcf":
        if root.tag != "mujoco":
            raise Go1ModelError(
                f"{model_file.path} is not an MJCF file (its root element is <{root.tag}>, not <mujoco>)"
            )
        references = _mesh_references_mjcf(root, folder)
        missing_assets = {
            mesh.get("name") or Path(mesh.get("file")).stem for mesh, path in references if not path.is_file()
        }
        missing = sorted(str(path) for _, path in references if not path.is_file())
        if not missing:
            return None
        if model_file.missing_meshes == "refuse":
            raise Go1ModelError(
                f"mesh file {missing[0]} (and {len(missing) - 1} more) not found: put the meshes there, or leave "
                "their geometries out with missing_meshes='drop' (--go1-missing-meshes drop)"
                if len(missing) > 1
                else f"mesh file {missing[0]} not found: put it there, or leave its geometries out with "
                "missing_meshes='drop' (--go1-missing-meshes drop)"
            )
        dropped = 0
        for parent in root.iter():
            for child in list(parent):
                if child.tag == "mesh" and child.get("file") and parent.tag == "asset":
                    name = child.get("name") or Path(child.get("file")).stem
                    if name in missing_assets:
                        parent.remove(child)
                elif child.tag == "geom" and child.get("mesh") in missing_assets:
                    parent.remove(child)
                    dropped += 1
        for mesh, path in _mesh_references_mjcf(root, folder):
            mesh.set("file", str(path.resolve()))
        compiler = root.find("compiler")
        if compiler is not None:
            compiler.attrib.pop("meshdir", None)
            compiler.attrib.pop("assetdir", None)
        notes.append(
            f"left out {dropped} geometries whose mesh files are missing ({', '.join(Path(m).name for m in missing)})"
        )
        return ElementTree.tostring(root, encoding="unicode")
    if root.tag != "robot":
        raise Go1ModelError(f"{model_file.path} is not a URDF file (its root element is <{root.tag}>, not <robot>)")
    dropped = 0
    for link in root.iter("link"):
        for element in [*link.findall("visual"), *link.findall("collision")]:
            mesh = element.find("geometry/mesh")
            if mesh is None or not mesh.get("filename"):
                continue
            path = _urdf_mesh_path(mesh.get("filename"), folder, packages)
            if path is not None and path.is_file():
                mesh.set("filename", str(path.resolve()))
                continue
            missing.append(mesh.get("filename") if path is None else str(path))
            if model_file.missing_meshes == "refuse":
                hint = " (give its package's folder, --go1-package NAME=FOLDER)" if path is None else ""
                raise Go1ModelError(
                    f"mesh file {missing[-1]} of link {link.get('name')!r} not found{hint}: put it there, or leave "
                    "its geometry out with missing_meshes='drop' (--go1-missing-meshes drop)"
                )
            link.remove(element)
            dropped += 1
    if dropped:
        notes.append(f"left out {dropped} geometries whose mesh files are missing ({', '.join(sorted(set(missing)))})")
    return ElementTree.tostring(root, encoding="unicode")


def _unsimulated_friction(model_file: Go1ModelFile) -> list[str]:
    """A note when the file gives its joints dry friction, which Drake's joints do not have (and it ignores)."""
    if model_file.format not in ("mjcf", "urdf"):
        return []
    root = ElementTree.parse(model_file.path).getroot()
    if model_file.format == "mjcf":
        values = {float(joint.get("frictionloss")) for joint in root.iter("joint") if joint.get("frictionloss")}
    else:
        values = {float(item.get("friction")) for item in root.iter("dynamics") if item.get("friction")}
    values.discard(0.0)
    if not values:
        return []
    return [
        f"the file's dry joint friction ({', '.join(f'{v:g}' for v in sorted(values))} N m) is not simulated: Drake's "
        "joints have none"
    ]


def load_go1_model(
    plant: MultibodyPlant, model_file: Go1ModelFile | None = None, model_name: str | None = None
) -> tuple[ModelInstanceIndex, list[str]]:
    """Parses the project's go1.xml (model_file None) or the given file into `plant`; (instance, notes)."""
    parser = Parser(plant)
    if model_name is not None:
        parser.SetAutoRenaming(True)
    notes: list[str] = []
    if model_file is None:
        instances = parser.AddModels(str(constants.go1_mjcf_path()))
    else:
        if not model_file.path.is_file():
            raise Go1ModelError(f"the Go1 model file {str(model_file.path)!r} does not exist")
        if model_file.format == "unknown":
            raise Go1ModelError(
                f"{model_file.path.name}: a Go1 model is a .urdf, .sdf or MJCF .xml file, "
                f"not {model_file.path.suffix!r}"
            )
        for package, folder in model_file.package_paths:
            parser.package_map().Add(package, str(Path(folder).resolve()))
        text = _adapted_text(model_file, notes)
        notes += _unsimulated_friction(model_file)
        try:
            if text is None:
                instances = parser.AddModels(str(model_file.path))
            elif model_file.format == "mjcf":
                instances = parser.AddModelsFromString(text, "xml")
            else:
                # Drake resolves a URDF's relative paths against the file it reads: write the adapted text where
                # the mesh paths (now absolute) do not matter.
                with tempfile.TemporaryDirectory(prefix="go1_model_") as folder:
                    adapted = Path(folder) / model_file.path.name
                    adapted.write_text(text)
                    instances = parser.AddModels(str(adapted))
        except RuntimeError as error:
            first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            raise Go1ModelError(f"Drake could not parse {model_file.path.name}: {first}") from None
    if len(instances) != 1:
        raise Go1ModelError(f"a Go1 model file holds one model, this one {len(instances)}")
    (model_instance,) = instances
    if model_name is not None:
        plant.RenameModelInstance(model_instance, model_name)
    return model_instance, notes


def _support(shape: Shape, X_BG: RigidTransform, direction_B: np.ndarray) -> float:
    """max over the shape's points p (body frame) of p . direction_B: how far it reaches along that direction."""
    R = X_BG.rotation().matrix()
    centre = float(X_BG.translation() @ direction_B)
    d_G = R.T @ direction_B
    if isinstance(shape, Sphere):
        return centre + shape.radius()
    if isinstance(shape, Box):
        return centre + 0.5 * float(np.abs(d_G) @ np.array([shape.width(), shape.depth(), shape.height()]))
    if isinstance(shape, Ellipsoid):
        return centre + float(np.linalg.norm(d_G * np.array([shape.a(), shape.b(), shape.c()])))
    if isinstance(shape, Cylinder):
        axial = abs(d_G[2])
        return centre + 0.5 * shape.length() * axial + shape.radius() * float(np.sqrt(max(0.0, 1.0 - axial**2)))
    if isinstance(shape, Capsule):
        return centre + 0.5 * shape.length() * abs(d_G[2]) + shape.radius()
    if isinstance(shape, (Mesh, Convex)):
        vertices = np.asarray([shape.GetConvexHull().vertex(k) for k in range(shape.GetConvexHull().num_vertices())])
        return centre + float(np.max(vertices @ d_G))
    raise Go1ModelError(f"a {type(shape).__name__} collision geometry is not one the Go1 loader can place")


def _welded_children(plant: MultibodyPlant, body: Body, joints: list[Joint]) -> list[tuple[Body, RigidTransform]]:
    """(body, X_body_child) for `body` itself and every body welded to it below, transitively."""
    found = [(body, RigidTransform())]
    for parent, X_P_parent in found:
        for joint in joints:
            if joint.type_name() == "weld" and joint.parent_body().index() == parent.index():
                X_PC = (
                    joint.frame_on_parent()
                    .GetFixedPoseInBodyFrame()
                    .multiply(joint.X_FM())
                    .multiply(joint.frame_on_child().GetFixedPoseInBodyFrame().inverse())
                )
                found.append((joint.child_body(), X_P_parent.multiply(X_PC)))
    return found


def _collision_geometries(
    plant: MultibodyPlant, scene_graph: SceneGraph, bodies: list[tuple[Body, RigidTransform]]
) -> list[tuple[GeometryId, RigidTransform]]:
    """(geometry, X_AG) of the bodies' proximity geometries, A the frame the bodies' poses are given in."""
    inspector = scene_graph.model_inspector()
    geometries = []
    for body, X_AB in bodies:
        frame_id = plant.GetBodyFrameIdIfExists(body.index())
        if frame_id is None:
            continue
        for geometry_id in inspector.GetGeometries(frame_id, Role.kProximity):
            geometries.append((geometry_id, X_AB.multiply(inspector.GetPoseInFrame(geometry_id))))
    return geometries


def _short_name(scene_graph: SceneGraph, geometry_id: GeometryId) -> str:
    return scene_graph.model_inspector().GetName(geometry_id).split("::")[-1]


def _described(plant: MultibodyPlant, scene_graph: SceneGraph, geometry_id: GeometryId) -> str:
    """'NAME' on BODY (Drake names a file's unnamed geometry after its shape)."""
    body = plant.GetBodyFromFrameId(scene_graph.model_inspector().GetFrameId(geometry_id))
    return f"{_short_name(scene_graph, geometry_id)!r} on {body.name()}"


def _find_joints(plant: MultibodyPlant, model_instance: ModelInstanceIndex, all_joints: list[Joint]) -> list[Joint]:
    revolute = [joint for joint in all_joints if joint.type_name() == "revolute"]
    found: list[Joint] = []
    missing, ambiguous = [], []
    for leg in constants.LEG_NAMES:
        for kind in constants.JOINT_KINDS:
            matches = [
                joint
                for joint in revolute
                if leg.lower() in _words(joint.name()) and _words(joint.name()) & set(KIND_WORDS[kind])
            ]
            if not matches:
                missing.append(f"{leg} {kind}")
            elif len(matches) > 1:
                ambiguous.append(f"{leg} {kind} ({', '.join(joint.name() for joint in matches)})")
            else:
                found.append(matches[0])
    if len(missing) == constants.NUM_JOINTS:
        raise Go1ModelError(
            "not a Go1: no revolute joint is named with a leg prefix (FR, FL, RR, RL) and hip, thigh or calf "
            f"(the file's joints: {', '.join(joint.name() for joint in all_joints) or 'none'})"
        )
    if missing:
        raise Go1ModelError(
            f"the model lacks the joints {', '.join(missing)}: a Go1's 12 joints are revolute joints named with a "
            "leg prefix and hip, thigh or calf (e.g. FR_calf_joint)"
        )
    if ambiguous:
        raise Go1ModelError(f"several joints could be {'; '.join(ambiguous)}: rename all but one")
    return found


def find_go1_parts(
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    model_instance: ModelInstanceIndex,
    feet: Mapping[str, str] | None = None,
) -> Go1Parts:
    """The Go1's joints, bodies and geometries in a parsed, not finalized plant (module docstring)."""
    feet = dict(feet or {})
    all_joints = [plant.get_joint(index) for index in plant.GetJointIndices(model_instance)]
    joints = _find_joints(plant, model_instance, all_joints)
    per_leg = [joints[3 * leg : 3 * leg + 3] for leg in range(constants.NUM_LEGS)]
    trunks = {hip.parent_body().index() for hip, _, _ in per_leg}
    if len(trunks) != 1:
        names = ", ".join(f"{hip.name()} on {hip.parent_body().name()}" for hip, _, _ in per_leg)
        raise Go1ModelError(f"the four hip joints must hang from one trunk body, they hang from several ({names})")
    trunk = per_leg[0][0].parent_body()
    for leg, (hip, thigh, calf) in zip(constants.LEG_NAMES, per_leg):
        if thigh.parent_body().index() != hip.child_body().index():
            raise Go1ModelError(f"the {leg} thigh joint {thigh.name()!r} does not follow its hip joint {hip.name()!r}")
        if calf.parent_body().index() != thigh.child_body().index():
            raise Go1ModelError(
                f"the {leg} calf joint {calf.name()!r} does not follow its thigh joint {thigh.name()!r}"
            )

    # The floating body: the trunk, or the root of the welds above it (checked to be the trunk's own pose).
    floating_body, X_floating_trunk = trunk, RigidTransform()
    while True:
        inboard = [joint for joint in all_joints if joint.child_body().index() == floating_body.index()]
        if not inboard:
            break
        (joint,) = inboard
        if joint.type_name() != "weld":
            raise Go1ModelError(
                f"the trunk {trunk.name()!r} hangs from joint {joint.name()!r} ({joint.type_name()}): it must float"
            )
        if joint.parent_body().index() == plant.world_body().index():
            raise Go1ModelError(f"the trunk {trunk.name()!r} is welded to the world: a Go1 model must float")
        X_PC = (
            joint.frame_on_parent()
            .GetFixedPoseInBodyFrame()
            .multiply(joint.X_FM())
            .multiply(joint.frame_on_child().GetFixedPoseInBodyFrame().inverse())
        )
        X_floating_trunk = X_PC.multiply(X_floating_trunk)
        floating_body = joint.parent_body()
    if not X_floating_trunk.IsNearlyIdentity(WELD_TOLERANCE):
        raise Go1ModelError(
            f"the floating body {floating_body.name()!r} is welded to the trunk {trunk.name()!r} with an offset: "
            "make the trunk the floating body or weld them without one"
        )

    leg_bodies = set()
    for hip, thigh, calf in per_leg:
        for joint in (hip, thigh, calf):
            for body, _ in _welded_children(plant, joint.child_body(), all_joints):
                leg_bodies.add(body.index())
    trunk_bodies = [(b, X) for b, X in _welded_children(plant, trunk, all_joints) if b.index() not in leg_bodies]
    trunk_geometries = _collision_geometries(plant, scene_graph, trunk_bodies)
    if not trunk_geometries:
        raise Go1ModelError(f"the trunk {trunk.name()!r} has no collision geometry: give it one (e.g. a box)")
    inspector = scene_graph.model_inspector()
    minus_y = np.array([0.0, -1.0, 0.0])
    trunk_half_width = max(_support(inspector.GetShape(g), X, minus_y) for g, X in trunk_geometries)

    notes: list[str] = []
    by_name = {}
    for body_index in plant.GetBodyIndices(model_instance):
        body = plant.get_body(body_index)
        for geometry_id, _ in _collision_geometries(plant, scene_graph, [(body, RigidTransform())]):
            by_name.setdefault(_short_name(scene_graph, geometry_id), geometry_id)
    foot_ids, foot_centres, foot_radii, thigh_ids, calf_ids, found_by = [], [], [], [], [], []
    for leg, (_, thigh, calf) in zip(constants.LEG_NAMES, per_leg):
        calf_geometries = _collision_geometries(
            plant, scene_graph, _welded_children(plant, calf.child_body(), all_joints)
        )
        if leg in feet:
            if feet[leg] not in by_name:
                raise Go1ModelError(f"the {leg} foot {feet[leg]!r} is not a collision geometry of the model")
            foot_id = by_name[feet[leg]]
            placed = [X for g, X in calf_geometries if g == foot_id]
            if not placed:
                raise Go1ModelError(f"the {leg} foot {feet[leg]!r} is not on the {leg} calf or a body welded to it")
            X_CalfFoot = placed[0]
            how = "named"
        else:
            if not calf_geometries:
                raise Go1ModelError(
                    f"the {leg} calf {calf.child_body().name()!r} has no collision geometry: a Go1's foot is a sphere "
                    "collision geometry at the calf's end"
                )

            def reach(item: tuple[GeometryId, RigidTransform]) -> float:
                geometry_id, X_CalfG = item
                centre = X_CalfG.translation()
                direction = centre / np.linalg.norm(centre) if np.linalg.norm(centre) > 0 else np.array([0, 0, -1.0])
                return _support(inspector.GetShape(geometry_id), X_CalfG, direction)

            foot_id, X_CalfFoot = max(calf_geometries, key=reach)
            how = "distal"
        shape = inspector.GetShape(foot_id)
        if not isinstance(shape, Sphere):
            source = f"named {feet[leg]!r}" if how == "named" else "the calf's most distal collision geometry"
            raise Go1ModelError(
                f"the {leg} foot ({source}, {_described(plant, scene_graph, foot_id)}) is a {type(shape).__name__}, "
                f"not a sphere: add a sphere collision geometry at the foot, or name one with feet={{'{leg}': NAME}} "
                f"(--go1-foot {leg}=NAME)"
            )
        foot_ids.append(foot_id)
        foot_centres.append(X_CalfFoot.translation())
        foot_radii.append(shape.radius())
        found_by.append(f"{leg} {_described(plant, scene_graph, foot_id)}")
        thigh_ids.append(
            tuple(g for g, _ in _collision_geometries(plant, scene_graph, [(thigh.child_body(), RigidTransform())]))
        )
        calf_ids.append(tuple(g for g, _ in calf_geometries if g != foot_id))
    notes.append("feet: " + ", ".join(found_by) + f" (spheres of radius {', '.join(f'{r:g}' for r in foot_radii)} m)")
    return Go1Parts(
        joints=tuple(joints),
        trunk=trunk,
        floating_body=floating_body,
        thighs=tuple(thigh.child_body() for _, thigh, _ in per_leg),
        calves=tuple(calf.child_body() for _, _, calf in per_leg),
        foot_geometry_ids=tuple(foot_ids),
        p_CalfFoot_Calf=np.array(foot_centres),
        foot_radii=np.array(foot_radii),
        trunk_geometry_ids=tuple(g for g, _ in trunk_geometries),
        thigh_geometry_ids=tuple(thigh_ids),
        calf_geometry_ids=tuple(calf_ids),
        trunk_half_width=float(trunk_half_width),
        notes=notes,
    )


def set_go1_actuators(plant: MultibodyPlant, model_instance: ModelInstanceIndex, parts: Go1Parts) -> list[str]:
    """One torque actuator per joint, the project's order, names and torque limits; a file's own actuators on the
    joints are replaced (their rotor inertia and gear ratio kept). Returns notes on what changed."""
    # (Before Finalize the plant lists actuators only all together, not per model instance.)
    existing = [
        actuator
        for actuator in (plant.get_joint_actuator(index) for index in plant.GetJointActuatorIndices())
        if actuator.model_instance() == model_instance
    ]
    joint_indices = {int(joint.index()) for joint in parts.joints}
    on_joint = {
        joint.index(): [a for a in existing if int(a.joint().index()) == int(joint.index())] for joint in parts.joints
    }
    others = [a.name() for a in existing if int(a.joint().index()) not in joint_indices]
    if others:
        raise Go1ModelError(f"the model has actuators on joints other than the Go1's 12: {', '.join(others)}")
    controlled = sum(1 for actuators in on_joint.values() for a in actuators if a.has_controller())
    absent = [joint.name() for joint in parts.joints if not on_joint[joint.index()]]
    limits_changed = [
        f"{a.name()} {a.effort_limit():g}"
        for joint, limit in zip(parts.joints, constants.TORQUE_LIMITS)
        for a in on_joint[joint.index()]
        if not np.isclose(a.effort_limit(), limit, rtol=0.0, atol=1e-9)
    ]
    in_order = [int(a.joint().index()) for a in existing] == [int(joint.index()) for joint in parts.joints]
    if in_order and not controlled:
        # The file's own torque actuators, one per joint in the project's order: kept, with the project's limits.
        for actuator, limit in zip(existing, constants.TORQUE_LIMITS):
            actuator.set_effort_limit(float(limit))
    else:
        kept_inertia = {}
        for joint in parts.joints:
            actuators = on_joint[joint.index()]
            if actuators:
                kept_inertia[joint.index()] = (actuators[0].default_rotor_inertia(), actuators[0].default_gear_ratio())
            for actuator in actuators:
                plant.RemoveJointActuator(actuator)
        for joint, name, limit in zip(parts.joints, constants.ACTUATOR_NAMES, constants.TORQUE_LIMITS):
            # A removed actuator keeps its name taken.
            free_name = name if not plant.HasJointActuatorNamed(name, model_instance) else f"{name}_torque"
            actuator = plant.AddJointActuator(free_name, joint, float(limit))
            rotor_inertia, gear_ratio = kept_inertia.get(joint.index(), (0.0, 1.0))
            actuator.set_default_rotor_inertia(rotor_inertia)
            actuator.set_default_gear_ratio(gear_ratio)
        if existing and not controlled and not absent:
            notes_order = "re-added the file's actuators in the project's joint order"
        else:
            notes_order = None
    notes = []
    if not (in_order and not controlled) and notes_order is not None:
        notes.append(notes_order)
    if controlled:
        notes.append(f"replaced the file's {controlled} servo actuators (their PD gains) by torque actuators")
    if absent:
        notes.append(
            f"added torque actuators on the {len(absent)} joints the file gives none (no transmissions), without "
            "rotor inertia (the file gives no armature for them)"
        )
    if limits_changed:
        notes.append(f"torque limits set to the project's (the file's: {', '.join(limits_changed)})")
    return notes


def set_go1_joint_damping(parts: Go1Parts, model_file: Go1ModelFile | None) -> list[str]:
    """Keeps the file's joint damping (or zeroes it, joint_damping="zero"); notes on what it is."""
    damped = [(joint.name(), joint.default_damping()) for joint in parts.joints if joint.default_damping() != 0.0]
    if not damped:
        return []
    if model_file is not None and model_file.joint_damping == "zero":
        for joint in parts.joints:
            joint.set_default_damping(0.0)
        return [f"joint damping of the file set to zero ({len(damped)} joints had some)"]
    values = sorted({value for _, value in damped})
    return [
        f"joint damping of the file kept on {len(damped)} joints ({', '.join(f'{v:g}' for v in values)} N m s/rad;"
        " a scenario's joint_damping replaces it)"
    ]


def check_go1_model(model_file: Go1ModelFile) -> list[str]:
    """Loads `model_file` into a throw-away plant as add_go1 would: its notes, or a Go1ModelError (for entry points
    that check every input before any work)."""
    plant = MultibodyPlant(constants.SIMULATION_TIME_STEP)
    scene_graph = SceneGraph()
    plant.RegisterAsSourceForSceneGraph(scene_graph)
    model_instance, notes = load_go1_model(plant, model_file)
    parts = find_go1_parts(plant, scene_graph, model_instance, dict(model_file.feet))
    notes += parts.notes + set_go1_actuators(plant, model_instance, parts) + set_go1_joint_damping(parts, model_file)
    try:
        plant.Finalize()
    except RuntimeError as error:
        raise Go1ModelError(
            f"Drake could not finalize {model_file.path.name}: {str(error).strip().splitlines()[0]}"
        ) from None
    return notes
