"""Drake systems of arplace-drake (installed as ``arplace_drake.systems``).

The systems are thin shells over the tested functional core (the map, the goal rules, the
Kalman filter); their Calc methods call those functions, and the tests check that the
systems' outputs equal them. :mod:`arplace_drake.systems.chain` wires the ARPLACE chain into a
user's builder, :mod:`arplace_drake.systems.diagrams` a whole episode.
"""

from arplace_drake.systems.arplace_system import ArplaceSystem
from arplace_drake.systems.chain import AddArplaceChain, ArplaceChain
from arplace_drake.systems.cup_localizer import CupCamera, CupLocalizer
from arplace_drake.systems.diagrams import (
    ArplaceEpisode,
    MakeArplaceEpisode,
    PrepareEpisodeSimulator,
    SaveEpisodeRecording,
    run_episode,
)
from arplace_drake.systems.episode import EpisodeConfig, EpisodeResult, EpisodeSupervisor, Phase
from arplace_drake.systems.goal_selector import ArplaceGoalSelector, FixedGoalSelector, PoseGoalSelector
from arplace_drake.systems.perception import ProbabilityMapVisualizer, ScenePerception
from arplace_drake.systems.station import ArplaceStation, MakeArplaceStation

__all__ = [
    "AddArplaceChain",
    "ArplaceChain",
    "ArplaceEpisode",
    "ArplaceGoalSelector",
    "ArplaceStation",
    "ArplaceSystem",
    "CupCamera",
    "CupLocalizer",
    "EpisodeConfig",
    "EpisodeResult",
    "EpisodeSupervisor",
    "FixedGoalSelector",
    "MakeArplaceEpisode",
    "MakeArplaceStation",
    "Phase",
    "PoseGoalSelector",
    "PrepareEpisodeSimulator",
    "ProbabilityMapVisualizer",
    "SaveEpisodeRecording",
    "ScenePerception",
    "run_episode",
]
