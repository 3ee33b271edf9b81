#!/usr/bin/env python3
"""Writes the robot URDFs and package.xml under models/ from the project's own descriptions.

The two arms of the B21 and the standalone arm used for inverse kinematics share one
description, so they cannot drift apart; `tests/test_models.py` checks that the committed
files equal what this script writes. Run it after changing the arm geometry:

    python scripts/generate_models.py
"""

from __future__ import annotations

import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

from arplace_drake._version import __version__  # noqa: E402
from arplace_drake.kinematics import POWERCUBE_ARM, ArmGeometry  # noqa: E402

MODELS = pathlib.Path(__file__).resolve().parents[1] / "models"

# B21 base (RWI B21r): 52.5 cm diameter, about 1 m to the top deck, about 120 kg.
BASE_RADIUS = 0.26
BASE_HEIGHT = 1.0
BASE_MASS = 120.0
# Shoulders at the front edge of the top deck, left (+y) and right (-y), 4 cm above it, so
# that the upper arm points forward and down over the deck's edge.
SHOULDER_X = 0.15
SHOULDER_Y = 0.19
SHOULDER_Z = 1.04
# PowerCube module masses (Amtec/Schunk PR090/PR070/PW070 data sheets, rounded), kg.
LINK_MASSES = (1.6, 1.6, 1.4, 1.0, 1.0, 0.6)
# PG70-style gripper: 1.4 kg body; each jaw moves 0 to 40 mm (0 to 80 mm opening).
GRIPPER_MASS = 1.4
FINGER_TRAVEL = 0.04
FINGER_MASS = 0.05
FINGER_LENGTH = 0.08


def _f(x: float) -> str:
    return f"{x:.6g}"


def _vec(*xs: float) -> str:
    return " ".join(_f(x) for x in xs)


def _cyl_inertia(m, r, h):
    ixx = m * (3 * r * r + h * h) / 12.0
    return ixx, ixx, m * r * r / 2.0


def _box_inertia(m, x, y, z):
    return m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12


def _inertial(m, com, diag):
    return (
        f'    <inertial>\n      <origin xyz="{_vec(*com)}"/>\n      <mass value="{_f(m)}"/>\n'
        f'      <inertia ixx="{_f(diag[0])}" iyy="{_f(diag[1])}" izz="{_f(diag[2])}" '
        f'ixy="0" ixz="0" iyz="0"/>\n    </inertial>\n'
    )


def _geometry(kind, xyz, size, material, name="", friction=None, rpy=(0, 0, 0)):
    if kind == "cylinder":
        g = f'<cylinder radius="{_f(size[0])}" length="{_f(size[1])}"/>'
    elif kind == "sphere":
        g = f'<sphere radius="{_f(size[0])}"/>'
    else:
        g = f'<box size="{_vec(*size)}"/>'
    out = ""
    for tag in ("visual", "collision"):
        named = f' name="{name}"' if name and tag == "collision" else ""
        out += (
            f'    <{tag}{named}>\n      <origin xyz="{_vec(*xyz)}"'
            + (f' rpy="{_vec(*rpy)}"' if any(rpy) else "")
            + f"/>\n      <geometry>{g}</geometry>\n"
        )
        if tag == "visual":
            out += f'      <material name="{material}"/>\n'
        elif friction is not None:
            out += (
                f'      <drake:proximity_properties><drake:mu_dynamic value="{_f(friction)}"/>'
                f'<drake:mu_static value="{_f(friction)}"/></drake:proximity_properties>\n'
            )
        out += f"    </{tag}>\n"
    return out


def _link(name, inertial="", shapes=()):
    body = inertial + "".join(
        _geometry(
            *s[:4], name=f"{name}_{i}", friction=s[4] if len(s) > 4 else None, rpy=s[5] if len(s) > 5 else (0, 0, 0)
        )
        for i, s in enumerate(shapes)
    )
    return f'  <link name="{name}">\n{body}  </link>\n'


def _joint(name, kind, parent, child, xyz=(0, 0, 0), rpy=(0, 0, 0), axis=None, limit=None):
    s = (
        f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n    <origin xyz="{_vec(*xyz)}" rpy="{_vec(*rpy)}"/>\n'
    )
    if axis is not None:
        s += f'    <axis xyz="{_vec(*axis)}"/>\n'
    if limit is not None:
        lo, hi, effort, vel = limit
        s += f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" velocity="{_f(vel)}"/>\n'
    s += "  </joint>\n"
    if limit is not None:
        s += (
            f'  <transmission type="SimpleTransmission" name="{name}_tr">\n'
            f'    <actuator name="{name}_motor"/>\n'
            f'    <joint name="{name}"/>\n    <mechanicalReduction>1</mechanicalReduction>\n'
            f"  </transmission>\n"
        )
    return s


