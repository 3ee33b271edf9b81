"""Robot descriptions: the built-ins load and match their models; bad descriptions are refused.

Every refusal is one line naming the file and the field, and the command that was given the
description writes nothing.
"""

import dataclasses
import json
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from arplace_drake import frames, kinematics
from arplace_drake.config import TablePose
from arplace_drake.errors import ConfigError
from arplace_drake.grasp import SideGrasp
from arplace_drake.robot import AddRobot, load_robot
from arplace_drake.robot.description import builtin_path
from arplace_drake.trials import TrialRunner, TrialSpec

PANDA = builtin_path("ridgeback_panda")


def test_b21_description_is_the_paper_robot():
    """The B21's arms, tuck, gripper and camera are the values the first round hard-coded."""
    r = load_robot("b21")
    assert r.arm_names() == ["right", "left"] and r.is_default and r.spec_robot == ""
    np.testing.assert_array_equal(r.arms["right"].tuck, [0.0, -0.35, 2.4, 0.0, 1.1, 0.0])
    np.testing.assert_allclose(r.arms["right"].X_BA[:3, 3], [0.15, -0.19, 1.04])
    assert r.camera_in_base == (0.2, 0.0, 1.12)
    g = r.arms["left"].gripper
    assert (g.open, g.closed, g.pad_half_length, g.pad_center, g.friction) == (0.04, 0.0, 0.04, 0.0, 0.8)
    assert r.exploration_box() == ([-0.6, -0.95], [0.6, -0.3])
    assert r.edge_clearance() == 0.3
    # The closed form is the arm's: equal forward kinematics through the model's chain.
    q = np.random.default_rng(1).uniform(r.arms["right"].lower, r.arms["right"].upper, (50, 6))
    np.testing.assert_allclose(r.arms["right"].fk_of_chain(q), kinematics.forward_kinematics(q), atol=1e-9)


def test_edge_clearance_is_the_turned_robots_reach_hand_computed():
    """A rectangle 0.96 x 0.793 m turned 30 degrees reaches 0.48 cos 30 + 0.3965 sin 30 = 0.6139 m;
    the second robot's base is that box, its arm lower and nearer: its clearance is that plus 4 cm.
    The B21's round base reaches 0.26 m at any heading; its shoulders and arms (from 0.985 m up) count only
    below a furniture top higher than that, and then reach 0.323 m ahead."""
    from arplace_drake.robot.description import Footprint

    rect = Footprint(kind="rectangle", size=[0.96, 0.793])
    assert rect.reach(np.radians(30)) == pytest.approx(0.48 * np.cos(np.radians(30)) + 0.3965 * 0.5)
    assert rect.reach(0.0) == rect.front() == 0.48 and Footprint(radius=0.26).reach(1.0) == 0.26
    panda = load_robot(PANDA)
    assert panda.edge_clearance(0.75, np.radians(30)) == pytest.approx(0.6139 + 0.04, abs=1e-3)
    assert panda.edge_clearance(0.75, -np.radians(30)) == panda.edge_clearance(0.75, np.radians(30))
    b21 = load_robot("b21")
    assert [b21.edge_clearance(h, 0.5) for h in (0.75, 0.9)] == [0.3, 0.3]  # the table, the counter
    assert b21.edge_clearance(1.2) == pytest.approx(0.323 + 0.04, abs=1e-3)


def test_second_robot_is_different_on_purpose():
    r = load_robot(PANDA)
    assert r is load_robot("ridgeback_panda") is load_robot("package://arplace/robots/ridgeback_panda.yaml")
    arm = r.arm("arm")
    assert arm.dof == 7 and not arm.closed_form and len(r.description.model_files()) == 2
    assert r.description.base.footprint.kind == "rectangle"
    assert r.spec_robot == "ridgeback_panda"
    lower, upper = r.exploration_box()
    # The rule: as far as the arm's horizontal reach at the grasp height, from the base's front.
    assert lower[0] == -upper[0] and lower[1] <= -r.grasp_reach() and upper[1] == -0.55


