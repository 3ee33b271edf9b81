"""Diagram builders in Drake's builder style: the ARPLACE chain and a whole fetch episode.

:func:`AddArplaceChain` adds ``CupCamera`` -> ``CupLocalizer`` -> ``ArplaceSystem`` ->
``ArplaceGoalSelector`` (and ``FixedGoalSelector`` for comparison) to a user's builder;
``arplace_drake.examples.embed`` is a small closed diagram around it to copy: the chain fed by
a constant true cup, a constant camera position and a Gaussian ``RandomSource`` for the
camera noise.

:func:`MakeArplaceEpisode` builds a closed-loop fetch episode: the robot, the table and the
cup in contact simulation (the physics judge's plant: SAP contact, PD control of every
actuated joint); :class:`~arplace_drake.systems.perception.ScenePerception` gives the
camera's position and the true cup from the plant's state; ``CupCamera`` ->
``CupLocalizer`` -> ``ArplaceSystem`` -> a goal selector (ARPLACE, FIXED, or a given goal);
and :class:`~arplace_drake.systems.episode.EpisodeSupervisor` plans with the trial runner's
planners and sends the desired state to the PD controllers. :func:`run_episode` runs one
with a single ``Simulator.AdvanceTo``, stopped by a monitor when the outcome is known.

The systems are thin shells over the tested functional core
(:mod:`arplace_drake.probability_map`, :mod:`arplace_drake.goals`,
:mod:`arplace_drake.localization`, the trial runner's stages); the tests check that their
outputs equal the functions'.
"""

from __future__ import annotations

import dataclasses
import time
from html import escape as html_escape

import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.geometry import Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import ConstantVectorSource, RandomSource

from arplace_drake.config import CupOnTable, Scenario, TablePose
from arplace_drake.files import atomic_write_text
from arplace_drake.localization import CameraConfig
from arplace_drake.probability_map import ArplaceConfig, probability_map
from arplace_drake.robot import load_robot
from arplace_drake.systems.arplace_system import ArplaceSystem
from arplace_drake.systems.cup_localizer import CupCamera, CupLocalizer
from arplace_drake.systems.episode import EpisodeConfig, EpisodeSupervisor
from arplace_drake.systems.goal_selector import ArplaceGoalSelector, FixedGoalSelector
from arplace_drake.systems.perception import ProbabilityMapVisualizer
from arplace_drake.systems.station import MakeArplaceStation
from arplace_drake.trials.runner import TrialRunner
from arplace_drake.trials.spec import Outcome
from arplace_drake.viz.meshcat import (
    OUTCOME_HEIGHT,
    AddGoalToMeshcat,
    AddProbabilityMapToMeshcat,
    SetSceneCamera,
    goal_radius_of,
    scene_focus,
    with_map_legend,
)


@dataclasses.dataclass
class ArplaceChain:
    """The systems :func:`AddArplaceChain` added, by role (None where not added)."""

    camera: CupCamera
    localizer: CupLocalizer
    arplace: ArplaceSystem | None
    arplace_goal: ArplaceGoalSelector | None
    fixed_goal: FixedGoalSelector
    # The camera noise source, when the chain was connected to a station.
    noise: object = None


