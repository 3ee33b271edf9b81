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
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from arplace_drake import frames
from arplace_drake.config import TablePose
from arplace_drake.robot import Robot, load_robot
from arplace_drake.robot.control import AddRobotPdControl, drive_knots, manipulation_knots
from arplace_drake.scenario import ArplaceScenario
from arplace_drake.scene import AddScene
from arplace_drake.task import Task, load_task
from arplace_drake.trials.spec import Outcome

STEP = 0.002


class PhysicsJudge:
    """A reusable contact simulation of the manipulation part of a trial.

    Args:
        table: the table's pose.
        meshcat: draw (and record) the simulation here when given.
        robot: the robot (anything :func:`arplace_drake.robot.load_robot` takes; None: the B21).
        task: the task (anything :func:`arplace_drake.task.load_task` takes; None: the cup): its
            object, with its mass, is the free body the hand grasps.

    Raises:
        ModelError: a robot joint the judge must move has no actuator in the model.
    """

    def __init__(
        self,
        table: TablePose | None = None,
        meshcat=None,
        robot: Robot | str | None = None,
        task: Task | str | None = None,
    ):
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=STEP)
        plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
        self.table = table or TablePose()
        self.robot = load_robot(robot)
        self.task = load_task(task)
        self.models = AddScene(plant, ArplaceScenario(table=self.table), robot=self.robot, task=self.task)
        plant.Finalize()
        self._pd = AddRobotPdControl(builder, plant, self.models)
        starts, n, q0 = self._pd.starts, self._pd.n, self._pd.q_default
        self._source = builder.AddSystem(
            TrajectorySource(
                PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.column_stack([q0, q0])), output_derivative_order=1
            )
        )
        builder.Connect(self._source.get_output_port(), self._pd.desired_state)
        self.meshcat = meshcat
        # The MeshcatVisualizer drawing the simulation (None without meshcat): record with it.
        self.visualizer = (
            None
            if meshcat is None
            else MeshcatVisualizer.AddToBuilder(
                builder, scene_graph, meshcat, MeshcatVisualizerParams(role=Role.kIllustration)
            )
        )
        self.diagram = builder.Build()
        self.plant = plant
        self._n = n
        self._simulator = Simulator(self.diagram)
        self.sim_seconds = 0.0
        self.wall_seconds = 0.0
        self._q_default = q0
        self._starts = starts
        self._local = self._pd.local

    def trajectory(self, base_path, arm: str, arm_path: np.ndarray):
        """Knots (times, (n, K) robot positions): drive, reach, close, lift."""
        local = self._local[arm]
        times, knots = drive_knots(self.robot, arm, local, self._q_default, base_path, arm_path[0])
        more_t, more_q = manipulation_knots(
            self.robot, arm, local, self._q_default, base_path[-1], arm_path, t0=times[-1]
        )
        return np.concatenate([times, more_t]), np.column_stack([knots, more_q]), local

    def judge(self, base_path, arm: str, arm_path, i_pregrasp: int, cup_xy, table: TablePose, grasp: int = 0):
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
        task = self.task
        cup = self.plant.GetBodyByName(task.object_body, self.models.cup)
        if task.description.object.mass:
            cup.SetMass(pc, task.object_mass)
        self.plant.SetFreeBodyPose(pc, cup, frames.rigid(task.X_WO(table, cup_xy)))
        self.plant.SetFreeBodySpatialVelocity(pc, cup, _zero_velocity())
        locked = [
            self.plant.GetJointByName(j)
            for a in self.robot.description.arms
            if a.name != arm
            for j in (*a.joints, *a.mimic)
        ]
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
            z = cup.EvalPoseInWorld(pc).translation()[2] - task.surface_height
            lifted_once |= z > 0.03
        self.wall_seconds += time.perf_counter() - t_wall
        self.sim_seconds += t_end
        for j in locked:
            j.Unlock(pc)
        return grasp_outcome(self.plant, pc, self.models.cup, self.robot, arm, lifted_once, task, grasp)


def grasp_outcome(
    plant, plant_context, cup_instance, robot, arm: str, lifted_once: bool, task: Task | None = None, grasp: int = 0
) -> tuple[Outcome, str]:
    """The outcome of a grasp and lift, from the plant's state after the lift.

    Success: the object's bottom at least 5 cm above its support surface and its grasp point
    between the fingers. Otherwise ``cup_knocked_over`` (tilted by more than 30 degrees),
    ``cup_dropped`` (it was lifted at some point, then lost) or ``grasp_missed``.
    """
    task = load_task(task)
    X_WO = plant.GetBodyByName(task.object_body, cup_instance).EvalPoseInWorld(plant_context)
    X_WT = plant.GetFrameByName(robot.arms[arm].description.tcp_frame).CalcPoseInWorld(plant_context)
    return grasp_outcome_of_poses(X_WO, X_WT, robot.arms[arm].gripper, lifted_once, task, grasp)


def grasp_outcome_of_poses(
    X_WO, X_WT, gripper, lifted_once: bool, task: Task | None = None, grasp: int = 0
) -> tuple[Outcome, str]:
    """:func:`grasp_outcome` from the object's pose and the arm's TCP pose in the world (RigidTransforms)."""
    task = load_task(task)
    height = X_WO.translation()[2] - task.surface_height
    tilt = math.degrees(math.acos(np.clip(X_WO.rotation().matrix()[2, 2], -1.0, 1.0)))
    g = gripper
    p_T = X_WT.inverse() @ (X_WO.translation() + [0.0, 0.0, task.X_OT[grasp][2, 3]])
    # The cup's axis between the jaws (5 mm of play) and along the pads (3 cm of play).
    between = abs(p_T[1]) < g.half_width() + 0.005 and abs(p_T[2] - g.pad_center) < g.pad_half_length + 0.03
    if height >= 0.05 and between:
        return Outcome.SUCCESS, f"lifted {height * 100:.1f} cm"
    if tilt > 30.0:
        return Outcome.CUP_KNOCKED_OVER, f"the cup ended tilted by {tilt:.0f} degrees"
    if lifted_once:
        return Outcome.CUP_DROPPED, "the cup was lifted and slipped out"
    return Outcome.GRASP_MISSED, f"the cup stayed on the table ({height * 100:.1f} cm up)"


def _zero_velocity() -> SpatialVelocity:
    return SpatialVelocity(np.zeros(3), np.zeros(3))