def arm_xml(prefix: str, parent: str, xyz, arm: ArmGeometry = POWERCUBE_ARM) -> str:
    """Links, joints and collision filters of one arm with its gripper."""
    L1, L2, dT = arm.upper_arm, arm.forearm, arm.tcp_offset
    j4 = arm.joint4_fraction * L2
    j6 = arm.joint6_offset
    efforts = (70.0, 70.0, 35.0, 8.0, 8.0, 4.0)  # PR090 / PR070 / PW070 peak torques, N m
    vel = 1.5  # rad/s, PowerCube modules' rated speed
    n = [f"{prefix}_link{i}" for i in range(1, 7)]
    out = _link(f"{prefix}_arm_mount")
    out += _joint(f"{prefix}_arm_mount_weld", "fixed", parent, f"{prefix}_arm_mount", xyz=xyz)
    # Link 1: shoulder yaw module on the deck, with the shoulder-pitch module at the origin.
    out += _link(
        n[0],
        _inertial(LINK_MASSES[0], (0, 0, -0.02), _cyl_inertia(LINK_MASSES[0], 0.055, 0.1)),
        [
            (
                "cylinder",
                (0, 0, (BASE_HEIGHT - SHOULDER_Z) / 2 - 0.005),
                (0.05, SHOULDER_Z - BASE_HEIGHT - 0.01),
                "cube_grey",
            ),
            ("sphere", (0, 0, 0), (0.055,), "cube_grey"),
        ],
    )
    out += _joint(
        f"{prefix}_joint1",
        "revolute",
        f"{prefix}_arm_mount",
        n[0],
        axis=(0, 0, 1),
        limit=(arm.lower[0], arm.upper[0], efforts[0], vel),
    )
    # Link 2: upper arm.
    ua = L1 - 0.06 - 0.045
    out += _link(
        n[1],
        _inertial(LINK_MASSES[1], (0, 0, L1 / 2), _cyl_inertia(LINK_MASSES[1], 0.04, L1)),
        [("cylinder", (0, 0, 0.06 + ua / 2), (0.04, ua), "cube_blue"), ("sphere", (0, 0, L1), (0.045,), "cube_grey")],
    )
    out += _joint(
        f"{prefix}_joint2", "revolute", n[0], n[1], axis=(0, 1, 0), limit=(arm.lower[1], arm.upper[1], efforts[1], vel)
    )
    # Link 3: forearm up to joint 4.
    fa = j4 - 0.05
    out += _link(
        n[2],
        _inertial(LINK_MASSES[2], (0, 0, j4 / 2), _cyl_inertia(LINK_MASSES[2], 0.04, j4)),
        [("cylinder", (0, 0, 0.05 + fa / 2), (0.04, fa), "cube_blue")],
    )
    out += _joint(
        f"{prefix}_joint3",
        "revolute",
        n[1],
        n[2],
        xyz=(0, 0, L1),
        axis=(0, 1, 0),
        limit=(arm.lower[2], arm.upper[2], efforts[2], vel),
    )
    # Link 4: forearm roll module up to the wrist.
    wa = L2 - j4 - 0.04
    out += _link(
        n[3],
        _inertial(LINK_MASSES[3], (0, 0, wa / 2), _cyl_inertia(LINK_MASSES[3], 0.035, wa)),
        [("cylinder", (0, 0, wa / 2), (0.035, wa), "cube_grey")],
    )
    out += _joint(
        f"{prefix}_joint4",
        "revolute",
        n[2],
        n[3],
        xyz=(0, 0, j4),
        axis=(0, 0, 1),
        limit=(arm.lower[3], arm.upper[3], efforts[3], vel),
    )
    # Link 5: wrist pitch module centred on the wrist centre.
    out += _link(
        n[4],
        _inertial(LINK_MASSES[4], (0, 0, 0), _cyl_inertia(LINK_MASSES[4], 0.04, 0.08)),
        [("sphere", (0, 0, 0), (0.04,), "cube_grey")],
    )
    out += _joint(
        f"{prefix}_joint5",
        "revolute",
        n[3],
        n[4],
        xyz=(0, 0, L2 - j4),
        axis=(0, 1, 0),
        limit=(arm.lower[4], arm.upper[4], efforts[4], vel),
    )
    # Link 6: wrist roll with the PG70-style gripper body.
    # The gripper body ends where the 8 cm finger pads begin; the TCP is the pads' centre,
    # so the palm stays 4 cm behind the TCP, clear of a 3.5 cm cup radius.
    body_len = dT - j6 - FINGER_LENGTH / 2
    out += _link(
        n[5],
        _inertial(
            LINK_MASSES[5] + GRIPPER_MASS,
            (0, 0, body_len / 2),
            _box_inertia(LINK_MASSES[5] + GRIPPER_MASS, 0.06, 0.09, body_len),
        ),
        [("box", (0, 0, body_len / 2), (0.06, 0.09, body_len), "gripper_dark")],
    )
    out += _joint(
        f"{prefix}_joint6",
        "revolute",
        n[4],
        n[5],
        xyz=(0, 0, j6),
        axis=(0, 0, 1),
        limit=(arm.lower[5], arm.upper[5], efforts[5], vel),
    )
    # Fingers: jaws slide along +-y of link 6; the inner faces are `travel` off the centre.
    finger = (0.02, 0.01, FINGER_LENGTH)
    for side, sgn in (("left", 1.0), ("right", -1.0)):
        name = f"{prefix}_{side}_finger"
        c = (0, sgn * 0.005, FINGER_LENGTH / 2)
        out += _link(
            name,
            _inertial(FINGER_MASS, c, _box_inertia(FINGER_MASS, *finger)),
            [("box", c, finger, "finger_steel", 1.0)],
        )  # rubber pads, friction 1.0
        out += _joint(
            f"{name}_joint",
            "prismatic",
            n[5],
            name,
            xyz=(0, 0, body_len),
            axis=(0, sgn, 0),
            limit=(0.0, FINGER_TRAVEL, 40.0, 0.08),
        )
    # The TCP: between the finger pads, z along the approach direction.
    out += _link(f"{prefix}_tcp")
    out += _joint(f"{prefix}_tcp_weld", "fixed", n[5], f"{prefix}_tcp", xyz=(0, 0, dT - j6))
    # The wrist modules cannot reach each other within the joint limits; the gripper's
    # own parts touch by design when it closes.
    members = "".join(
        f'    <drake:member link="{x}"/>\n'
        for x in [n[3], n[4], n[5], f"{prefix}_left_finger", f"{prefix}_right_finger"]
    )
    out += (
        f'  <drake:collision_filter_group name="{prefix}_wrist">\n{members}'
        f'    <drake:ignored_collision_filter_group name="{prefix}_wrist"/>\n'
        f"  </drake:collision_filter_group>\n"
    )
    return out