def test_model_instances_weld_where_the_description_says():
    r = load_robot(PANDA)
    plant = MultibodyPlant(0.0)
    models = AddRobot(plant, r.description)
    plant.Finalize()
    assert sorted(plant.GetModelInstanceName(m) for m in models.all()) == ["panda", "ridgeback"]
    ctx = plant.CreateDefaultContext()
    X = plant.CalcRelativeTransform(ctx, plant.GetFrameByName("arm_mount"), plant.GetFrameByName("panda_link0"))
    np.testing.assert_allclose(X.GetAsMatrix4(), np.eye(4), atol=1e-12)


def test_b21_trial_ids_do_not_name_the_robot():
    """A B21 spec's JSON has no robot key: ids stored before robots could be named stay valid."""
    spec = TrialSpec(base_goal=[0.05, -0.8], seed=3)
    assert "robot" not in json.loads(spec.to_json())
    other = dataclasses.replace(spec, robot="ridgeback_panda", arm="arm")
    assert json.loads(other.to_json())["robot"] == "ridgeback_panda" and other.trial_id != spec.trial_id
    with pytest.raises(ConfigError, match="robot"):
        dataclasses.replace(spec, robot="b21").validate()  # one name for the B21: ""


def test_second_robot_grasps_from_a_reachable_place_and_not_from_afar():
    r = load_robot(PANDA)
    runner = TrialRunner(robot=r)
    cup = (0.0, -0.2)
    o = frames.X_WO(TablePose(), cup)[:2, 3]
    near = runner.run(
        TrialSpec(cup_mean=list(cup), base_goal=[o[0] + 0.06, o[1] - 1.0], arm="arm", robot="ridgeback_panda", seed=6)
    )
    assert near.success, near.detail
    assert len(near.arm_path[0]) == 7
    # The grasp pose is where the kinematic judge says: the TCP at the cup, by the arm's chain.
    X_WT = frames.X_WB(near.base_pose) @ r.arms["arm"].X_BA @ r.arms["arm"].fk(near.arm_path[-1])
    X_OT = np.linalg.inv(frames.X_WO(TablePose(), near.cup_estimate)) @ X_WT
    assert min(np.abs(X_OT[:3, 3] - g[:3, 3]).max() for g in SideGrasp().X_OT()) < 1e-3
    far = runner.run(
        TrialSpec(cup_mean=list(cup), base_goal=[o[0], o[1] - 1.6], arm="arm", robot="ridgeback_panda", seed=6)
    )
    assert far.outcome.value == "unreachable"
    with pytest.raises(ConfigError, match="robot b21, not ridgeback_panda"):
        TrialRunner().run(TrialSpec(robot="ridgeback_panda", arm="arm"))
    with pytest.raises(ConfigError, match="no arm 'right'"):
        runner.run(TrialSpec(robot="ridgeback_panda"))


# -- bad descriptions ---------------------------------------------------------------------

TINY_ARM = """<?xml version="1.0"?>
<robot name="tiny">
  <link name="base_x_slider"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
  </inertial></link>
  <link name="base_y_slider"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
  </inertial></link>
  <link name="base"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
  </inertial></link>
  <link name="camera"/>
  <link name="upper"><inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
  </inertial></link>
  <link name="finger"><inertial><mass value="0.1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
  </inertial></link>
  <link name="tcp"/>
  <joint name="base_x" type="prismatic"><parent link="world"/><child link="base_x_slider"/><axis xyz="1 0 0"/>
    <limit lower="-20" upper="20" effort="1" velocity="1"/></joint>
  <joint name="base_y" type="prismatic"><parent link="base_x_slider"/><child link="base_y_slider"/>
    <axis xyz="0 1 0"/><limit lower="-20" upper="20" effort="1" velocity="1"/></joint>
  <joint name="base_theta" type="continuous"><parent link="base_y_slider"/><child link="base"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="camera_weld" type="fixed"><parent link="base"/><child link="camera"/>
    <origin xyz="0 0 1.0"/></joint>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/><origin xyz="0 0 0.3"/>
    <axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="1" velocity="1"/></joint>
  <joint name="finger_joint" type="prismatic"><parent link="upper"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/></joint>
  <joint name="tcp_weld" type="fixed"><parent link="upper"/><child link="tcp"/><origin xyz="0.2 0 0"/></joint>
</robot>
"""

