"""Scenario YAML: defaults, unknown keys, bad types and poses off the table."""

import math

import pytest

from arplace_drake import config as dut


def test_defaults_load_and_validate():
    s = dut.load_scenario(data="{}")
    assert s.cup.y == -0.2 and s.arm == ""          # "": the robot's first arm (the B21's right)


def test_yaml_round_trip_of_a_full_scenario(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("table: {x: 1.0, y: 2.0, yaw: 0.5}\ncup: {x: 0.3, y: -0.1}\n"
                 "robot_start: {x: 0.0, y: 0.0, theta: 1.0}\narm: left\n")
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


@pytest.mark.parametrize("text, where", [
    ("cup: {x: .nan}", "scenario.cup.x"),
    ("robot_start: {theta: .inf}", "scenario.robot_start.theta"),
])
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