MATERIALS = """  <material name="b21_red"><color rgba="0.65 0.12 0.1 1"/></material>
  <material name="deck_black"><color rgba="0.15 0.15 0.15 1"/></material>
  <material name="cube_grey"><color rgba="0.75 0.75 0.78 1"/></material>
  <material name="cube_blue"><color rgba="0.2 0.35 0.7 1"/></material>
  <material name="gripper_dark"><color rgba="0.3 0.3 0.32 1"/></material>
  <material name="finger_steel"><color rgba="0.85 0.85 0.85 1"/></material>
"""

HEADER = (
    '<?xml version="1.0"?>\n<!-- Generated by scripts/generate_models.py from '
    "arplace_drake/kinematics.py; do not edit by hand. -->\n"
)


def b21_urdf() -> str:
    out = HEADER + '<robot name="b21" xmlns:drake="http://drake.mit.edu">\n' + MATERIALS
    # The planar base: prismatic x, prismatic y, revolute theta (Drake actuates only
    # single-DOF joints, so a PlanarJoint could not be driven by PD control).
    out += _link("base_x_slider", _inertial(0.1, (0, 0, 0), (1e-4, 1e-4, 1e-4)))
    out += _link("base_y_slider", _inertial(0.1, (0, 0, 0), (1e-4, 1e-4, 1e-4)))
    out += _joint("base_x", "prismatic", "world", "base_x_slider", axis=(1, 0, 0), limit=(-20, 20, 2000, 0.9))
    out += _joint("base_y", "prismatic", "base_x_slider", "base_y_slider", axis=(0, 1, 0), limit=(-20, 20, 2000, 0.9))
    base = _inertial(BASE_MASS, (0, 0, 0.4), _cyl_inertia(BASE_MASS, BASE_RADIUS, BASE_HEIGHT))
    base += _geometry("cylinder", (0, 0, BASE_HEIGHT / 2), (BASE_RADIUS, BASE_HEIGHT), "b21_red", "base_body")
    # Top deck and a pan-tilt camera head at the front (visual only).
    base += (
        '    <visual>\n      <origin xyz="0 0 1.005"/>\n      <geometry><cylinder radius="0.25" '
        'length="0.01"/></geometry>\n      <material name="deck_black"/>\n    </visual>\n'
        '    <visual>\n      <origin xyz="0.16 0 1.08"/>\n      <geometry><box size="0.08 0.16 0.08"/>'
        '</geometry>\n      <material name="deck_black"/>\n    </visual>\n'
    )
    out += f'  <link name="base">\n{base}  </link>\n'
    out += _joint("base_theta", "continuous", "base_y_slider", "base", axis=(0, 0, 1))
    out += (
        '  <transmission type="SimpleTransmission" name="base_theta_tr">\n'
        '    <actuator name="base_theta_motor"/>\n    <joint name="base_theta"/>\n'
        "    <mechanicalReduction>1</mechanicalReduction>\n  </transmission>\n"
    )
    # Head camera frame, looking forward and down at the table.
    out += _link("camera")
    out += _joint("camera_weld", "fixed", "base", "camera", xyz=(0.2, 0, 1.12), rpy=(0, 0.6, 0))
    out += arm_xml("left", "base", (SHOULDER_X, SHOULDER_Y, SHOULDER_Z))
    out += arm_xml("right", "base", (SHOULDER_X, -SHOULDER_Y, SHOULDER_Z))
    # The shoulder modules sit on the deck.
    out += (
        '  <drake:collision_filter_group name="deck">\n    <drake:member link="base"/>\n'
        '    <drake:member link="left_link1"/>\n    <drake:member link="right_link1"/>\n'
        '    <drake:ignored_collision_filter_group name="deck"/>\n  </drake:collision_filter_group>\n'
    )
    return out + "</robot>\n"


