"""Scenario YAML: defaults, unknown keys, bad types and poses off the table."""

import math

import numpy as np
import pytest

from arplace_drake import scenario as dut


def test_defaults_load_and_validate():
    s = dut.load_scenario(data="{}")
    assert s.cup.y == -0.2 and s.arm == ""  # "": the robot's first arm (the B21's right)


def test_yaml_round_trip_of_a_full_scenario(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text(
        "table: {x: 1.0, y: 2.0, yaw: 0.5}\ncup: {x: 0.3, y: -0.1}\n"
        "robot_start: {x: 0.0, y: 0.0, theta: 1.0}\narm: left\n"
    )
    s = dut.load_scenario(p)
    assert (s.table.x, s.table.yaw, s.cup.x, s.robot_start.theta, s.arm) == (1.0, 0.5, 0.3, 1.0, "left")


def test_unknown_key_is_named():
    with pytest.raises(dut.ConfigError, match="cupp"):
        dut.load_scenario(data="cupp: {x: 0.0}")
    with pytest.raises(dut.ConfigError, match="z"):
        dut.load_scenario(data="cup: {x: 0.0, z: 1.0}")


def test_cup_off_the_table_names_the_pose():
    with pytest.raises(dut.ConfigError, match=r"scenario.cup pose \(x=0.7, y=0.0\) is off the table top"):
        dut.load_scenario(data="cup: {x: 0.7, y: 0.0}")
    # On the edge, the cup's footprint overhangs.
    with pytest.raises(dut.ConfigError, match="off the table top"):
        dut.load_scenario(data="cup: {x: 0.0, y: -0.38}")


@pytest.mark.parametrize(
    "text, where",
    [
        ("cup: {x: .nan}", "scenario.cup.x"),
        ("robot_start: {theta: .inf}", "scenario.robot_start.theta"),
    ],
)
def test_non_finite_numbers_are_named(text, where):
    with pytest.raises(dut.ConfigError, match=where):
        dut.load_scenario(data=text)


def test_wrong_type_and_bad_arm():
    with pytest.raises(dut.ConfigError, match=r"cup\.x must be a number, not .abc."):
        dut.load_scenario(data="cup: {x: abc}")
    with pytest.raises(dut.ConfigError, match="arm must"):
        dut.load_scenario(data="arm: 'mid dle'")
    from arplace_drake.robot import load_robot

    with pytest.raises(dut.ConfigError, match="arm 'middle' is not an arm of robot b21 .its arms: right, left."):
        dut.load_scenario(data="arm: middle", robot=load_robot())
    assert dut.load_scenario(data="arm: left", robot=load_robot()).arm == "left"


def test_missing_file_and_bad_yaml(tmp_path):
    with pytest.raises(dut.ConfigError, match="no YAML file at .*none.yaml"):
        dut.load_scenario(tmp_path / "none.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("cup: {x: [1, \n")
    with pytest.raises(dut.ConfigError, match=str(p)):
        dut.load_scenario(p)
    assert math.isfinite(dut.load_scenario().cup.x)


def test_the_readme_scenario_loads_as_drakes_yaml_load_typed_reads_it():
    """One scenario file, two loaders: ours (checked, parsed once) and Drake's, give the same scenario."""
    import pathlib
    import re

    from pydrake.common.yaml import yaml_load_typed

    readme = (pathlib.Path(__file__).parents[1] / "README.md").read_text()
    text = re.search(r"```yaml\n(robot: ridgeback_panda.*?)```", readme, re.S).group(1)
    ours = dut.load_scenario(data=text)
    drakes = yaml_load_typed(schema=dut.ArplaceScenario, data=text, defaults=dut.ArplaceScenario())
    assert ours == drakes
    assert (ours.robot, ours.table.yaw, ours.belief.mean, ours.arplace.n_samples) == (
        "ridgeback_panda",
        0.5,
        [0.0, -0.15],
        128,
    )
    np.testing.assert_array_equal(ours.prior_cov, np.diag([0.01, 0.01]))
    # Keys left out keep their defaults, inside nested schemas too; the belief defaults to the true cup.
    partial = dut.load_scenario(data="arplace: {n_samples: 64}\ncup: {x: 0.1}")
    assert partial.arplace.n_samples == 64 and partial.arplace.cell_size == dut.ArplaceConfig().cell_size
    np.testing.assert_array_equal(partial.prior_mean, [0.1, -0.2])


@pytest.mark.parametrize(
    "text, match",
    [
        ("belief: {covariance: [0.01, 0.02, 0.0, 0.01]}", "scenario.belief.covariance"),
        ("belief: {covariance: [-0.01, 0, 0, 0.01]}", "scenario.belief.covariance"),
        ("belief: {mean: [0.9, 0.0]}", "scenario.belief.mean .* off the table top"),
        ("belief: {mean: [0.1]}", "scenario.belief.mean must be"),
        ("fixed_offset: [0.1, -0.5, 3.0]", "scenario.fixed_offset must be"),
        ("robot: no_such_robot", "no_such_robot.*no such description file"),
        ("arplace: {n_samples: 100}", "power of two"),
        ("package_xmls: [missing/package.xml]", "package_xmls: no package.xml at .*missing/package.xml"),
    ],
)
def test_a_bad_scenario_value_is_named(text, match, tmp_path):
    p = tmp_path / "scenario.yaml"
    p.write_text(text + "\n")
    with pytest.raises(dut.ConfigError, match=match) as e:
        dut.load_scenario(p)
    assert str(p) in str(e.value)


def test_a_scenarios_robot_file_and_package_xmls_are_found_beside_it(tmp_path):
    """The second robot's description copied beside the scenario, its models named through a package.xml."""
    import pathlib
    import shutil

    from arplace_drake.packages import models_dir
    from arplace_drake.scenario import scenario_robot

    pkg = tmp_path / "my_models"
    pkg.mkdir()
    (pkg / "package.xml").write_text(
        '<?xml version="1.0"?>\n<package format="2"><name>my_models</name>'
        "<version>0.0.0</version><description>x</description>"
        '<maintainer email="a@b.c">a</maintainer><license>BSD</license></package>\n'
    )
    (tmp_path / "robots").mkdir()
    shutil.copy(models_dir() / "robots" / "ridgeback_panda.yaml", tmp_path / "robots" / "mine.yaml")
    (tmp_path / "scenario.yaml").write_text("robot: robots/mine.yaml\npackage_xmls: [my_models/package.xml]\n")
    sc = dut.load_scenario(tmp_path / "scenario.yaml")
    assert sc.robot == str(tmp_path / "robots" / "mine.yaml") and sc.package_xmls == [str(pkg / "package.xml")]
    robot = scenario_robot(sc)
    assert pathlib.Path(robot.description.packages["my_models"]) == pkg and robot.arm_names() == ["arm"]