TINY_ROBOT = """name: tiny
models:
  - {url: tiny.urdf, name: tiny}
base: {footprint: {kind: circle, radius: 0.2}}
arms:
  - name: arm
    model: tiny
    joints: [shoulder]
    mount_frame: base
    tcp_frame: tcp
    tuck: [0.0]
    ik: numeric
    gripper: {finger_joints: [finger_joint], open: 0.04, closed: 0.0}
"""


def _panda_with(tmp_path, old: str, new: str) -> pathlib.Path:
    text = PANDA.read_text()
    assert old in text
    path = tmp_path / "odd name (robot).yaml"
    path.write_text(text.replace(old, new).replace("package://arplace/", f"{PANDA.parent.parent}/"))
    return path


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("tcp_frame: panda_tcp", "tcp_frame: panda_nope", "arms[0].tcp_frame"),
        ("panda_joint3,", "panda_joint33,", "arms[0].joints[2]"),
        ("finger_joints: [panda_finger_joint1, panda_finger_joint2]", "finger_joints: []", "gripper.finger_joints"),
        ("parent: ridgeback::arm_mount", "parent: ridgeback::nowhere", "directives does not load: .*'nowhere'"),
        ("child: panda::panda_link0", "child: panda::panda_link99", "directives does not load: .*'panda_link99'"),
        ("child: panda::panda_link0", "child: pandas::panda_link0", r"directives\[2\].add_weld.child 'pandas::"),
        ("file: package://arplace/panda_arm.urdf", "file: missing_arm.urdf", "add_model panda: file"),
        ("  - add_weld:", "  - add_welded:", r"directives\[2\] must be one of add_model"),
        ("tuck: [0.0, -1.65,", "tuck: [0.0, -2.65,", "arms[0].tuck[1]"),
        ("kind: rectangle", "kind: hexagon", "base.footprint"),
        ("ik: numeric", "ik: closed_form", "arms[0]"),
        ("  speed: 0.4\n", "  speed: 0.4\n  sped: 1\n", "sped"),
    ],
)
def test_bad_description_is_one_line_naming_file_and_field(tmp_path, old, new, field):
    path = _panda_with(tmp_path, old, new)
    with pytest.raises(ConfigError) as e:
        load_robot(path)
    msg = str(e.value)
    assert str(path) in msg and (field in msg or re.search(field, msg)) and "\n" not in msg, msg
    # The same file without the change loads: the error is the change's.
    assert load_robot(_panda_with(tmp_path, old, old)).name == "ridgeback_panda"


def test_model_that_does_not_parse_and_arm_that_cannot_reach_the_table(tmp_path):
    (tmp_path / "tiny.urdf").write_text(TINY_ARM)
    (tmp_path / "tiny.yaml").write_text(TINY_ROBOT)
    with pytest.raises(ConfigError, match=r"tiny\.yaml: arms\[0\]: the arm cannot reach the table top"):
        load_robot(tmp_path / "tiny.yaml")
    (tmp_path / "tiny.urdf").write_text(TINY_ARM.replace("</robot>", ""))
    with pytest.raises(ConfigError, match=r"tiny\.yaml: models\[0\]\.url: tiny\.urdf does not parse"):
        load_robot(tmp_path / "tiny.yaml")


def test_footprint_in_the_table_at_the_start_is_refused():
    r = load_robot(PANDA)
    r.check_start(TablePose(), (0.0, -1.5, 0.0))
    with pytest.raises(ConfigError, match="footprint reaches 0.62 m"):
        r.check_start(TablePose(), (0.0, -0.9, 0.0))
    with pytest.raises(ConfigError, match="trial spec start"):
        TrialRunner(robot=r).run(TrialSpec(robot="ridgeback_panda", arm="arm", start=[0.0, -0.9, 1.57]))


