"""The closed-loop episode diagram: one AdvanceTo runs a whole fetch, in contact simulation."""

import numpy as np
import pytest

from arplace_drake import frames, goals
from arplace_drake.config import ArplaceConfig, TablePose
from arplace_drake.learning.pdm import PointDistributionModel
from arplace_drake.probability_map import probability_map
from arplace_drake.scenario import load_scenario
from arplace_drake.systems.diagrams import MakeArplaceEpisode, run_episode
from arplace_drake.systems.episode import OUTCOMES, EpisodeConfig
from arplace_drake.table import training_tasks
from arplace_drake.trials import Outcome, TrialRunner

ANG = np.linspace(0, 2 * np.pi, 40, endpoint=False)


def _boundary(t):
    """Success regions in front of each cup, where the B21's right arm reaches (as in test_probability_map)."""
    x, y = t
    return np.column_stack([-0.1 + (0.3 + 0.2 * x) * np.cos(ANG), -0.55 + (0.1 + 0.5 * (-0.1 - y)) * np.sin(ANG)])


def meshcat_commands(html: str) -> bytes:
    """The Meshcat commands a static page replays (base64 msgpack payloads), concatenated."""
    import base64
    import re

    return b"".join(
        base64.b64decode(m) for m in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    )


def scene(true_cup=(0.0, -0.2), mean=None, cov=np.zeros((2, 2)), **changes):
    """The default scenario (the B21) with the true cup and the belief N(mean (default: the true cup), cov)."""
    import dataclasses

    sc = load_scenario().with_cup(true_cup).with_belief(true_cup if mean is None else mean, cov)
    return dataclasses.replace(sc, **changes)


@pytest.fixture(scope="module")
def pdm():
    tasks = np.array(training_tasks())
    return PointDistributionModel().fit([_boundary(t) for t in tasks], tasks)


@pytest.fixture(scope="module")
def runner():
    return TrialRunner()


def test_an_arplace_episode_goes_to_the_maps_best_cell_and_ends_with_an_outcome(pdm, runner):
    cup, cov = np.array([0.0, -0.2]), np.diag([0.0025, 0.0025])
    ep = MakeArplaceEpisode(scene(cup, cov=cov), pdm, "arplace", config=EpisodeConfig(arm="right"), runner=runner)
    result = run_episode(ep, seed=1)
    # The goal is chosen from the prior (look_at_start 0): the map's best cell, computed independently.
    np.testing.assert_allclose(result.goals[0], goals.arplace_goal(probability_map(pdm, cup, cov)))
    assert result.phase == "DONE" and result.outcome == "success", result
    assert result.replans == 0 and result.arm == "right"
    # The arm reached from the base turned to face the estimate, which the camera saw from close range.
    assert np.linalg.norm(np.subtract(result.estimate, cup)) < 0.01
    facing = frames.facing(result.goal[:2], frames.X_WO(TablePose(), result.estimate)[:2, 3])
    assert result.goal[2] == pytest.approx(facing[2], abs=1e-9)
    assert 5.0 < result.sim_seconds < 40.0


def test_a_goal_in_the_table_ends_the_episode_at_once_as_the_trials_do(runner):
    ep = MakeArplaceEpisode(load_scenario(), strategy="goal", goal=[0.0, -0.1], runner=runner)
    result = run_episode(ep)
    assert result.outcome == Outcome.BASE_GOAL_IN_COLLISION.value and result.sim_seconds < 0.5
    ctx = ep.diagram.CreateDefaultContext()
    assert ep.diagram.GetOutputPort("outcome").Eval(ctx)[0] == -1.0  # running, before any tick
    assert OUTCOMES[OUTCOMES.index(Outcome.SUCCESS)] is Outcome.SUCCESS


