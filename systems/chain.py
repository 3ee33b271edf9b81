"""The ARPLACE chain in a user's diagram: camera, localiser, map and goal selectors, from the scenario.

:func:`AddArplaceChain` adds ``CupCamera`` -> ``CupLocalizer`` -> ``ArplaceSystem`` ->
``ArplaceGoalSelector`` (and ``FixedGoalSelector`` for comparison) to a user's builder;
``arplace_drake.examples.embed`` is a small closed diagram around it to copy: the chain fed by
a constant true cup, a constant camera position and a Gaussian ``RandomSource`` for the
camera noise.
"""

from __future__ import annotations

import dataclasses

from pydrake.common import RandomDistribution
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import RandomSource

from arplace_drake.goals import robot_clearance, scenario_fixed_offset
from arplace_drake.learning.arplace_model import ArplaceModel
from arplace_drake.scenario import ArplaceScenario, scenario_robot
from arplace_drake.systems.arplace_system import ArplaceSystem
from arplace_drake.systems.cup_localizer import CupCamera, CupLocalizer
from arplace_drake.systems.goal_selector import ArplaceGoalSelector, FixedGoalSelector
from arplace_drake.systems.station import ArplaceStation
from arplace_drake.task import load_task


@dataclasses.dataclass
class ArplaceChain:
    """The systems :func:`AddArplaceChain` added, by role (None where not added)."""

    camera: CupCamera
    localizer: CupLocalizer
    arplace: ArplaceSystem | None
    arplace_goal: ArplaceGoalSelector | None
    fixed_goal: FixedGoalSelector | None
    # The camera noise source, when the chain was connected to a station.
    noise: RandomSource | None = None


def AddArplaceChain(
    builder: DiagramBuilder,
    scenario: ArplaceScenario,
    model: ArplaceModel | None,
    *,
    fixed: bool = True,
    station: ArplaceStation | None = None,
    period: float = 0.1,
    selector_period: float = 0.05,
    cache_dir=None,
) -> ArplaceChain:
    """Adds the camera, the localiser, the map and the goal selectors, connected, to a builder.

    Everything the chain needs comes from the scenario: the table's pose (the map's frame),
    the camera's noise model, the belief (the localiser's prior), the map's settings, and
    FIXED's offset (the scenario's, else the robot's a-priori rule from its capability map,
    :func:`arplace_drake.goals.scenario_fixed_offset`) with the robot's edge clearance. The
    map's ``valid`` feeds the ARPLACE selector. Without a ``station`` the camera's inputs
    (``true_cup``, ``camera_position``, ``noise``) are left for the caller to connect; with one
    (:func:`arplace_drake.systems.station.MakeArplaceStation`, already added to the builder) they
    come from its ``true_cup`` and ``camera_position`` ports and a Gaussian ``RandomSource``
    (``camera_noise``, sampled every ``period``).

    Args:
        builder: your diagram's builder.
        scenario: the scenario (:func:`arplace_drake.scenario.load_scenario`).
        model: the robot's ARPLACE model (``arplace_drake.packages.shipped_model`` has one per
            built-in robot); None leaves the map and its selector out.
        fixed: add FIXED's selector (``fixed_goal``).
        station: an :class:`~arplace_drake.systems.station.ArplaceStation` to connect the camera to.
        period: the localiser's observation period, seconds.
        selector_period: how often the selectors hold a good goal, seconds.
        cache_dir: where the robot's capability map is kept, for FIXED's a-priori offset.

    Raises:
        ValueError: a model learnt for another task than the scenario's.
    """
    task = load_task(scenario.task)
    if model is not None and ArplaceModel.of(model).task != task.spec_name:
        raise ValueError(
            f"the ARPLACE model was learnt for task {ArplaceModel.of(model).task or 'cup'}, "
            f"not the scenario's {task.spec_name or 'cup'}"
        )
    table = scenario.table
    cam = builder.AddNamedSystem("camera", CupCamera(scenario.camera, table=table, task=scenario.task))
    localizer = builder.AddNamedSystem(
        "localizer", CupLocalizer(scenario.prior_mean, scenario.prior_cov, period=period)
    )
    builder.Connect(cam.GetOutputPort("observation"), localizer.GetInputPort("observation"))
    builder.Connect(cam.GetOutputPort("observation_sigma"), localizer.GetInputPort("observation_sigma"))
    arplace = select = noise = fixed_goal = None
    if fixed:
        robot = station.robot if station is not None else scenario_robot(scenario)
        offset = scenario_fixed_offset(scenario, robot, cache_dir=cache_dir)
        fixed_goal = builder.AddNamedSystem(
            "fixed_goal",
            FixedGoalSelector(
                table,
                offset=offset,
                clearance=robot_clearance(robot, scenario.task),
                period=selector_period,
                task=scenario.task,
            ),
        )
        builder.Connect(localizer.GetOutputPort("cup_mean"), fixed_goal.GetInputPort("cup_mean"))
    if model is not None:
        arplace = builder.AddNamedSystem("arplace", ArplaceSystem(model, scenario.arplace, table, scenario.task))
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
    return ArplaceChain(cam, localizer, arplace, select, fixed_goal, noise)