def test_bad_robot_on_the_command_line_writes_nothing(tmp_path):
    bad = _panda_with(tmp_path, "tcp_frame: panda_tcp", "tcp_frame: panda_nope")
    out = tmp_path / "out"
    for cmd in (
        ["demo", "--profile", "tiny", "--out", str(out)],
        ["capmap", "build", "--out", str(out / "m.npz")],
        ["collect", "--random", "3", "--store", str(out / "t.sqlite")],
    ):
        p = subprocess.run(
            [sys.executable, "-m", "arplace_drake.cli", *cmd, "--robot", str(bad)],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert p.returncode == 2, p.stderr
        lines = [x for x in p.stderr.splitlines() if x.startswith("arplace: error:")]
        assert len(lines) == 1 and "arms[0].tcp_frame" in lines[0], p.stderr
        assert not out.exists()


OLD_MODELS = """models:
  - url: package://arplace/ridgeback.urdf
    name: ridgeback
  - url: package://arplace/panda_arm.urdf
    name: panda
    parent: ridgeback::arm_mount
    child: panda_link0
"""


def _plant_of(robot):
    from pydrake.multibody.plant import MultibodyPlant

    from arplace_drake.robot import AddRobot

    plant = MultibodyPlant(0.0)
    AddRobot(plant, robot.description)
    plant.Finalize()
    return plant


def test_the_deprecated_models_list_builds_the_plant_the_directives_do_and_says_so(tmp_path, caplog):
    text = PANDA.read_text()
    directives = text[text.index("# Drake model directives") : text.index("base:")]
    old = tmp_path / "old.yaml"
    old.write_text(text.replace(directives, OLD_MODELS))
    with caplog.at_level("WARNING"):
        a, b = _plant_of(load_robot(PANDA)), _plant_of(load_robot(old))
    assert sum("'models:' is deprecated" in r.getMessage() for r in caplog.records) == 1
    from pydrake.multibody.tree import BodyIndex

    assert [b.get_body(BodyIndex(i)).name() for i in range(b.num_bodies())] == [
        a.get_body(BodyIndex(i)).name() for i in range(a.num_bodies())
    ]
    ca, cb = a.CreateDefaultContext(), b.CreateDefaultContext()
    for name in ("panda_link0", "panda_tcp", "base"):
        np.testing.assert_allclose(
            a.GetFrameByName(name).CalcPoseInWorld(ca).GetAsMatrix4(),
            b.GetFrameByName(name).CalcPoseInWorld(cb).GetAsMatrix4(),
            atol=1e-12,
        )
    with pytest.raises(ConfigError, match="directives .* or the older models, not both"):
        bad = tmp_path / "both.yaml"
        bad.write_text(text.replace("directives:\n", OLD_MODELS + "directives:\n"))
        load_robot(bad)


def test_directives_with_a_frame_of_their_own_mount_the_arm_where_it_says(tmp_path):
    """add_frame (an !Rpy rotation, as Drake writes it) and add_weld with X_PC: the arm turns 90 degrees."""
    text = PANDA.read_text()
    turned = text.replace(
        "  - add_weld: {parent: ridgeback::arm_mount, child: panda::panda_link0}\n",
        """  - add_frame:
      name: ridgeback::turned_mount
      X_PF:
        base_frame: ridgeback::arm_mount
        rotation: !Rpy {deg: [0.0, 0.0, 90.0]}
  - add_weld:
      parent: ridgeback::turned_mount
      child: panda::panda_link0
      X_PC: {translation: [0.0, 0.0, 0.01]}
""",
    )
    assert turned != text
    (tmp_path / "turned.yaml").write_text(turned)
    robot = load_robot(tmp_path / "turned.yaml")
    plant, ref = _plant_of(robot), _plant_of(load_robot(PANDA))
    X = plant.GetFrameByName("panda_link0").CalcPoseInWorld(plant.CreateDefaultContext()).GetAsMatrix4()
    X0 = ref.GetFrameByName("panda_link0").CalcPoseInWorld(ref.CreateDefaultContext()).GetAsMatrix4()
    np.testing.assert_allclose(X[:3, 3], X0[:3, 3] + [0.0, 0.0, 0.01], atol=1e-12)
    np.testing.assert_allclose(X[:3, :3], X0[:3, :3] @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]]), atol=1e-12)


def _bare_panda(folder: pathlib.Path, offset: str) -> pathlib.Path:
    """The second robot with its TCP link cut out of the arm's URDF and given as a tcp_offset instead."""
    from support import make_robot

    desc = make_robot(
        folder, yaml_edit=lambda t: t.replace("    tcp_frame: panda_tcp\n", f"    tcp_frame: panda_tcp\n{offset}")
    )
    urdf = (folder / "panda_arm.urdf").read_text()
    cut = re.sub(
        r'\s*<link name="panda_tcp">\s*</link>\s*<joint name="panda_tcp_weld".*?</joint>', "", urdf, flags=re.S
    )
    assert cut != urdf and "panda_tcp" not in cut
    (folder / "panda_arm.urdf").write_text(cut)
    return desc