def AddArplaceChain(builder: DiagramBuilder, pdm, *, prior_mean, prior_cov, config: ArplaceConfig | None = None,
                    table: TablePose | None = None, camera: CameraConfig | None = None, fixed_offset=None,
                    fixed_clearance: float | None = None, period: float = 0.1, selector_period: float = 0.05,
                    station=None) -> ArplaceChain:
    """Adds the camera, the localiser, the map and both goal selectors, connected, to a builder.

    The map's ``valid`` feeds the ARPLACE selector. Without a ``station`` the camera's inputs
    (``true_cup``, ``camera_position``, ``noise``) are left for the caller to connect; with one
    (:func:`arplace_drake.systems.station.MakeArplaceStation`, already added to the builder) they
    come from its ``true_cup`` and ``camera_position`` ports and a Gaussian ``RandomSource``
    (``camera_noise``, sampled every ``period``).

    Args:
        builder: your diagram's builder.
        pdm: the ARPLACE model (a fitted PDM, or one per arm; ``arplace_drake.packages.shipped_model``
            has one per built-in robot); None leaves the map and its selector out.
        prior_mean: the localiser's prior mean of the cup (x, y), table-top frame.
        prior_cov: its 2x2 covariance, m^2.
        config: the map's config.
        table: the table's pose (None: at the world's origin).
        camera: the camera's noise model.
        fixed_offset: FIXED's offset from the believed cup (your robot's a-priori rule:
            :func:`arplace_drake.goals.robot_fixed_offset`; None: the selector's default).
        fixed_clearance: FIXED's edge clearance (:attr:`arplace_drake.robot.Robot.edge_clearance`;
            None: the selector's default).
        period: the localiser's observation period, seconds.
        selector_period: how often the selectors hold a good goal, seconds.
        station: an :class:`~arplace_drake.systems.station.ArplaceStation` to connect the camera to.
    """
    table = table or TablePose()
    fixed_args = {k: v for k, v in (("offset", fixed_offset), ("clearance", fixed_clearance)) if v is not None}
    cam = builder.AddNamedSystem("camera", CupCamera(camera, table=table))
    localizer = builder.AddNamedSystem("localizer", CupLocalizer(prior_mean, prior_cov, period=period))
    fixed = builder.AddNamedSystem("fixed_goal", FixedGoalSelector(table, **fixed_args, period=selector_period))
    builder.Connect(cam.GetOutputPort("observation"), localizer.GetInputPort("observation"))
    builder.Connect(cam.GetOutputPort("observation_sigma"), localizer.GetInputPort("observation_sigma"))
    builder.Connect(localizer.GetOutputPort("cup_mean"), fixed.GetInputPort("cup_mean"))
    arplace = select = noise = None
    if pdm is not None:
        arplace = builder.AddNamedSystem("arplace", ArplaceSystem(pdm, config or ArplaceConfig(), table))
        select = builder.AddNamedSystem("arplace_goal", ArplaceGoalSelector(period=selector_period))
        builder.Connect(localizer.GetOutputPort("cup_mean"), arplace.GetInputPort("cup_mean"))
        builder.Connect(localizer.GetOutputPort("cup_covariance"), arplace.GetInputPort("cup_covariance"))
        builder.Connect(arplace.GetOutputPort("probability_map"), select.GetInputPort("probability_map"))
        builder.Connect(arplace.GetOutputPort("valid"), select.GetInputPort("valid"))
    if station is not None:
        noise = builder.AddNamedSystem("camera_noise", RandomSource(RandomDistribution.kGaussian, 2, period))
        builder.Connect(station.diagram.GetOutputPort("true_cup"), cam.GetInputPort("true_cup"))
        builder.Connect(station.diagram.GetOutputPort("camera_position"), cam.GetInputPort("camera_position"))
        builder.Connect(noise.get_output_port(), cam.GetInputPort("noise"))
    return ArplaceChain(cam, localizer, arplace, select, fixed, noise)


@dataclasses.dataclass
class ArplaceEpisode:
    """What :func:`MakeArplaceEpisode` built: the diagram and its systems by role."""

    diagram: object
    plant: object
    models: object
    supervisor: EpisodeSupervisor
    localizer: object
    arplace: object = None
    selector: object = None
    noise: object = None
    visualizer: object = None
    map_visualizer: object = None
    robot: object = None
    # The station the episode's plant, PD control and perception live in.
    station: object = None


