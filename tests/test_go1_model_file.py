"""A Go1 model the user brings (paloco_drake.go1_model): a URDF written here with other names, other geometry and no
actuators stands and walks; the project's go1.xml through the same path gives the default trajectory; files that
are not a usable Go1 are one-line errors naming what is missing, before any work."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from paloco_drake import evaluate, simulate
from paloco_drake.evaluation import build_evaluation_diagram, run_scenario
from paloco_drake.go1_model import Go1ModelError, Go1ModelFile, check_go1_model
from paloco_drake.models.go1 import constants
from paloco_drake.policies import load_policy
from paloco_drake.scenarios import make_scenario
from paloco_drake.scene import PlantConfig, loaded_standing_pose, standing_trunk_height

TRUNK_SIZE = (0.3762, 0.0935, 0.114)
"""m; the trunk's collision box (FACTS), written here as a mesh."""


def box_obj(size: tuple[float, float, float]) -> str:
    """A box centred on its frame as a Wavefront OBJ (8 vertices, 12 triangles)."""
    hx, hy, hz = (0.5 * s for s in size)
    vertices = [(x, y, z) for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)]
    faces = [(1, 3, 4, 2), (5, 6, 8, 7), (1, 2, 6, 5), (3, 7, 8, 4), (1, 5, 7, 3), (2, 4, 8, 6)]
    lines = [f"v {x} {y} {z}" for x, y, z in vertices]
    lines += [f"f {a} {b} {c}\nf {a} {c} {d}" for a, b, c, d in faces]
    return "\n".join(lines) + "\n"


def inertial(mass: float, com: tuple[float, float, float], diagonal: tuple[float, float, float]) -> str:
    ixx, iyy, izz = diagonal
    return (
        f'<inertial><origin xyz="{com[0]} {com[1]} {com[2]}"/><mass value="{mass}"/>'
        f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="0" ixz="0" iyz="0"/></inertial>'
    )


def go1_urdf(
    trunk_mesh: str,
    foot: str = "sphere",
    leave_out_joint: str | None = None,
    damping: float = 0.3,
) -> str:
    """A Go1 in the style of Unitree's URDF but with its own names and geometry: a massless ``base`` welded to
    ``body``, joints ``leg_<LEG>_<kind>``, links ``<LEG>_<kind>_link``, cylinder thighs, box calves, a foot link
    welded to each calf (a sphere of the URDF's 0.02 m, or a mesh), joint damping, no transmissions."""
    parts = [
        '<?xml version="1.0"?>\n<robot name="lab_go1">',
        '<link name="base"/>',
        '<joint name="base_to_body" type="fixed"><parent link="base"/><child link="body"/></joint>',
        '<link name="body">'
        + inertial(5.204, (0.0223, 0.002, -0.0005), (0.0168, 0.0656, 0.0743))
        + f'<collision><geometry><mesh filename="{trunk_mesh}"/></geometry></collision></link>',
    ]
    kinds = dict(zip(constants.JOINT_KINDS, range(3)))
    for leg, p_TrunkHip in zip(constants.LEG_NAMES, constants.p_TrunkHip_Trunk):
        side = 1.0 if leg.endswith("L") else -1.0
        limits = {kind: (constants.JOINT_LOWER_LIMITS[i], constants.JOINT_UPPER_LIMITS[i]) for kind, i in kinds.items()}
        origins = {
            "hip": f"{p_TrunkHip[0]} {p_TrunkHip[1]} 0",
            "thigh": f"0 {side * constants.HIP_LATERAL_OFFSET} 0",
            "calf": "0 0 -0.213",
        }
        parents = {"hip": "body", "thigh": f"{leg}_hip_link", "calf": f"{leg}_thigh_link"}
        axes = {"hip": "1 0 0", "thigh": "0 1 0", "calf": "0 1 0"}
        bodies = {
            "hip": inertial(0.68, (-0.005, -side * 0.0076, 0.0), (0.00073, 0.00047, 0.0004)),
            "thigh": inertial(1.009, (-0.003, -side * 0.0193, -0.0305), (0.0048, 0.0046, 0.0007))
            + '<collision><origin xyz="0 0 -0.1"/><geometry><cylinder radius="0.02" length="0.16"/></geometry>'
            "</collision>",
            "calf": inertial(0.136, (0.0043, 0.001, -0.146), (0.0015, 0.0015, 0.00004))
            + '<collision><origin xyz="0 0 -0.1"/><geometry><box size="0.016 0.016 0.15"/></geometry></collision>',
        }
        for kind in constants.JOINT_KINDS:
            joint = f"leg_{leg}_{kind}"
            low, high = limits[kind]
            parts.append(f'<link name="{leg}_{kind}_link">{bodies[kind]}</link>')
            if joint == leave_out_joint:
                continue  # the link stays, unjointed: a loose body
            parts.append(
                f'<joint name="{joint}" type="revolute"><parent link="{parents[kind]}"/>'
                f'<child link="{leg}_{kind}_link"/><origin xyz="{origins[kind]}"/><axis xyz="{axes[kind]}"/>'
                f'<limit lower="{low}" upper="{high}" effort="40" velocity="30"/>'
                f'<dynamics damping="{damping}"/></joint>'
            )
        foot_geometry = '<sphere radius="0.02"/>' if foot == "sphere" else f'<mesh filename="{trunk_mesh}"/>'
        parts.append(
            f'<joint name="{leg}_toe_fixed" type="fixed"><parent link="{leg}_calf_link"/><child link="{leg}_toe"/>'
            '<origin xyz="0 0 -0.213"/></joint>'
            f'<link name="{leg}_toe">'
            + inertial(0.06, (0.0, 0.0, 0.0), (1.6e-5, 1.6e-5, 1.6e-5))
            + f"<collision><geometry>{foot_geometry}</geometry></collision></link>"
        )
    parts.append("</robot>")
    return "\n".join(parts)


