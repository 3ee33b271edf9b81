"""Judging a grasp by contact simulation: track the planned arm path, close, lift.

A discrete-time plant (2 ms, SAP contact) holds the robot, the table and the cup as a free
body. The robot's actuators are PD-controlled by the plant (gains set after Finalize, as
Drake requires); the desired state comes from a trajectory source whose trajectory is
replaced for each trial, so the diagram is built once per process. The base follows the
planned path under PD control of its x, y and theta joints (a path-following controller:
the path timed at the base speed), the arms tucked; then the arm tracks its path, the jaws
close and the arm lifts. The other arms are locked. Where the base comes to rest is where
the arm reaches from, tracking error included. Joints, speeds and the gripper come from the
robot's description; a robot of several model instances gets one desired-state input each,
all cut from one trajectory.

Success: after the lift the cup's bottom is at least 5 cm above the table and the cup is
between the fingers. Otherwise the cause is ``cup_knocked_over`` (tilted by more than 30
degrees), ``cup_dropped`` (it was lifted at some point, then lost) or ``grasp_missed``.
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, DiscreteContactApproximation
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import MatrixGain, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from arplace_drake import frames
from arplace_drake.config import TABLE_HEIGHT, Scenario, TablePose
from arplace_drake.packages import ModelError
from arplace_drake.robot import Robot, load_robot
from arplace_drake.scene import AddScene
from arplace_drake.trials.spec import Outcome

STEP = 0.002
# PD gains per joint kind: arm joints, fingers, base translation and heading
# (N m/rad, N m s/rad; N/m, N s/m).
ARM_KP, ARM_KD = 4000.0, 80.0
FINGER_KP, FINGER_KD = 800.0, 10.0
BASE_KP, BASE_KD = 40000.0, 6000.0
LIFT = 0.10


class PhysicsJudge:
    """A reusable contact simulation of the manipulation part of a trial.

    Args:
        table: the table's pose.
        meshcat: draw (and record) the simulation here when given.
        robot: the robot (anything :func:`arplace_drake.robot.load_robot` takes; None: the B21).

    Raises:
        ModelError: a robot joint the judge must move has no actuator in the model.
    """

    def __init__(self, table: TablePose | None = None, meshcat=None, robot: Robot | str | None = None):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=STEP)
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
        self.table = table or TablePose()
        self.robot = load_robot(robot)
        self.models = AddScene(plant, Scenario(table=self.table), robot=self.robot)
        plant.Finalize()
        desc = self.robot.description
        fingers = {j for a in desc.arms for j in a.gripper.finger_joints}
        instances = self.models.robot_instances.all()
        # The robot's position vector here: its one-DOF joints, in the plant's position order.
        joints = sorted((plant.get_joint(j) for m in instances for j in plant.GetJointIndices(m)
                         if plant.get_joint(j).num_positions() == 1), key=lambda j: j.position_start())
        starts = [j.position_start() for j in joints]
        n = len(joints)
        q0 = plant.GetDefaultPositions()[starts]
        self._source = builder.AddSystem(TrajectorySource(
            PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.column_stack([q0, q0])), output_derivative_order=1))
        actuated = set()
        for m in instances:
            acts = [plant.get_joint_actuator(i) for i in plant.GetJointActuatorIndices(m)]
            if not acts:
                continue
            # Desired state of the instance's actuated joints, in actuator order, cut from [q; v].
            D = np.zeros((2 * len(acts), 2 * n))
            for r, act in enumerate(acts):
                name = act.joint().name()
                kp, kd = ((FINGER_KP, FINGER_KD) if name in fingers else
                          (BASE_KP, BASE_KD) if name in desc.base.joints else (ARM_KP, ARM_KD))
                act.set_controller_gains(PdControllerGains(p=kp, d=kd))
                c = starts.index(act.joint().position_start())
                D[r, c] = D[len(acts) + r, n + c] = 1.0
                actuated.add(act.joint().position_start())
            cut = builder.AddSystem(MatrixGain(D))
            builder.Connect(self._source.get_output_port(), cut.get_input_port())
            builder.Connect(cut.get_output_port(), plant.get_desired_state_input_port(m))
        self.meshcat = meshcat
        if meshcat is not None:
            self._viz = MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat,
                                                       MeshcatVisualizerParams(role=Role.kIllustration))
        self.diagram = builder.Build()
        self.plant = plant
        self._n = n
        self._simulator = Simulator(self.diagram)
        self.sim_seconds = 0.0
        self.wall_seconds = 0.0
        # The robot's default positions, and where the base, each arm and its fingers sit in
        # the robot's position vector.
        self._q_default = q0
        self._starts = starts
        m = self.models
        for what, idx in (("base", m.base_q), *((f"arm {a}", q) for a, q in m.arm_q.items()),
                          *((f"fingers of arm {a}", q) for a, q in m.finger_q.items())):
            if not {int(i) for i in idx} <= actuated:
                raise ModelError(f"robot {self.robot.name}: the {what} joints need actuators (a <transmission> in "
                                 f"URDF) for the physics judge's PD control")
        self._local = {arm: {"base": [starts.index(int(i)) for i in m.base_q],
                             "arm": [starts.index(int(i)) for i in m.arm_q[arm]],
                             "fingers": [starts.index(int(i)) for i in m.finger_q[arm]]}
                       for arm in m.arm_q}

    def trajectory(self, base_path, arm: str, arm_path: np.ndarray):
        """Knots (times, (n, K) robot positions): drive, reach, close, lift."""
        local = self._local[arm]
        base = base_path[-1]
        limb, base_desc = self.robot.arms[arm], self.robot.description.base
        g = limb.gripper

        def robot_q(qa, fingers, b=base):
            q = self._q_default.copy()
            q[local["base"]] = b
            q[local["arm"]] = qa
            q[local["fingers"]] = fingers
            return q

        times, knots = [0.0], [robot_q(arm_path[0], g.open, base_path[0])]
        for a, b in zip(base_path, base_path[1:]):
            dt = max(np.linalg.norm(b[:2] - a[:2]) / base_desc.speed, abs(b[2] - a[2]) / base_desc.turn_speed, 0.05)
            times.append(times[-1] + dt)
            knots.append(robot_q(arm_path[0], g.open, b))
        times.append(times[-1] + 0.5)                          # come to rest
        knots.append(robot_q(arm_path[0], g.open))
        for a, b in zip(arm_path, arm_path[1:]):
            times.append(times[-1] + max(np.abs(b - a).max() / limb.speed, 0.05))
            knots.append(robot_q(b, g.open))
        q_grasp = arm_path[-1]
        times += [times[-1] + 0.4, times[-1] + 1.2, times[-1] + 1.6]        # settle, close, squeeze
        knots += [robot_q(q_grasp, g.open), robot_q(q_grasp, g.closed), robot_q(q_grasp, g.closed)]
        # Lift: the grasp pose raised by LIFT, in the same IK solution family (nearest solution).
        X_AT = limb.fk(q_grasp)
        X_AT[:3, 3] += limb.X_BA[:3, :3].T @ np.array([0.0, 0.0, LIFT])      # up in the world
        q_up = limb.ik_near(X_AT, q_grasp)
        q_up = q_grasp if q_up is None else q_up
        times += [times[-1] + 1.0, times[-1] + 1.6]
        knots += [robot_q(q_up, g.closed), robot_q(q_up, g.closed)]
        return np.array(times), np.column_stack(knots), local

    def judge(self, base_path, arm: str, arm_path, i_pregrasp: int, cup_xy, table: TablePose):
        """Simulates the trial from the start of the base path; returns (Outcome, detail).

        The arguments are those of :meth:`arplace_drake.trials.judges.KinematicJudge.judge`
        (the pre-grasp's index is not needed: the simulation sees every contact).
        """
        base_path = np.atleast_2d(np.asarray(base_path, float))
        times, knots, local = self.trajectory(base_path, arm, np.asarray(arm_path, float))
        self._source.UpdateTrajectory(PiecewisePolynomial.FirstOrderHold(times, knots))
        ctx = self._simulator.get_mutable_context()
        ctx.SetTime(0.0)
        self.diagram.SetDefaultContext(ctx)
        pc = self.plant.GetMyMutableContextFromRoot(ctx)
        q = self.plant.GetPositions(pc).copy()
        q[self._starts] = knots[:, 0]
        self.plant.SetPositions(pc, q)
        self.plant.SetVelocities(pc, np.zeros(self.plant.num_velocities()))
        cup = self.plant.GetBodyByName("cup", self.models.cup)
        self.plant.SetFreeBodyPose(pc, cup, frames.rigid(frames.X_WO(table, cup_xy)))
        self.plant.SetFreeBodySpatialVelocity(pc, cup, _zero_velocity())
        locked = [self.plant.GetJointByName(j) for a in self.robot.description.arms if a.name != arm
                  for j in a.joints]
        for j in locked:
            j.Lock(pc)
        self._simulator.Initialize()
        t_wall = time.perf_counter()
        lifted_once = False
        t_end = float(times[-1])
        t = 0.0
        while t < t_end - 1e-9:
            t = min(t + 0.25, t_end)
            self._simulator.AdvanceTo(t)
            z = cup.EvalPoseInWorld(pc).translation()[2] - TABLE_HEIGHT
            lifted_once |= z > 0.03
        self.wall_seconds += time.perf_counter() - t_wall
        self.sim_seconds += t_end
        for j in locked:
            j.Unlock(pc)
        X_WO = cup.EvalPoseInWorld(pc)
        height = X_WO.translation()[2] - TABLE_HEIGHT
        tilt = math.degrees(math.acos(np.clip(X_WO.rotation().matrix()[2, 2], -1.0, 1.0)))
        g = self.robot.arms[arm].gripper
        X_WT = self.plant.GetFrameByName(self.robot.arms[arm].description.tcp_frame).CalcPoseInWorld(pc)
        p_T = X_WT.inverse() @ (X_WO.translation() + [0.0, 0.0, 0.05])
        # The cup's axis between the jaws (5 mm of play) and along the pads (3 cm of play).
        between = abs(p_T[1]) < g.open + 0.005 and abs(p_T[2] - g.pad_center) < g.pad_half_length + 0.03
        if height >= 0.05 and between:
            return Outcome.SUCCESS, f"lifted {height * 100:.1f} cm"
        if tilt > 30.0:
            return Outcome.CUP_KNOCKED_OVER, f"the cup ended tilted by {tilt:.0f} degrees"
        if lifted_once:
            return Outcome.CUP_DROPPED, "the cup was lifted and slipped out"
        return Outcome.GRASP_MISSED, f"the cup stayed on the table ({height * 100:.1f} cm up)"


def _zero_velocity() -> SpatialVelocity:
    return SpatialVelocity(np.zeros(3), np.zeros(3))
