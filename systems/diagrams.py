"""A whole fetch episode in one diagram: station + ARPLACE chain + supervisor, and running it.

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
from pydrake.common import RandomGenerator
from pydrake.geometry import Rgba, Sphere
from pydrake.math import RigidTransform
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder, EventStatus
from pydrake.systems.primitives import ConstantVectorSource

from arplace_drake.files import atomic_write_text
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.probability_map import probability_map
from arplace_drake.scenario import ArplaceScenario
from arplace_drake.systems.chain import AddArplaceChain, ArplaceChain
from arplace_drake.systems.episode import EpisodeConfig, EpisodeResult, EpisodeSupervisor
from arplace_drake.systems.perception import ProbabilityMapVisualizer
from arplace_drake.systems.station import ArplaceStation, MakeArplaceStation
from arplace_drake.task import load_task
from arplace_drake.trials.runner import TrialRunner
from arplace_drake.trials.spec import Outcome
from arplace_drake.viz.meshcat import (
    OUTCOME_HEIGHT,
    AddGoalToMeshcat,
    AddProbabilityMapToMeshcat,
    SetEpisodeCamera,
    SetSceneCamera,
    goal_radius_of,
    scene_focus,
    with_map_legend,
)


@dataclasses.dataclass
class ArplaceEpisode:
    """What :func:`MakeArplaceEpisode` built: the diagram and its systems by role."""

    diagram: Diagram
    station: ArplaceStation
    chain: ArplaceChain
    supervisor: EpisodeSupervisor
    scenario: ArplaceScenario
    # The system whose ``base_goal`` output the supervisor drives to.
    selector: object
    model: ArplaceModel | None = None
    map_visualizer: ProbabilityMapVisualizer | None = None

    @property
    def plant(self):
        """The station's plant."""
        return self.station.plant

    @property
    def robot(self):
        """The episode's robot."""
        return self.station.robot

    @property
    def visualizer(self):
        """The station's MeshcatVisualizer (None without a Meshcat)."""
        return self.station.visualizer


STRATEGIES = ("arplace", "fixed", "goal")


