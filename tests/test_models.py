"""The model files: no network, generated files current, DOFs, limits, reach."""

import pathlib
import subprocess

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from arplace_drake import packages
from arplace_drake import scene as dut
from arplace_drake.robot import MakeArmPlant, load_robot
from arplace_drake.table import CUP_HEIGHT, CUP_RADIUS, TABLE_HEIGHT, TABLE_SIZE

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_nothing_refers_to_the_downloaded_model_package():
    forbidden = "drake" + "_models"  # spelled apart so that this file does not match
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    hits = [f for f in files if (ROOT / f).is_file() and forbidden in (ROOT / f).read_text(errors="ignore")]
    assert hits == []


def test_generated_urdfs_are_current(tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("gen", ROOT / "scripts" / "generate_models.py")
    gen = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(gen)
    for path in gen.write_all(tmp_path):
        assert path.read_text() == (ROOT / "models" / path.name).read_text(), path.name


def test_package_url_resolves_from_installed_package():
    assert (packages.models_dir() / "package.xml").is_file()
    plant = MultibodyPlant(0.0)
    (robot,) = packages.MakeParser(plant).AddModels(url="package://arplace/b21.urdf")
    assert plant.HasBodyNamed("right_tcp", robot) or plant.HasFrameNamed("right_tcp", robot)


def test_degrees_of_freedom(scenario):
    _, models = dut.MakeSceneDiagram(scenario)
    plant = models.plant
    # 3 base + 2 x 6 arm + 2 x 2 fingers.
    (robot,) = models.robot_instances.all()
    assert plant.num_positions(robot) == 3 + 12 + 4
    assert plant.num_actuators() == 19
    # The cup is a free body.
    assert plant.num_positions(models.cup) == 7


# Joint limits as documented in models/README.md, degrees.
DOCUMENTED_LIMITS = [170, 115, 140, 170, 115, 170]


@pytest.mark.parametrize("arm", ["left", "right"])
def test_joint_limits_are_as_documented(scenario, arm):
    _, models = dut.MakeSceneDiagram(scenario)
    plant = models.plant
    for i, lim in enumerate(DOCUMENTED_LIMITS):
        j = plant.GetJointByName(f"{arm}_joint{i + 1}")
        assert np.rad2deg(j.position_upper_limits()[0]) == pytest.approx(lim)
        assert np.rad2deg(j.position_lower_limits()[0]) == pytest.approx(-lim)
    for side in ("left", "right"):
        j = plant.GetJointByName(f"{arm}_{side}_finger_joint")
        assert (j.position_lower_limits()[0], j.position_upper_limits()[0]) == (0.0, pytest.approx(0.04))


def test_reach_of_the_tcp_from_the_shoulder_matches_documentation():
    arm = MakeArmPlant()
    plant = arm.plant
    ctx = plant.CreateDefaultContext()
    rng = np.random.default_rng(7)
    lo, hi = plant.GetPositionLowerLimits(), plant.GetPositionUpperLimits()
    shoulder = plant.GetFrameByName("arm_link2")  # joint 2 axis passes the shoulder point
    far = 0.0
    for _ in range(20000):
        plant.SetPositions(ctx, rng.uniform(lo, hi))
        p = plant.CalcRelativeTransform(ctx, shoulder, arm.tcp_frame).translation()
        far = max(far, np.linalg.norm(p))
    assert far == pytest.approx(0.70, abs=0.02)  # documented reach: 0.70 m


def test_table_and_cup_constants_match_model_files(scenario):
    from pydrake.geometry import Box, Cylinder, Role

    diagram, models = dut.MakeSceneDiagram(scenario)
    plant = models.plant
    inspector = diagram.GetSubsystemByName("scene_graph").model_inspector()
    top = [
        g
        for g in inspector.GetGeometries(
            plant.GetBodyFrameIdOrThrow(plant.GetBodyByName("table").index()), Role.kProximity
        )
        if inspector.GetName(g).endswith("top")
    ]
    box = inspector.GetShape(top[0])
    assert isinstance(box, Box) and (box.width(), box.depth()) == pytest.approx(TABLE_SIZE)
    assert inspector.GetPoseInFrame(top[0]).translation()[2] + box.height() / 2 == pytest.approx(TABLE_HEIGHT)
    (cup_geom,) = inspector.GetGeometries(
        plant.GetBodyFrameIdOrThrow(plant.GetBodyByName("cup").index()), Role.kProximity
    )
    cyl = inspector.GetShape(cup_geom)
    assert isinstance(cyl, Cylinder) and (cyl.radius(), cyl.length()) == pytest.approx((CUP_RADIUS, CUP_HEIGHT))
    assert plant.GetBodyByName("cup").default_mass() == pytest.approx(0.2)


def test_camera_and_arm_mounts_are_where_models_readme_says():
    b21 = load_robot("b21")
    np.testing.assert_allclose(b21.camera_in_base, [0.2, 0.0, 1.12])
    np.testing.assert_allclose(b21.arm("right").X_BA[:3, 3], [0.15, -0.19, 1.04])
    np.testing.assert_allclose(b21.arm("left").X_BA[:3, 3], [0.15, 0.19, 1.04])
    rp = load_robot("ridgeback_panda")
    np.testing.assert_allclose(rp.camera_in_base, [-0.30, 0.0, 1.35])
    np.testing.assert_allclose(rp.arm("arm").X_BA[:3, 3], [0.25, 0.0, 0.30])