def MakeArplaceEpisode(robot, scenario: Scenario, pdm=None, strategy: str = "arplace", *, prior_mean=None,
                       prior_cov=None, goal=None, fixed_offset=None, config: EpisodeConfig | None = None,
                       arplace_config: ArplaceConfig | None = None, camera: CameraConfig | None = None,
                       meshcat=None, runner: TrialRunner | None = None) -> ArplaceEpisode:
    """A closed-loop fetch episode in one diagram.

    Args:
        robot: the robot (anything :func:`arplace_drake.robot.load_robot` takes).
        scenario: the table, the *true* cup (table-top frame) and the robot's start.
        pdm: the fitted PDM (or one per arm) for ``strategy="arplace"``.
        strategy: "arplace" (the map's best cell), "fixed" (FIXED at ``fixed_offset`` from the
            belief) or "goal" (the given ``goal`` (x, y) in the world).
        prior_mean: the belief before any observation (table-top frame; default: the true cup).
        prior_cov: its 2x2 covariance, m^2 (default 0.01 I).
        goal: the base goal of ``strategy="goal"``.
        fixed_offset: FIXED's offset (table-top frame) from the believed cup, needed for
            "fixed" (:func:`arplace_drake.goals.robot_fixed_offset` gives the
            a-priori rule's from the robot's capability map).
        config: the episode's timing, arm, heading and least-commitment settings.
        arplace_config: the map's settings.
        camera: the camera's noise model.
        meshcat: draw the simulation, the map and the goal here when given.
        runner: a trial runner for the robot and table to plan with (built when None).

    Returns:
        An :class:`ArplaceEpisode`; :func:`run_episode` runs it.
    """
    robot = load_robot(robot)
    config = config or EpisodeConfig()
    table = scenario.table
    runner = runner or TrialRunner(table=table, robot=robot, camera=camera)
    if (runner.table.x, runner.table.y, runner.table.yaw) != (table.x, table.y, table.yaw):
        raise ValueError("the runner was built for another table pose")
    prior_mean = np.asarray([scenario.cup.x, scenario.cup.y] if prior_mean is None else prior_mean, float)
    prior_cov = np.asarray(np.diag([0.01, 0.01]) if prior_cov is None else prior_cov, float).reshape(2, 2)

    if strategy not in ("arplace", "fixed", "goal"):
        raise ValueError(f"strategy must be 'arplace', 'fixed' or 'goal', not {strategy!r}")
    if strategy == "arplace" and pdm is None:
        raise ValueError("strategy 'arplace' needs a fitted PDM")
    if strategy == "fixed" and fixed_offset is None:
        raise ValueError("strategy 'fixed' needs fixed_offset (goals.robot_fixed_offset gives the rule's)")
    if strategy == "goal" and goal is None:
        raise ValueError("strategy 'goal' needs goal (x, y) in the world frame")
    builder = DiagramBuilder()
    station = MakeArplaceStation(scenario, robot, meshcat)
    builder.AddSystem(station.diagram)
    plant, models, pd, ports = station.plant, station.models, station.pd, station.diagram
    chain = AddArplaceChain(builder, pdm if strategy == "arplace" else None, prior_mean=prior_mean,
                            prior_cov=prior_cov, config=arplace_config, table=table, camera=runner.camera,
                            fixed_offset=fixed_offset, fixed_clearance=robot.edge_clearance,
                            period=config.observe_period, selector_period=0.5, station=station)
    localizer, arplace, noise = chain.localizer, chain.arplace, chain.noise
    if strategy == "arplace":
        selector = chain.arplace_goal
        goal_port, valid_port = selector.GetOutputPort("base_goal"), arplace.GetOutputPort("valid")
    elif strategy == "fixed":
        selector = chain.fixed_goal
        goal_port = selector.GetOutputPort("base_goal")
        valid_port = builder.AddNamedSystem("fixed_goal_valid", ConstantVectorSource([1.0])).get_output_port()
    else:
        selector = builder.AddNamedSystem("given_goal", ConstantVectorSource(np.asarray(goal, float)))
        goal_port = selector.get_output_port()
        valid_port = builder.AddNamedSystem("given_goal_valid", ConstantVectorSource([1.0])).get_output_port()

    supervisor = builder.AddNamedSystem("supervisor", EpisodeSupervisor(runner, plant, models, pd, config))
    builder.Connect(ports.GetOutputPort("plant_state"), supervisor.GetInputPort("plant_state"))
    builder.Connect(ports.GetOutputPort("body_poses"), supervisor.GetInputPort("body_poses"))
    builder.Connect(localizer.GetOutputPort("cup_mean"), supervisor.GetInputPort("cup_mean"))
    builder.Connect(goal_port, supervisor.GetInputPort("base_goal"))
    builder.Connect(valid_port, supervisor.GetInputPort("goal_valid"))
    builder.Connect(supervisor.GetOutputPort("desired_state"), ports.GetInputPort("desired_state"))
    builder.ExportOutput(supervisor.GetOutputPort("outcome"), "outcome")
    builder.ExportOutput(supervisor.GetOutputPort("phase"), "phase")
    builder.ExportOutput(goal_port, "base_goal")
    builder.ExportOutput(localizer.GetOutputPort("cup_mean"), "cup_mean")
    viz, map_viz = station.visualizer, None
    if meshcat is not None:
        if arplace is not None:
            map_viz = builder.AddNamedSystem("map_visualizer", ProbabilityMapVisualizer(
                meshcat, goal_radius=goal_radius_of(robot)))
            builder.Connect(arplace.GetOutputPort("probability_map"), map_viz.GetInputPort("probability_map"))
            builder.Connect(goal_port, map_viz.GetInputPort("base_goal"))
    diagram = builder.Build()
    diagram.set_name("arplace_episode")
    return ArplaceEpisode(diagram, plant, models, supervisor, localizer, arplace, selector, noise, viz, map_viz,
                          robot, station)