@pytest.fixture
def lab_go1(tmp_path) -> Path:
    (tmp_path / "body.obj").write_text(box_obj(TRUNK_SIZE))
    path = tmp_path / "lab_go1.urdf"
    path.write_text(go1_urdf("body.obj"))
    return path


def walk(duration: float, go1_model: Go1ModelFile | None):
    scenario = make_scenario("walk", duration=duration)
    plant_config = PlantConfig(go1_model=go1_model) if go1_model is not None else None
    evaluation = build_evaluation_diagram(scenario, load_policy("paloco"), plant_config, log_period=0.02)
    return evaluation, run_scenario(evaluation, scenario)


def test_a_urdf_go1_of_its_own_names_and_geometry_is_found_and_adapted(lab_go1):
    notes = check_go1_model(Go1ModelFile(lab_go1))
    text = " / ".join(notes)
    assert "feet: FR 'Sphere' on FR_toe, FL 'Sphere' on FL_toe" in text  # Drake names an unnamed geometry by shape
    assert "(spheres of radius 0.02, 0.02, 0.02, 0.02 m)" in text
    assert "added torque actuators on the 12 joints the file gives none" in text
    assert "joint damping of the file kept on 12 joints (0.3 N m s/rad" in text


@pytest.mark.slow
def test_a_urdf_go1_of_its_own_names_and_geometry_stands_and_walks(lab_go1):
    evaluation, log = walk(3.0, Go1ModelFile(lab_go1))
    go1 = evaluation.scene.go1
    assert go1.joint_names[:3] == ("leg_FR_hip", "leg_FR_thigh", "leg_FR_calf")
    assert go1.floating_body_name == "base" and go1.trunk.name() == "body"
    np.testing.assert_allclose(go1.trunk_half_width, 0.5 * TRUNK_SIZE[1], atol=1e-9)  # from the mesh's hull
    np.testing.assert_allclose(go1.p_CalfFoot_Calf, np.tile([0.0, 0.0, -0.213], (4, 1)), atol=1e-12)
    assert not log.fell
    # It started standing on its own feet (0.02 m spheres), not at the height of go1.xml's (0.023 m).
    own = standing_trunk_height(loaded_standing_pose(model_file=go1.model_file), 0.001, go1.model_file)
    projects = standing_trunk_height(loaded_standing_pose(), 0.001)
    assert log.p_WB[0, 2] == pytest.approx(own, abs=1e-12) and abs(own - projects) > 0.002
    assert log.trunk_height[log.time < 1.0].min() > 0.25  # and stood
    walking = log.time > 2.0
    assert log.v_WB_B[walking, 0].mean() > 0.6  # the 1 m/s command walks it
    assert log.foot_contact[walking].mean() < 0.9  # feet lift: a gait, not a shuffle


@pytest.mark.slow
def test_the_projects_model_through_the_file_path_gives_the_default_trajectory():
    _, default = walk(1.5, None)
    _, from_file = walk(1.5, Go1ModelFile(constants.go1_mjcf_path()))
    np.testing.assert_array_equal(from_file.p_WB, default.p_WB)
    np.testing.assert_array_equal(from_file.joint_positions, default.joint_positions)
    np.testing.assert_array_equal(from_file.joint_torques, default.joint_torques)


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