def test_a_tcp_offset_gives_a_bare_arm_the_tcp_its_model_lacks(tmp_path):
    """The Panda's TCP link (10.34 cm along panda_hand's z) cut out and given as tcp_offset: the same arm."""
    from support import make_robot

    from arplace_drake.capability_map import config_for_arm, map_hash

    ref = load_robot(make_robot(tmp_path / "ref"))
    bare = load_robot(_bare_panda(tmp_path / "bare", "    tcp_offset: {frame: panda_hand, xyz: [0, 0, 0.1034]}\n"))
    q = np.random.default_rng(0).uniform(ref.arm("arm").lower, ref.arm("arm").upper, (50, 7))
    np.testing.assert_allclose(bare.arm("arm").fk_of_chain(q), ref.arm("arm").fk_of_chain(q), atol=1e-12)
    # The map's arm plant adds the same frame: the same chain, so the same map (its hash is of the kinematics).
    cfg = config_for_arm(bare, voxel_size=0.2)
    assert cfg.tcp_parent == "panda_hand" and cfg.tcp_offset == [0, 0, 0.1034, 0, 0, 0]
    assert map_hash(cfg) == map_hash(config_for_arm(ref, voxel_size=0.2))
    # Turned 90 degrees about z: another TCP, another map.
    turned = load_robot(
        _bare_panda(
            tmp_path / "turned", "    tcp_offset: {frame: panda_hand, xyz: [0, 0, 0.1034], rpy: [0, 0, 1.5707963]}\n"
        )
    )
    X, X0 = turned.arm("arm").fk_of_chain(q[:1])[0], ref.arm("arm").fk_of_chain(q[:1])[0]
    np.testing.assert_allclose(X[:3, 3], X0[:3, 3], atol=1e-9)
    np.testing.assert_allclose(X[:3, 0], X0[:3, 1], atol=1e-6)
    assert map_hash(config_for_arm(turned, voxel_size=0.2)) != map_hash(cfg)


@pytest.mark.parametrize(
    "offset, field",
    [
        ("    tcp_offset: {frame: no_such_link, xyz: [0, 0, 0.1]}\n", "arms[0].tcp_offset: frame"),
        ("    tcp_offset: {frame: panda_hand, xyz: [0, 0.1]}\n", "arms[0].tcp_offset.xyz"),
        ("    tcp_offset: {frame: panda_hand, rpy: [0, .nan, 0]}\n", "arms[0].tcp_offset.rpy"),
    ],
)
def test_a_bad_tcp_offset_is_one_line_naming_the_field(tmp_path, offset, field):
    with pytest.raises(ConfigError, match=re.escape(field)):
        load_robot(_bare_panda(tmp_path / "r", offset))


def test_a_tcp_offset_whose_frame_the_model_has_already_is_refused(tmp_path):
    from support import make_robot

    desc = make_robot(
        tmp_path / "r",
        yaml_edit=lambda t: t.replace(
            "    tcp_frame: panda_tcp\n", "    tcp_frame: panda_tcp\n    tcp_offset: {frame: panda_hand}\n"
        ),
    )
    with pytest.raises(ConfigError, match="has a frame 'panda_tcp' already"):
        load_robot(desc)


def _split_hand(folder: pathlib.Path) -> None:
    """The Panda's hand (hand, fingers, TCP) cut out of panda_arm.urdf into panda_hand.urdf, as hands ship."""
    import xml.etree.ElementTree as ET

    arm = ET.parse(folder / "panda_arm.urdf").getroot()
    hand_links = {"panda_hand", "panda_left_finger", "panda_right_finger", "panda_tcp"}
    hand = ET.Element("robot", {"name": "panda_hand"})
    for el in list(arm):
        links = {e.get("link") for e in el.iter() if e.get("link")} | {el.get("name")}
        joint = el.find("joint")
        if el.tag == "link" and el.get("name") in hand_links or el.tag == "joint" and links & hand_links:
            arm.remove(el)
            if el.get("name") != "panda_hand_weld":  # the weld becomes the directive's
                hand.append(el)
        elif el.tag == "transmission" and joint is not None and "finger" in joint.get("name"):
            arm.remove(el)
            hand.append(el)
        elif el.tag.endswith("collision_filter_group"):
            for m in [m for m in el if m.get("link") in hand_links]:
                el.remove(m)
    ET.ElementTree(arm).write(folder / "panda_arm.urdf")
    ET.ElementTree(hand).write(folder / "panda_hand.urdf")


