"""Diagram builders: the ARPLACE chain wired in a Drake diagram, in Drake's builder style.

:func:`AddArplaceChain` adds ``CupCamera`` -> ``CupLocalizer`` -> ``ArplaceSystem`` ->
``ArplaceGoalSelector`` (and ``FixedGoalSelector`` for comparison) to a user's builder;
:func:`MakeArplaceDemoDiagram` is the small closed diagram of ``scripts/embed_arplace.py``:
the chain fed by a constant true cup, a constant camera position and a Gaussian
``RandomSource`` for the camera noise.

The systems are thin shells over the tested functional core
(:mod:`arplace_drake.probability_map`, :mod:`arplace_drake.goals`,
:mod:`arplace_drake.localization`); the tests check that their outputs equal the functions'.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, RandomSource

from arplace_drake.probability_map import ArplaceConfig
from arplace_drake.systems.arplace_system import ArplaceSystem
from arplace_drake.systems.cup_localizer import CupCamera, CupLocalizer
from arplace_drake.systems.goal_selector import ArplaceGoalSelector, FixedGoalSelector


@dataclasses.dataclass
class ArplaceChain:
    """The systems :func:`AddArplaceChain` added, by role."""

    camera: CupCamera
    localizer: CupLocalizer
    arplace: ArplaceSystem
    arplace_goal: ArplaceGoalSelector
    fixed_goal: FixedGoalSelector


def AddArplaceChain(builder: DiagramBuilder, pdm, *, prior_mean, prior_cov, config: ArplaceConfig | None = None,
                    period: float = 0.1) -> ArplaceChain:
    """Adds the camera, the localiser, the map and both goal selectors, connected, to a builder.

    The camera's inputs (``true_cup``, ``camera_position``, ``noise``) are left for the caller
    to connect.
    """
    camera = builder.AddNamedSystem("camera", CupCamera())
    localizer = builder.AddNamedSystem("localizer", CupLocalizer(prior_mean, prior_cov, period=period))
    arplace = builder.AddNamedSystem("arplace", ArplaceSystem(pdm, config or ArplaceConfig()))
    select = builder.AddNamedSystem("arplace_goal", ArplaceGoalSelector())
    fixed = builder.AddNamedSystem("fixed_goal", FixedGoalSelector())
    builder.Connect(camera.GetOutputPort("observation"), localizer.GetInputPort("observation"))
    builder.Connect(camera.GetOutputPort("observation_sigma"), localizer.GetInputPort("observation_sigma"))
    builder.Connect(localizer.GetOutputPort("cup_mean"), arplace.GetInputPort("cup_mean"))
    builder.Connect(localizer.GetOutputPort("cup_covariance"), arplace.GetInputPort("cup_covariance"))
    builder.Connect(arplace.GetOutputPort("probability_map"), select.GetInputPort("probability_map"))
    builder.Connect(localizer.GetOutputPort("cup_mean"), fixed.GetInputPort("cup_mean"))
    return ArplaceChain(camera, localizer, arplace, select, fixed)


def MakeArplaceDemoDiagram(pdm, *, true_cup, camera_position, prior_mean, prior_cov,
                           seed: int = 0) -> tuple[Diagram, dict]:
    """The chain fed by constant sources and a Gaussian noise source; returns (diagram, systems).

    Exported outputs: ``base_goal`` (ARPLACE), ``fixed_base_goal``, ``probability_map``,
    ``cup_mean``, ``cup_covariance``.
    """
    builder = DiagramBuilder()
    cup = builder.AddNamedSystem("true_cup", ConstantVectorSource(np.asarray(true_cup, float)))
    cam_pos = builder.AddNamedSystem("camera_position", ConstantVectorSource(np.asarray(camera_position, float)))
    noise = builder.AddNamedSystem("noise", RandomSource(RandomDistribution.kGaussian, 2, 0.1))
    chain = AddArplaceChain(builder, pdm, prior_mean=prior_mean, prior_cov=prior_cov,
                            config=ArplaceConfig(random_seed=seed))
    builder.Connect(cup.get_output_port(), chain.camera.GetInputPort("true_cup"))
    builder.Connect(cam_pos.get_output_port(), chain.camera.GetInputPort("camera_position"))
    builder.Connect(noise.get_output_port(), chain.camera.GetInputPort("noise"))
    builder.ExportOutput(chain.arplace_goal.GetOutputPort("base_goal"), "base_goal")
    builder.ExportOutput(chain.fixed_goal.GetOutputPort("base_goal"), "fixed_base_goal")
    builder.ExportOutput(chain.arplace.GetOutputPort("probability_map"), "probability_map")
    builder.ExportOutput(chain.localizer.GetOutputPort("cup_mean"), "cup_mean")
    builder.ExportOutput(chain.localizer.GetOutputPort("cup_covariance"), "cup_covariance")
    return builder.Build(), dict(camera=chain.camera, localizer=chain.localizer, arplace=chain.arplace, noise=noise)