BALL_URDF = """<?xml version="1.0"?><robot name="ball"><link name="ball">
<inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
<collision><geometry><sphere radius="0.1"/></geometry></collision></link></robot>"""


@pytest.mark.parametrize(
    "case, message",
    [
        ("not_a_go1", "not a Go1: no revolute joint is named with a leg prefix"),
        ("missing_joint", "the model lacks the joints RL calf"),
        (
            "mesh_foot",
            "the FR foot (the calf's most distal collision geometry, 'Mesh' on FR_toe) is a Mesh, not a sphere",
        ),
        ("missing_mesh", "mesh file"),
        ("no_file", "does not exist"),
        ("wrong_suffix", "a Go1 model is a .urdf, .sdf or MJCF .xml file"),
        ("not_mjcf", "is not an MJCF file"),
    ],
)
def test_a_bad_model_file_is_a_one_line_error_naming_what_is_missing(tmp_path, capsys, case, message):
    (tmp_path / "body.obj").write_text(box_obj(TRUNK_SIZE))
    paths = {
        "not_a_go1": lambda: write(tmp_path, "ball.urdf", BALL_URDF),
        "missing_joint": lambda: write(tmp_path, "go1.urdf", go1_urdf("body.obj", leave_out_joint="leg_RL_calf")),
        "mesh_foot": lambda: write(tmp_path, "go1.urdf", go1_urdf("body.obj", foot="mesh")),
        "missing_mesh": lambda: write(tmp_path, "go1.urdf", go1_urdf("nowhere/body.obj")),
        "no_file": lambda: tmp_path / "absent.urdf",
        "wrong_suffix": lambda: write(tmp_path, "go1.stl", "solid"),
        "not_mjcf": lambda: write(tmp_path, "go1.xml", BALL_URDF),
    }
    path = paths[case]()
    with pytest.raises(Go1ModelError, match=None) as raised:
        check_go1_model(Go1ModelFile(path))
    assert message in str(raised.value) and "\n" not in str(raised.value)
    out = tmp_path / "out"
    assert simulate.main(["--scenario", "stand", "--duration", "0.2", "--go1-model", str(path), "--out", str(out)]) == 2
    captured = capsys.readouterr()
    assert captured.err.strip().splitlines() == [f"error: --go1-model: {raised.value}"]
    assert captured.out == "" and not out.exists()  # refused before any work
    assert evaluate.main(["--policy", "paloco", "--protocol", "walk", "--trials", "1", "--go1-model", str(path)]) == 2
    assert capsys.readouterr().err.strip().splitlines() == [f"error: --go1-model: {raised.value}"]


def test_the_model_options_need_a_model(capsys):
    assert simulate.main(["--go1-foot", "FR=FR_foot"]) == 2
    assert capsys.readouterr().err.strip() == (
        "error: --go1-model: --go1-foot, --go1-package, --go1-missing-meshes and --go1-joint-damping need --go1-model"
    )


def test_a_missing_mesh_can_be_left_out_and_a_foot_named(tmp_path):
    (tmp_path / "body.obj").write_text(box_obj(TRUNK_SIZE))
    path = write(
        tmp_path,
        "go1.urdf",
        go1_urdf("nowhere/body.obj").replace("</robot>", "")
        + (
            '<link name="extra"/><joint name="extra_fixed" type="fixed"><parent link="body"/><child link="extra"/>'
            "</joint></robot>"
        ),
    )
    with pytest.raises(Go1ModelError, match="the trunk 'body' has no collision geometry"):
        check_go1_model(Go1ModelFile(path, missing_meshes="drop"))
    path = write(
        tmp_path,
        "named.urdf",
        go1_urdf("body.obj", foot="mesh").replace(
            '<link name="FR_toe">',
            '<link name="FR_toe"><collision name="FR_ball"><geometry><sphere radius="0.021"/></geometry></collision>',
        ),
    )
    with pytest.raises(Go1ModelError, match="the FL foot"):
        check_go1_model(Go1ModelFile(path, feet=(("FR", "FR_ball"),)))
    with pytest.raises(Go1ModelError, match="'FR_nothing' is not a collision geometry"):
        check_go1_model(Go1ModelFile(path, feet=(("FR", "FR_nothing"),)))