def test_online_episodes_replan_when_the_goal_moves_and_one_shot_ones_do_not(pdm, runner):
    true_cup, believed = np.array([0.25, -0.15]), np.array([-0.25, -0.3])  # a confident, wrong belief
    cov = np.diag([0.04, 0.04])
    results = {}
    for online in (False, True):
        ep = MakeArplaceEpisode(
            scene(true_cup, believed, cov),
            pdm,
            "arplace",
            runner=runner,
            config=EpisodeConfig(arm="right", online=online, replan_threshold=0.1, commit_distance=0.3),
        )
        results[online] = run_episode(ep, seed=2)
    one_shot, online = results[False], results[True]
    assert one_shot.replans == 0 and len(one_shot.goals) == 1
    assert online.replans >= 1 and len(online.goals) == online.replans + 1
    # The last goal is where the map of the sharpened belief puts it: near the true cup's best cell.
    best_for_true = goals.arplace_goal(probability_map(pdm, true_cup, np.diag([1e-4, 1e-4])))
    assert (
        np.linalg.norm(np.subtract(online.goals[-1], best_for_true))
        < np.linalg.norm(np.subtract(one_shot.goals[-1], best_for_true)) - 0.2
    )


def test_a_recording_of_the_episode_holds_the_robot_table_cup_and_map(pdm, runner, tmp_path):
    from arplace_drake.viz.meshcat import MakeMeshcat

    meshcat = MakeMeshcat()
    cup = np.array([0.0, -0.2])
    ep = MakeArplaceEpisode(
        scene(cup, cov=np.diag([0.0025, 0.0025]), arplace=ArplaceConfig(n_samples=32)),
        pdm,
        "arplace",
        runner=runner,
        meshcat=meshcat,
    )
    ep.visualizer.StartRecording(set_transforms_while_recording=False)
    result = run_episode(ep, seed=1)
    ep.visualizer.StopRecording()
    ep.visualizer.PublishRecording()
    commands = meshcat_commands(meshcat.StaticHtml())
    for path in (
        b"/drake/visualizer/b21/",
        b"/drake/visualizer/table/",
        b"/drake/visualizer/cup/",
        b"/drake/arplace/map",
        b"/drake/arplace/goal",
        b"animation",
    ):
        assert path in commands, path
    assert b"/drake/visualizer/nothing_of_the_kind" not in commands
    assert result.outcome is not None


def test_the_systems_have_readable_default_names_and_the_episode_names_its_parts(pdm, runner):
    from arplace_drake.systems import ArplaceGoalSelector, ArplaceSystem, CupCamera, CupLocalizer, FixedGoalSelector

    assert [
        s.get_name()
        for s in (ArplaceSystem(pdm), CupCamera(), CupLocalizer(), ArplaceGoalSelector(), FixedGoalSelector())
    ] == ["arplace", "cup_camera", "cup_localizer", "arplace_goal_selector", "fixed_goal_selector"]
    ep = MakeArplaceEpisode(load_scenario(), pdm, "arplace", runner=runner)
    names = {s.get_name() for s in ep.diagram.GetSystems()}
    assert {"arplace_station", "camera", "camera_noise", "localizer", "arplace", "arplace_goal", "supervisor"} <= names
    assert {"plant", "scene_graph", "perception", "robot_desired_state"} <= {
        s.get_name() for s in ep.station.diagram.GetSystems()
    }


def test_one_episode_diagram_runs_in_two_contexts_interleaved_as_it_does_serially(pdm, runner):
    """No system of the episode keeps state outside its context (no private plant context, no memo)."""
    from arplace_drake.systems import PrepareEpisodeSimulator

    cup, cov = np.array([0.05, -0.2]), np.diag([0.01, 0.01])

    def make():
        return MakeArplaceEpisode(
            scene(cup + [0.03, -0.02], cup, cov), pdm, "arplace", config=EpisodeConfig(arm="right"), runner=runner
        )

    serial = [run_episode(make(), seed=s) for s in (3, 4)]
    ep = make()
    sims = [PrepareEpisodeSimulator(ep, seed=s) for s in (3, 4)]
    for sim in sims:
        sim.Initialize()
    done = [False, False]
    t = 0.0
    while not all(done) and t < 60.0:
        t += 0.25
        for k, sim in enumerate(sims):
            if not done[k]:
                sim.AdvanceTo(t)
                ctx = ep.supervisor.GetMyContextFromRoot(sim.get_context())
                done[k] = ep.supervisor.GetOutputPort("outcome").Eval(ctx)[0] >= 0
    both = [ep.supervisor.result(ep.supervisor.GetMyContextFromRoot(sim.get_context())) for sim in sims]
    for a, b in zip(serial, both):
        for key in ("outcome", "detail", "goals", "arm", "replans"):
            assert getattr(a, key) == getattr(b, key), key
        np.testing.assert_allclose(a.estimate, b.estimate)
    assert {r.outcome for r in serial} <= set(o.value for o in OUTCOMES)