def PrepareEpisodeSimulator(episode: ArplaceEpisode, *, seed: int = 0, simulator=None) -> Simulator:
    """A Simulator of the episode's diagram at its start (its own context), stopped when the outcome is set.

    The camera noise comes from ``seed``; the plant starts in its default state (the cup where the
    scenario puts it). Several simulators of one episode's diagram run independently: no system
    of the episode keeps state outside its context.
    """
    sim = simulator or Simulator(episode.diagram)
    ctx = sim.get_mutable_context()
    ctx.SetTime(0.0)
    episode.diagram.SetDefaultContext(ctx)
    episode.diagram.SetRandomContext(ctx, RandomGenerator(seed))
    # SetRandomContext may place free bodies; the cup starts where the scenario puts it.
    plant_ctx = episode.plant.GetMyMutableContextFromRoot(ctx)
    episode.plant.SetPositions(plant_ctx, episode.plant.GetDefaultPositions())
    episode.plant.SetVelocities(plant_ctx, np.zeros(episode.plant.num_velocities()))
    sup_ctx = episode.supervisor.GetMyContextFromRoot(ctx)
    outcome = episode.supervisor.GetOutputPort("outcome")
    sim.set_monitor(lambda c: EventStatus.ReachedTermination(episode.supervisor, "episode over")
                    if outcome.Eval(sup_ctx)[0] >= 0 else EventStatus.DidNothing())
    return sim


def run_episode(episode: ArplaceEpisode, *, seed: int = 0, max_time: float = 90.0, realtime_rate: float = 0.0,
                simulator=None) -> dict:
    """Runs an episode to its outcome (or ``max_time``) with one ``AdvanceTo``; returns its result.

    Args:
        episode: from :func:`MakeArplaceEpisode`.
        seed: the camera noise's seed (Drake's random context).
        max_time: simulated seconds after which an unfinished episode is a ``timeout``.
        realtime_rate: 1 paces the simulation at real time (for a live Meshcat); 0 as fast
            as it goes.
        simulator: a Simulator of ``episode.diagram`` to reuse (built when None).

    Returns:
        The supervisor's :meth:`~EpisodeSupervisor.result`, with ``sim_seconds``.
    """
    sim = PrepareEpisodeSimulator(episode, seed=seed, simulator=simulator)
    ctx = sim.get_mutable_context()
    sup_ctx = episode.supervisor.GetMyContextFromRoot(ctx)
    sim.set_target_realtime_rate(realtime_rate)
    sim.Initialize()
    wall = time.perf_counter()
    sim.AdvanceTo(max_time)
    result = episode.supervisor.result(sup_ctx)
    if result["outcome"] is None:
        result.update(outcome=Outcome.TIMEOUT.value, detail=f"no outcome after {max_time:g} simulated seconds")
    result.update(sim_seconds=float(ctx.get_time()), wall_seconds=time.perf_counter() - wall)
    return result


def SaveEpisodeRecording(episode: ArplaceEpisode, meshcat, path, result: dict, *, pdm=None, prior_mean=None,
                         prior_cov=None, table=None) -> None:
    """Ends the recording ``episode.visualizer`` started and saves the Meshcat page to ``path``.

    A page shows the last map drawn; with a ``pdm`` it draws the map the (first) goal was
    chosen from, that of the prior belief (``prior_mean``, ``prior_cov``, the ``table``), and
    the page gets the map's colour key.
    """
    episode.visualizer.StopRecording()
    episode.visualizer.PublishRecording()
    radius = goal_radius_of(episode.robot)
    if pdm is not None and result["goals"]:
        AddProbabilityMapToMeshcat(meshcat, probability_map(pdm, prior_mean, prior_cov, table=table),
                                   goal=result["goals"][0], goal_radius=radius)
    elif result.get("goal") is not None:
        AddGoalToMeshcat(meshcat, result["goal"], radius)
    if result["goals"] and prior_mean is not None and table is not None:
        # The page opens on the goal the map chose and the cup it was chosen for.
        SetSceneCamera(meshcat, table, scene_focus(table, prior_mean, result["goals"][0]))
    # The outcome: a sphere over where the base ended (green success, red failure) and a line of text.
    success = result["outcome"] == Outcome.SUCCESS.value
    end = (result.get("base_path") or [result.get("goal") or [0.0, 0.0]])[-1]
    meshcat.SetObject("episode/outcome", Sphere(0.08), Rgba(0.1, 0.8, 0.2, 1) if success else Rgba(0.9, 0.1, 0.1, 1))
    meshcat.SetTransform("episode/outcome", RigidTransform([float(end[0]), float(end[1]), OUTCOME_HEIGHT]))
    notes = (f"red ring: the base goal; sphere over the robot: the outcome, <b>{html_escape(result['outcome'])}</b> "
             f"({html_escape(str(result.get('detail', '')))})")
    title = "ARPLACE map the goal was chosen from: P(success)" if pdm is not None else "episode"
    atomic_write_text(path, with_map_legend(meshcat.StaticHtml(), title=title, notes=notes,
                                            colour_key=pdm is not None))


def episode_scenario(scenario: Scenario, true_cup) -> Scenario:
    """The scenario with the true cup at (x, y) of the table-top frame."""
    return dataclasses.replace(scenario, cup=CupOnTable(float(true_cup[0]), float(true_cup[1])))
