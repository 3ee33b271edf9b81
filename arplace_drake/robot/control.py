"""The robot's PD control in a Drake diagram, and the desired trajectories it tracks.

:func:`AddRobotPdControl` makes the plant PD-control every actuated joint of a robot (gains per
joint kind, set after Finalize as Drake requires) from one desired-state port; the knots
functions turn a base path and an arm path into the desired positions of that port's joints,
for the physics judge (:mod:`arplace_drake.trials.physics`) and the episode's supervisor alike.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, PassThrough

from arplace_drake.packages import ModelError

# PD gains per joint kind: arm joints, fingers, base translation and heading
# (N m/rad, N m s/rad; N/m, N s/m).
ARM_KP, ARM_KD = 4000.0, 80.0
# A prismatic arm joint's (a lift carrying the arm, a telescoping segment), N/m and N s/m: at
# ARM_KP's number in N/m the Stretch's lift sagged 1.9 cm under the arm's weight (no gravity
# compensation here); ten times as stiff it sags about 2 mm, damped near critically for ~8 kg.
ARM_KP_PRISMATIC, ARM_KD_PRISMATIC = 40000.0, 1000.0
FINGER_KP, FINGER_KD = 800.0, 10.0
# A revolute finger's gains: the prismatic ones at a lever of FINGER_LEVER (its pad's distance
# from the joint), so that it squeezes with about the same force, N m/rad and N m s/rad.
FINGER_LEVER = 0.05
FINGER_KP_REVOLUTE, FINGER_KD_REVOLUTE = FINGER_KP * FINGER_LEVER**2, FINGER_KD * FINGER_LEVER**2
BASE_KP, BASE_KD = 40000.0, 6000.0
# How far the arm lifts the cup after closing, metres.
LIFT = 0.10


@dataclasses.dataclass
class RobotPd:
    """What :func:`AddRobotPdControl` added: one desired-state input for the whole robot."""

    # The input port taking the desired [q; v] of the robot's one-DOF joints (2 n).
    desired_state: object
    # The plant position index of each of those joints, in order, and their number.
    starts: list
    n: int
    # Their default positions (the scene's start: tucked arms, open grippers).
    q_default: np.ndarray
    # Per arm, where its base and finger joints sit in that vector, and its configuration's slots
    # ("arm": an ArmSlots).
    local: dict


def AddRobotPdControl(builder: DiagramBuilder, plant, models) -> RobotPd:
    """PD control of every actuated joint of the robot by the plant, from one desired-state port.

    The plant (finalized) is PD-controlled joint by joint (gains per joint kind: arm, finger,
    base); a robot of several model instances gets one desired-state input each, all cut
    from one vector of the robot's one-DOF joints, exposed as ``desired_state`` of a
    PassThrough.

    Raises:
        ModelError: a joint of the base, an arm or a gripper that has no actuator.
    """
    robot = models.robot
    desc = robot.description
    fingers = {j for a in desc.arms for j in a.gripper.finger_joints}
    instances = models.robot_instances.all()
    # The robot's position vector here: its one-DOF joints, in the plant's position order.
    joints = sorted(
        (
            plant.get_joint(j)
            for m in instances
            for j in plant.GetJointIndices(m)
            if plant.get_joint(j).num_positions() == 1
        ),
        key=lambda j: j.position_start(),
    )
    starts = [j.position_start() for j in joints]
    n = len(joints)
    q0 = plant.GetDefaultPositions()[starts]
    desired = builder.AddNamedSystem("robot_desired_state", PassThrough(2 * n))
    actuated = set()
    for m in instances:
        acts = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(m)]
        if not acts:
            continue
        # Desired state of the instance's actuated joints, in actuator order, cut from [q; v].
        D = np.zeros((2 * len(acts), 2 * n))
        for r, act in enumerate(acts):
            name = act.joint().name()
            kp, kd = (
                (
                    (FINGER_KP_REVOLUTE, FINGER_KD_REVOLUTE)
                    if act.joint().type_name() == "revolute"
                    else (FINGER_KP, FINGER_KD)
                )
                if name in fingers
                else (BASE_KP, BASE_KD)
                if name in desc.base.joints
                else (ARM_KP_PRISMATIC, ARM_KD_PRISMATIC)
                if act.joint().type_name() == "prismatic"
                else (ARM_KP, ARM_KD)
            )
            act.set_controller_gains(PdControllerGains(p=kp, d=kd))
            c = starts.index(act.joint().position_start())
            D[r, c] = D[len(acts) + r, n + c] = 1.0
            actuated.add(act.joint().position_start())
        cut = builder.AddNamedSystem(f"desired_state_of_{plant.GetModelInstanceName(m)}", MatrixGain(D))
        builder.Connect(desired.get_output_port(), cut.get_input_port())
        builder.Connect(cut.get_output_port(), plant.get_desired_state_input_port(m))
    slots = models.arm_slots()
    for what, idx in (
        ("base", models.base_q),
        *((f"arm {a}", q) for a, q in models.arm_q.items()),
        *((f"arm {a}'s following (mimic)", f.followers.index) for a, f in slots.items()),
        *((f"fingers of arm {a}", q) for a, q in models.finger_q.items()),
    ):
        if not {int(i) for i in idx} <= actuated:
            raise ModelError(
                f"robot {robot.name}: the {what} joints need actuators (a <transmission> in URDF) for PD control"
            )
    local_slots = models.arm_slots(lambda name: starts.index(plant.GetJointByName(name).position_start()))
    local = {
        arm: {
            "base": [starts.index(int(i)) for i in models.base_q],
            "arm": local_slots[arm],
            "fingers": [starts.index(int(i)) for i in models.finger_q[arm]],
        }
        for arm in models.arm_q
    }
    return RobotPd(desired.get_input_port(), starts, n, q0, local)


def _robot_q(q_default, local, base, qa, fingers):
    q = q_default.copy()
    q[local["base"]] = base
    local["arm"].write(q, qa)
    q[local["fingers"]] = fingers
    return q


def drive_knots(robot, arm: str, local: dict, q_default: np.ndarray, base_path, q_arm) -> tuple[np.ndarray, np.ndarray]:
    """Knots (times from 0, (n, K) robot positions) of driving along a base path, then coming to rest.

    The arm (``local`` holds its indices) holds ``q_arm`` with its gripper open; each segment takes
    the longer of its distance at the base's speed and its turn at the turning speed (at
    least 50 ms).
    """
    g, base_desc = robot.arms[arm].gripper, robot.description.base
    base_path = np.atleast_2d(np.asarray(base_path, float))
    times, knots = [0.0], [_robot_q(q_default, local, base_path[0], q_arm, g.positions(g.open))]
    for a, b in zip(base_path, base_path[1:]):
        dt = max(np.linalg.norm(b[:2] - a[:2]) / base_desc.speed, abs(b[2] - a[2]) / base_desc.turn_speed, 0.05)
        times.append(times[-1] + dt)
        knots.append(_robot_q(q_default, local, b, q_arm, g.positions(g.open)))
    times.append(times[-1] + 0.5)  # come to rest
    knots.append(_robot_q(q_default, local, base_path[-1], q_arm, g.positions(g.open)))
    return np.array(times), np.column_stack(knots)


def manipulation_knots(
    robot, arm: str, local: dict, q_default: np.ndarray, base, arm_path, t0: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Knots (times after t0, (n, K) positions) of tracking the arm path, closing and lifting.

    The first knot is one arm step after t0 (the knot at t0 is the caller's last one, the
    arm at ``arm_path[0]``): the arm tracks its path at its speed (at least 50 ms a
    step), settles for 0.4 s, closes in 0.8 s, squeezes for 0.4 s, lifts the grasp pose by
    LIFT in 1 s (the nearest IK solution: the same family) and holds it for 0.6 s.
    """
    limb = robot.arms[arm]
    g = limb.gripper
    arm_path = np.asarray(arm_path, float)
    times, knots = [float(t0)], []
    for a, b in zip(arm_path, arm_path[1:]):
        times.append(times[-1] + max(np.abs(b - a).max() / limb.speed, 0.05))
        knots.append(_robot_q(q_default, local, base, b, g.positions(g.open)))
    q_grasp = arm_path[-1]
    times += [times[-1] + 0.4, times[-1] + 1.2, times[-1] + 1.6]  # settle, close, squeeze
    knots += [
        _robot_q(q_default, local, base, q_grasp, g.positions(g.open)),
        _robot_q(q_default, local, base, q_grasp, g.positions(g.closed)),
        _robot_q(q_default, local, base, q_grasp, g.positions(g.closed)),
    ]
    # Lift: the grasp pose raised by LIFT, in the same IK solution family (nearest solution).
    X_AT = limb.fk(q_grasp)
    X_AT[:3, 3] += limb.X_BA[:3, :3].T @ np.array([0.0, 0.0, LIFT])  # up in the world
    q_up = limb.ik_near(X_AT, q_grasp)
    q_up = q_grasp if q_up is None else q_up
    times += [times[-1] + 1.0, times[-1] + 1.6]
    knots += [
        _robot_q(q_default, local, base, q_up, g.positions(g.closed)),
        _robot_q(q_default, local, base, q_up, g.positions(g.closed)),
    ]
    return np.array(times[1:]), np.column_stack(knots)