def test_a_users_diagram_of_station_and_chain_picks_the_maps_goal_for_a_table_anywhere():
    """The second robot at a table at (2, 1, 0.5 rad): the chain's goal is the map's best cell in that table's frame."""
    import math

    from pydrake.common import RandomGenerator
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource

    from arplace_drake.config import BasePose, CupOnTable
    from arplace_drake.learning.arplace_model import ArplaceModel
    from arplace_drake.packages import shipped_model
    from arplace_drake.scenario import ArplaceScenario, CupBelief
    from arplace_drake.systems import AddArplaceChain, MakeArplaceStation

    table = TablePose(2.0, 1.0, 0.5)
    start_W = frames.X_WS(table)[:2, :2] @ [0.0, -1.5] + [table.x, table.y]
    prior = np.diag([0.01, 0.01])
    scenario = ArplaceScenario(
        robot="ridgeback_panda",
        table=table,
        cup=CupOnTable(0.05, -0.2),
        robot_start=BasePose(float(start_W[0]), float(start_W[1]), table.yaw + math.pi / 2),
        belief=CupBelief([0.0, -0.15], prior.reshape(4).tolist()),
        fixed_offset=[0.1, -0.6],
    ).validate()
    model = ArplaceModel.load(shipped_model("ridgeback_panda"))
    builder = DiagramBuilder()
    station = MakeArplaceStation(scenario)
    builder.AddSystem(station.diagram)
    hold = builder.AddSystem(ConstantVectorSource(np.concatenate([station.pd.q_default, np.zeros(station.pd.n)])))
    builder.Connect(hold.get_output_port(), station.diagram.GetInputPort("desired_state"))
    chain = AddArplaceChain(builder, scenario, model, station=station)
    diagram = builder.Build()
    sim = Simulator(diagram)
    diagram.SetRandomContext(sim.get_mutable_context(), RandomGenerator(2))
    sim.get_mutable_context().SetTime(0.0)
    station.plant.SetPositions(
        station.plant.GetMyMutableContextFromRoot(sim.get_mutable_context()), station.plant.GetDefaultPositions()
    )
    sim.AdvanceTo(0.35)
    root = sim.get_context()
    loc = chain.localizer.GetMyContextFromRoot(root)
    mean = chain.localizer.GetOutputPort("cup_mean").Eval(loc)
    cov = chain.localizer.GetOutputPort("cup_covariance").Eval(loc).reshape(2, 2)
    assert np.linalg.norm(mean - [0.05, -0.2]) < 0.05 and np.trace(cov) < np.trace(prior)  # the camera saw the cup
    sel = chain.arplace_goal.GetMyContextFromRoot(root)
    pose = chain.arplace_goal.GetOutputPort("goal_pose").Eval(sel)
    ref = probability_map(model, mean, cov, table=table)
    np.testing.assert_allclose(pose[:2], goals.arplace_goal(ref), atol=1e-9)
    cup_W = frames.X_WO(table, mean)[:2, 3]
    assert pose[2] == pytest.approx(math.atan2(cup_W[1] - pose[1], cup_W[0] - pose[0]))
    # The goal lies on the table's robot side, in its own frame: in front of the edge, near the cup.
    goal_S = frames.world_to_table(table, pose[:2])
    assert goal_S[1] < -0.4 and abs(goal_S[0] - mean[0]) < 1.0
    # FIXED: the scenario's offset from the belief, clear of the table's edge by the robot's clearance
    # turned to face the cup (this rectangular base, turned, reaches farther than its front).
    fixed = chain.fixed_goal.GetOutputPort("base_goal").Eval(chain.fixed_goal.GetMyContextFromRoot(root))
    clearance = goals.robot_clearance(station.robot, scenario.task)
    np.testing.assert_allclose(fixed, goals.fixed_goal(mean, table, [0.1, -0.6], clearance))
    square = goals.fixed_goal(mean, table, [0.1, -0.6], station.robot.edge_clearance())
    assert frames.world_to_table(table, fixed)[1] < frames.world_to_table(table, square)[1] - 0.01
    assert chain.arplace.table == table