def MakeArplaceEpisode(
    scenario: ArplaceScenario,
    model: ArplaceModel | None = None,
    strategy: str = "arplace",
    *,
    goal=None,
    config: EpisodeConfig | None = None,
    meshcat=None,
    runner: TrialRunner | None = None,
    cache_dir=None,
) -> ArplaceEpisode:
    """A closed-loop fetch episode in one diagram: station + chain + supervisor.

    Args:
        scenario: the robot, the table, the *true* cup (table-top frame), the belief before the
            robot looks, the robot's start, the camera, the map's settings and FIXED's offset.
        model: the ARPLACE model, for ``strategy="arplace"`` (the map is drawn with any strategy).
        strategy: "arplace" (the map's best cell), "fixed" (FIXED at the scenario's offset, else
            the robot's a-priori one, from the belief) or "goal" (the given ``goal`` (x, y) in the world).
        goal: the base goal of ``strategy="goal"``.
        config: the episode's timing, arm, heading and least-commitment settings.
        meshcat: draw the simulation, the map and the goal here when given.
        runner: a trial runner for the robot and table to plan with (built when None).
        cache_dir: where the robot's capability map is kept (FIXED's a-priori offset).

    Returns:
        An :class:`ArplaceEpisode`; :func:`run_episode` runs it.
    """
    config = config or EpisodeConfig()
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be 'arplace', 'fixed' or 'goal', not {strategy!r}")
    if strategy == "arplace" and model is None:
        raise ValueError("strategy 'arplace' needs an ARPLACE model")
    if strategy == "goal" and goal is None:
        raise ValueError("strategy 'goal' needs goal (x, y) in the world frame")
    model = ArplaceModel.of(model) if model is not None else None
    builder = DiagramBuilder()
    station = MakeArplaceStation(scenario, meshcat)
    builder.AddSystem(station.diagram)
    robot, table = station.robot, scenario.table
    runner = runner or TrialRunner(table=table, robot=robot, camera=scenario.camera, task=scenario.task)
    if (runner.table.x, runner.table.y, runner.table.yaw) != (table.x, table.y, table.yaw):
        raise ValueError("the runner was built for another table pose")
    if runner.task.spec_name != load_task(scenario.task).spec_name:
        raise ValueError(f"the runner was built for task {runner.task.name}, not the scenario's")
    chain = AddArplaceChain(
        builder,
        scenario,
        model if strategy == "arplace" else None,
        fixed=strategy == "fixed",
        station=station,
        period=config.observe_period,
        selector_period=0.5,
        cache_dir=cache_dir,
    )
    if strategy == "arplace":
        selector = chain.arplace_goal
        goal_port, valid_port = selector.GetOutputPort("base_goal"), chain.arplace.GetOutputPort("valid")
    elif strategy == "fixed":
        selector = chain.fixed_goal
        goal_port, valid_port = selector.GetOutputPort("base_goal"), selector.GetOutputPort("goal_valid")
    else:
        selector = builder.AddNamedSystem("given_goal", ConstantVectorSource(np.asarray(goal, float)))
        goal_port = selector.get_output_port()
        valid_port = builder.AddNamedSystem("given_goal_valid", ConstantVectorSource([1.0])).get_output_port()

    ports = station.diagram
    supervisor = builder.AddNamedSystem(
        "supervisor", EpisodeSupervisor(runner, station.plant, station.models, station.pd, config)
    )
    builder.Connect(ports.GetOutputPort("plant_state"), supervisor.GetInputPort("plant_state"))
    builder.Connect(ports.GetOutputPort("body_poses"), supervisor.GetInputPort("body_poses"))
    builder.Connect(chain.localizer.GetOutputPort("cup_mean"), supervisor.GetInputPort("cup_mean"))
    builder.Connect(goal_port, supervisor.GetInputPort("base_goal"))
    builder.Connect(valid_port, supervisor.GetInputPort("goal_valid"))
    builder.Connect(supervisor.GetOutputPort("desired_state"), ports.GetInputPort("desired_state"))
    builder.ExportOutput(supervisor.GetOutputPort("outcome"), "outcome")
    builder.ExportOutput(supervisor.GetOutputPort("phase"), "phase")
    builder.ExportOutput(goal_port, "base_goal")
    builder.ExportOutput(chain.localizer.GetOutputPort("cup_mean"), "cup_mean")
    map_viz = None
    if meshcat is not None and chain.arplace is not None:
        map_viz = builder.AddNamedSystem(
            "map_visualizer", ProbabilityMapVisualizer(meshcat, goal_radius=goal_radius_of(robot))
        )
        builder.Connect(chain.arplace.GetOutputPort("probability_map"), map_viz.GetInputPort("probability_map"))
        builder.Connect(goal_port, map_viz.GetInputPort("base_goal"))
    diagram = builder.Build()
    diagram.set_name("arplace_episode")
    return ArplaceEpisode(diagram, station, chain, supervisor, scenario, selector, model, map_viz)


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
    sim.set_monitor(
        lambda c: (
            EventStatus.ReachedTermination(episode.supervisor, "episode over")
            if outcome.Eval(sup_ctx)[0] >= 0
            else EventStatus.DidNothing()
        )
    )
    return sim


def run_episode(
    episode: ArplaceEpisode, *, seed: int = 0, max_time: float = 90.0, realtime_rate: float = 0.0, simulator=None
) -> EpisodeResult:
    """Runs an episode to its outcome (or ``max_time``) with one ``AdvanceTo``; returns its result.

    Args:
        episode: from :func:`MakeArplaceEpisode`.
        seed: the camera noise's seed (Drake's random context).
        max_time: simulated seconds after which an unfinished episode is a ``timeout``.
        realtime_rate: 1 paces the simulation at real time (for a live Meshcat); 0 as fast
            as it goes.
        simulator: a Simulator of ``episode.diagram`` to reuse (built when None).

    Returns:
        The supervisor's :meth:`~EpisodeSupervisor.result`, with ``sim_seconds`` and ``wall_seconds``.
    """
    sim = PrepareEpisodeSimulator(episode, seed=seed, simulator=simulator)
    ctx = sim.get_mutable_context()
    sup_ctx = episode.supervisor.GetMyContextFromRoot(ctx)
    sim.set_target_realtime_rate(realtime_rate)
    sim.Initialize()
    wall = time.perf_counter()
    sim.AdvanceTo(max_time)
    result = episode.supervisor.result(sup_ctx)
    if result.outcome is None:
        result = dataclasses.replace(
            result, outcome=Outcome.TIMEOUT.value, detail=f"no outcome after {max_time:g} simulated seconds"
        )
    return dataclasses.replace(result, sim_seconds=float(ctx.get_time()), wall_seconds=time.perf_counter() - wall)