def arm_urdf() -> str:
    """One arm and gripper on its own, mount frame welded to the world, for IK."""
    out = HEADER + '<robot name="powercube_arm" xmlns:drake="http://drake.mit.edu">\n' + MATERIALS
    out += arm_xml("arm", "world", (0.0, 0.0, 0.0))
    return out + "</robot>\n"


# ---------------------------------------------------------------------------------------
# The second robot: a rectangular omnidirectional base (Clearpath Ridgeback class) carrying
# one 7-DOF arm with a parallel-jaw hand (Franka Emika Panda class). Two model files: the
# robot description (models/robots/ridgeback_panda.yaml) mounts the arm on the base.

# Base: 0.96 x 0.793 x 0.296 m, 135 kg (Clearpath Ridgeback data sheet); a camera mast at the back.
RB_SIZE = (0.96, 0.793, 0.296)
RB_MASS = 135.0
# The arm's base sits on the deck, towards the front: a Panda-class arm reaches a horizontal
# side grasp only with its shoulder well below the grasp (at the table's height, 0.8 m, the
# grasp is 0.5 m above the arm's base plate here).
RB_ARM_MOUNT = (0.25, 0.0, 0.30)
RB_CAMERA = (-0.30, 0.0, 1.35)  # on the mast, looking forward and down
# Panda kinematics (Franka Emika, FCI documentation, "Robot and interface specifications":
# the joint frames' offsets in metres and the joint limits in radians).
PANDA_JOINTS = (  # (xyz, rpy) of joint i in link i-1
    ((0, 0, 0.333), (0, 0, 0)),
    ((0, 0, 0), (-1.5707963267948966, 0, 0)),
    ((0, -0.316, 0), (1.5707963267948966, 0, 0)),
    ((0.0825, 0, 0), (1.5707963267948966, 0, 0)),
    ((-0.0825, 0.384, 0), (-1.5707963267948966, 0, 0)),
    ((0, 0, 0), (1.5707963267948966, 0, 0)),
    ((0.088, 0, 0), (1.5707963267948966, 0, 0)),
)
PANDA_LIMITS = (
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
)
PANDA_EFFORTS = (87, 87, 87, 87, 12, 12, 12)  # N m
PANDA_SPEEDS = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)  # rad/s
PANDA_MASSES = (2.9, 2.7, 2.0, 2.5, 3.0, 1.4, 0.5, 0.45)  # links 0-7, kg (about 18 kg in all)
PANDA_FLANGE = 0.107  # link 7 to the flange
HAND_MASS, HAND_TCP = 0.73, 0.1034  # the hand, and its TCP beyond the flange
HAND_FINGER_Z, FINGER_TRAVEL_PANDA, FINGER_LENGTH_PANDA = 0.0584, 0.04, 0.065
# Collision radii of the links' capsules: shoulder to elbow, and the slimmer wrist (links 5-7).
PANDA_RADIUS, PANDA_WRIST_RADIUS = 0.055, 0.042


