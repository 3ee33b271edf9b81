"""The scene: collision checking and a resting cup."""

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from arplace_drake import scene as dut
from arplace_drake.kinematics import forward_kinematics
from arplace_drake.packages import ModelError
from arplace_drake.robot import MakeArmPlant


def test_tuck_is_collision_free(checker):
    ck, models = checker
    q = models.robot_positions(base=(0.0, -1.5, np.pi / 2))
    assert ck.CheckConfigCollisionFree(q)


def test_base_overlapping_the_table_is_in_collision(checker):
    ck, models = checker
    # The table's front edge is at y = -0.4; the base radius is 0.26.
    assert not ck.CheckConfigCollisionFree(models.robot_positions(base=(0.0, -0.5, np.pi / 2)))
    assert ck.CheckConfigCollisionFree(models.robot_positions(base=(0.0, -0.7, np.pi / 2)))


def test_plant_tcp_matches_closed_form_forward_kinematics(scenario):
    _, models = dut.MakeSceneDiagram(scenario)
    plant = models.plant
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(1)
    for arm in models.robot.arm_names():
        A = plant.GetFrameByName(f"{arm}_arm_mount")
        T = plant.GetFrameByName(f"{arm}_tcp")
        for _ in range(50):
            q = plant.GetDefaultPositions()
            qa = rng.uniform(-2.0, 2.0, 6)
            q[models.arm_q[arm]] = qa
            plant.SetPositions(ctx, q)
            X = plant.CalcRelativeTransform(ctx, A, T).GetAsMatrix4()
            np.testing.assert_allclose(X, forward_kinematics(qa), atol=1e-12)


def test_cup_on_the_table_stays_put(scenario):
    diagram, models = dut.MakeSceneDiagram(scenario, time_step=0.001)
    ctx = diagram.CreateDefaultContext()
    pc = models.plant.GetMyContextFromRoot(ctx)
    cup = models.plant.GetBodyByName("cup", models.cup)
    z0 = cup.EvalPoseInWorld(pc).translation()[2]
    assert z0 == pytest.approx(0.75)
    Simulator(diagram, ctx).AdvanceTo(1.0)
    assert abs(cup.EvalPoseInWorld(pc).translation()[2] - z0) < 1e-3


def test_arm_model_without_named_frame_is_refused():
    with pytest.raises(ModelError, match="no frame named 'nope'"):
        MakeArmPlant(tcp_frame="nope")


def test_arm_model_that_does_not_parse_is_refused(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot")
    with pytest.raises(ModelError, match="cannot parse arm model"):
        MakeArmPlant(str(bad))