def run(
    *,
    scenario: ArplaceScenario,
    model: ArplaceModel | None = None,
    strategy: str = "arplace",
    goal=None,
    config: EpisodeConfig | None = None,
    seed: int = 0,
    meshcat=None,
    html=None,
    realtime_rate: float = 0.0,
    max_time: float = 90.0,
    cache_dir=None,
) -> EpisodeResult:
    """One fetch episode of a scenario, from building its diagram to its result (what ``arplace episode`` runs).

    Args:
        scenario: the robot, the table, the true cup, the belief, the start, the camera, the map.
        model: the ARPLACE model (for ``strategy="arplace"``).
        strategy: "arplace", "fixed" or "goal" (see :func:`MakeArplaceEpisode`).
        goal: the base goal (x, y) of ``strategy="goal"``.
        config: the episode's settings.
        seed: the camera noise's seed.
        meshcat: draw the episode here (live; and recorded, with ``html``).
        html: save the recording as a static Meshcat page here (needs ``meshcat``).
        realtime_rate: 1 paces the simulation at real time, for a live Meshcat.
        max_time: simulated seconds before an unfinished episode is a ``timeout``.
        cache_dir: where the robot's capability map is kept (FIXED's a-priori offset).
    """
    if html is not None and meshcat is None:
        raise ValueError("a recording (html) needs a meshcat")
    episode = MakeArplaceEpisode(
        scenario, model, strategy, goal=goal, config=config, meshcat=meshcat, cache_dir=cache_dir
    )
    if meshcat is not None:
        SetEpisodeCamera(meshcat, scenario.table, scenario.prior_mean)
        if html is not None:
            episode.visualizer.StartRecording(set_transforms_while_recording=False)
    result = run_episode(episode, seed=seed, realtime_rate=realtime_rate, max_time=max_time)
    if html is not None:
        SaveEpisodeRecording(episode, meshcat, html, result)
    return result


def SaveEpisodeRecording(episode: ArplaceEpisode, meshcat, path, result: EpisodeResult) -> None:
    """Ends the recording ``episode.visualizer`` started and saves the Meshcat page to ``path``.

    A page shows the last map drawn; with the episode's ARPLACE model it draws the map the
    (first) goal was chosen from, that of the scenario's belief, and the page gets the map's
    colour key.
    """
    episode.visualizer.StopRecording()
    episode.visualizer.PublishRecording()
    radius = goal_radius_of(episode.robot)
    sc, model = episode.scenario, episode.model
    if model is not None and result.goals:
        AddProbabilityMapToMeshcat(
            meshcat,
            probability_map(model, sc.prior_mean, sc.prior_cov, sc.arplace, sc.table, sc.task),
            goal=result.goals[0],
            goal_radius=radius,
        )
    elif result.goal is not None:
        AddGoalToMeshcat(meshcat, result.goal, radius)
    if result.goals:
        # The page opens on the goal the map chose and the cup it was chosen for.
        SetSceneCamera(meshcat, sc.table, scene_focus(sc.table, sc.prior_mean, result.goals[0]))
    # The outcome: a sphere over where the base ended (green success, red failure) and a line of text.
    success = result.outcome == Outcome.SUCCESS.value
    end = (result.base_path or [result.goal or [0.0, 0.0]])[-1]
    meshcat.SetObject("episode/outcome", Sphere(0.08), Rgba(0.1, 0.8, 0.2, 1) if success else Rgba(0.9, 0.1, 0.1, 1))
    meshcat.SetTransform("episode/outcome", RigidTransform([float(end[0]), float(end[1]), OUTCOME_HEIGHT]))
    notes = (
        f"red ring: the base goal; sphere over the robot: the outcome, <b>{html_escape(result.outcome)}</b> "
        f"({html_escape(str(result.detail))})"
    )
    title = "ARPLACE map the goal was chosen from: P(success)" if model is not None else "episode"
    atomic_write_text(
        path, with_map_legend(meshcat.StaticHtml(), title=title, notes=notes, colour_key=model is not None)
    )