def _segment(a, b, radius, material):
    """A cylinder from point a to point b (in the link frame), as a _link shape."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = float(np.linalg.norm(d))
    u = d / length
    pitch = float(np.arccos(np.clip(u[2], -1, 1)))
    yaw = float(np.arctan2(u[1], u[0]))
    # A cylinder's axis is z; rotate z onto u: Rz(yaw) Ry(pitch), as fixed-axis roll-pitch-yaw.
    return ("cylinder", tuple((a + b) / 2), (radius, length), material, None, (0.0, pitch, yaw))


def ridgeback_urdf() -> str:
    """The rectangular omnidirectional base with its camera mast; the arm mounts at ``arm_mount``."""
    out = (
        HEADER.replace("arplace_drake/kinematics.py", "scripts/generate_models.py")
        + '<robot name="ridgeback" xmlns:drake="http://drake.mit.edu">\n'
        + MATERIALS
        + '  <material name="rb_yellow"><color rgba="0.9 0.7 0.1 1"/></material>\n'
    )
    out += _link("base_x_slider", _inertial(0.1, (0, 0, 0), (1e-4, 1e-4, 1e-4)))
    out += _link("base_y_slider", _inertial(0.1, (0, 0, 0), (1e-4, 1e-4, 1e-4)))
    out += _joint("base_x", "prismatic", "world", "base_x_slider", axis=(1, 0, 0), limit=(-20, 20, 4000, 1.1))
    out += _joint("base_y", "prismatic", "base_x_slider", "base_y_slider", axis=(0, 1, 0), limit=(-20, 20, 4000, 1.1))
    x, y, z = RB_SIZE
    shapes = [
        ("box", (0, 0, z / 2), RB_SIZE, "rb_yellow"),
        (
            "box",
            (RB_ARM_MOUNT[0], 0, (z + RB_ARM_MOUNT[2]) / 2),
            (0.16, 0.16, RB_ARM_MOUNT[2] - z),
            "deck_black",
        ),  # the mounting plate
        ("cylinder", (RB_CAMERA[0], 0, (z + RB_CAMERA[2]) / 2), (0.03, RB_CAMERA[2] - z), "deck_black"),
    ]
    out += _link("base", _inertial(RB_MASS, (0, 0, 0.15), _box_inertia(RB_MASS, *RB_SIZE)), shapes)
    out += _joint("base_theta", "continuous", "base_y_slider", "base", axis=(0, 0, 1))
    out += (
        '  <transmission type="SimpleTransmission" name="base_theta_tr">\n'
        '    <actuator name="base_theta_motor"/>\n    <joint name="base_theta"/>\n'
        "    <mechanicalReduction>1</mechanicalReduction>\n  </transmission>\n"
    )
    out += _link("camera")
    out += _joint("camera_weld", "fixed", "base", "camera", xyz=RB_CAMERA, rpy=(0, 0.7, 0))
    out += _link("arm_mount")
    out += _joint("arm_mount_weld", "fixed", "base", "arm_mount", xyz=RB_ARM_MOUNT)
    return out + "</robot>\n"


def panda_urdf() -> str:
    """The 7-DOF arm and its hand, rooted at ``panda_link0`` (the mount frame A)."""
    out = (
        HEADER.replace("arplace_drake/kinematics.py", "scripts/generate_models.py")
        + '<robot name="panda" xmlns:drake="http://drake.mit.edu">\n'
        + MATERIALS
        + '  <material name="panda_white"><color rgba="0.92 0.92 0.92 1"/></material>\n'
    )
    for i in range(8):
        r = PANDA_RADIUS if i < 5 else PANDA_WRIST_RADIUS
        # Each link: a sphere at its joint and a capsule-like cylinder to the next joint.
        shapes = [("sphere", (0, 0, 0), (r,), "panda_white")]
        nxt = PANDA_JOINTS[i][0] if i < 7 else (0, 0, PANDA_FLANGE)
        if i == 0:
            shapes = [("cylinder", (0, 0, 0.07), (0.06, 0.14), "panda_white")]
        elif np.linalg.norm(nxt) > 1e-9:
            shapes.append(_segment((0, 0, 0), nxt, r * 0.9, "panda_white"))
        out += _link(f"panda_link{i}", _inertial(PANDA_MASSES[i], (0, 0, 0), (0.01, 0.01, 0.01)), shapes)
        if i < 7:
            xyz, rpy = PANDA_JOINTS[i]
            out += _joint(
                f"panda_joint{i + 1}",
                "revolute",
                f"panda_link{i}",
                f"panda_link{i + 1}",
                xyz=xyz,
                rpy=rpy,
                axis=(0, 0, 1),
                limit=(*PANDA_LIMITS[i], PANDA_EFFORTS[i], PANDA_SPEEDS[i]),
            )
    # The hand, turned -45 degrees about the flange's z; fingers slide along its y.
    out += _link(
        "panda_hand",
        _inertial(HAND_MASS, (0, 0, 0.03), _box_inertia(HAND_MASS, 0.05, 0.20, 0.06)),
        [("box", (0, 0, 0.03), (0.05, 0.20, 0.06), "gripper_dark")],
    )
    out += _joint(
        "panda_hand_weld",
        "fixed",
        "panda_link7",
        "panda_hand",
        xyz=(0, 0, PANDA_FLANGE),
        rpy=(0, 0, -0.7853981633974483),
    )
    # Simplified fingers: 6.5 cm pads whose inner faces are the jaws (the description's
    # gripper.pad_center and pad_half_length say where they lie about the TCP).
    finger = (0.02, 0.012, FINGER_LENGTH_PANDA)
    for k, (side, sgn) in enumerate((("left", 1.0), ("right", -1.0))):
        name = f"panda_{side}_finger"
        c = (0, sgn * 0.006, finger[2] / 2)
        out += _link(name, _inertial(0.015, c, _box_inertia(0.015, *finger)), [("box", c, finger, "finger_steel", 1.0)])
        out += _joint(
            f"panda_finger_joint{k + 1}",
            "prismatic",
            "panda_hand",
            name,
            xyz=(0, 0, HAND_FINGER_Z),
            axis=(0, sgn, 0),
            limit=(0.0, FINGER_TRAVEL_PANDA, 70.0, 0.2),
        )
    out += _link("panda_tcp")
    out += _joint("panda_tcp_weld", "fixed", "panda_hand", "panda_tcp", xyz=(0, 0, HAND_TCP))
    # Links two joints apart touch at the joint between them whatever the angles (the capsules'
    # ends overlap there), as in any capsule model of this arm: their pairs are filtered, and
    # the wrist, hand and fingers are one group.
    groups = {f"panda_links{i}": [f"panda_link{i}", f"panda_link{i + 1}", f"panda_link{i + 2}"] for i in range(5)}
    groups["panda_wrist"] = [
        "panda_link5",
        "panda_link6",
        "panda_link7",
        "panda_hand",
        "panda_left_finger",
        "panda_right_finger",
    ]
    for name, links in groups.items():
        members = "".join(f'    <drake:member link="{x}"/>\n' for x in links)
        out += (
            f'  <drake:collision_filter_group name="{name}">\n{members}'
            f'    <drake:ignored_collision_filter_group name="{name}"/>\n  </drake:collision_filter_group>\n'
        )
    return out + "</robot>\n"


def package_xml() -> str:
    """The ROS-style package manifest that `package://arplace/` resolves through.

    Its version is the package's one version, `arplace_drake._version.__version__`.
    """
    return f"""<?xml version="1.0"?>
<package format="2">
  <name>arplace</name>
  <version>{__version__}</version>
  <description>Models of arplace-drake: a B21-style mobile manipulator with two PowerCube-style arms, \
a Ridgeback-class base with a Panda-class 7-DOF arm, a kitchen table and a cup.</description>
  <maintainer email="dev@arplace-drake.invalid">arplace-drake developers</maintainer>
  <license>BSD-3-Clause</license>
</package>
"""


def write_all(models: pathlib.Path = MODELS) -> list[pathlib.Path]:
    files = {
        models / "b21.urdf": b21_urdf(),
        models / "powercube_arm.urdf": arm_urdf(),
        models / "ridgeback.urdf": ridgeback_urdf(),
        models / "panda_arm.urdf": panda_urdf(),
        models / "package.xml": package_xml(),
    }
    for path, text in files.items():
        path.write_text(text)
    return list(files)


if __name__ == "__main__":
    for p in write_all():
        print("wrote", p)
    print("arm reach", round(POWERCUBE_ARM.reach, 3), "m")