def test_a_hand_in_its_own_file_is_part_of_the_arm_the_map_sees(tmp_path):
    """The hand welded from its own file by a directive: the map's arm plant takes it too, the same chain and map."""
    import math

    from support import make_robot

    from arplace_drake.capability_map import build, config_for_arm, map_hash

    weld = (
        "  - add_model: {name: hand, file: panda_hand.urdf}\n"
        "  - add_weld: {parent: panda::panda_link7, child: hand::panda_hand, X_PC: "
        f"{{translation: [0, 0, 0.107], rotation: !Rpy {{deg: [0, 0, {math.degrees(-0.785398)!r}]}}}}}}\n"
    )
    desc = make_robot(
        tmp_path / "split",
        yaml_edit=lambda t: t.replace("child: panda::panda_link0}\n", "child: panda::panda_link0}\n" + weld),
    )
    _split_hand(tmp_path / "split")
    assert "panda_tcp" not in (tmp_path / "split" / "panda_arm.urdf").read_text()
    split, ref = load_robot(desc), load_robot(make_robot(tmp_path / "ref"))
    q = np.random.default_rng(1).uniform(ref.arm("arm").lower, ref.arm("arm").upper, (50, 7))
    np.testing.assert_allclose(split.arm("arm").fk_of_chain(q), ref.arm("arm").fk_of_chain(q), atol=1e-9)
    fields = dict(voxel_size=0.5, n_points=6, n_rolls=2, numeric_samples=5_000)
    cfg, cfg_ref = config_for_arm(split, **fields), config_for_arm(ref, **fields)
    assert [d["add_model"]["name"] for d in cfg.arm_directives if "add_model" in d] == ["panda", "hand"]
    assert cfg_ref.arm_directives == []  # a hand in the arm's file: the file alone, as before
    assert map_hash(cfg) == map_hash(cfg_ref)
    # And the map builds (the arm's file alone has no TCP: capmap build failed there), bit for bit the same.
    built, built_ref = build(cfg, workers=1), build(cfg_ref, workers=1)
    assert built.reachability_index.max() > 50
    assert np.array_equal(built.reachability_index, built_ref.reachability_index)


def test_a_description_sets_its_maps_resolution_and_a_bad_setting_is_refused(tmp_path):
    """``capability_map:`` reaches every map config of the robot; flags still override it."""
    from support import make_robot

    from arplace_drake.capability_map import config_for_arm

    path = make_robot(tmp_path / "r", yaml_edit=lambda t: t + "capability_map: {voxel_size: 0.1, n_points: 60}\n")
    robot = load_robot(path)
    config = config_for_arm(robot)
    assert (config.voxel_size, config.n_points, config.n_rolls) == (0.1, 60, 12)
    assert config_for_arm(robot, voxel_size=0.2).voxel_size == 0.2
    # Without the setting the description's hash is what it was (its stored trials keep their ids).
    plain = load_robot(make_robot(tmp_path / "plain"))
    empty = load_robot(make_robot(tmp_path / "empty", yaml_edit=lambda t: t + "capability_map: {}\n"))
    assert empty.description.key() == plain.description.key() != robot.description.key()
    for setting, said in (
        ("{arm_model: other.urdf}", "capability_map.arm_model: not a setting a robot's map takes"),
        ("{n_points: 0}", "capability_map: n_points must be from 1"),
    ):
        bad = make_robot(tmp_path / f"bad{len(said)}", yaml_edit=lambda t, s=setting: t + f"capability_map: {s}\n")
        with pytest.raises(ConfigError, match=re.escape(said)) as e:
            config_for_arm(load_robot(bad))  # a bad name when the robot loads, a bad value with its map
        assert str(bad.resolve()) in str(e.value) or "arm_model" in setting
