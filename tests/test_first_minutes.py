"""The first ten minutes of a new user (issue 27): ARPLACE before any demo, views that show what
matters, help that shows every default, defaults that agree, systems a controller can use."""

import json
import logging
import os
import pathlib
import re
import subprocess
import sys

import numpy as np
import pytest
from support import command_parsers, make_robot, recorded_commands

from arplace_drake import goals
from arplace_drake.cli import build_parser
from arplace_drake.packages import models_dir, shipped_model
from arplace_drake.probability_map import ProbabilityMap

ROOT = pathlib.Path(__file__).resolve().parents[1]
EXE = [sys.executable, "-m", "arplace_drake.cli"]


# 1. ARPLACE works on a fresh install, before any demo.


@pytest.mark.parametrize("robot", ["b21", "ridgeback_panda"])
def test_every_built_in_robot_ships_a_calibrated_model(robot):
    from arplace_drake.learning.arplace_model import ArplaceModel

    path = shipped_model(robot)
    assert path is not None and path.is_relative_to(models_dir())
    model = ArplaceModel.load(path)
    assert model.calibration is not None and model.first.n_modes_ >= 1 and model.arms == [""]
    assert (models_dir() / "arplace" / "README.md").read_text().count(f"{robot}.npz") >= 1


def test_an_episode_runs_in_a_fresh_folder_with_the_shipped_model(tmp_path):
    html = tmp_path / "ep.html"
    p = subprocess.run(
        EXE + ["episode", "--cup", "0", "-0.2", "--cov", "0.01", "--html", str(html), "--json"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
        env={**os.environ, "ARPLACE_CACHE_DIR": str(tmp_path / "cache")},
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["outcome"] in {
        "success",
        "unreachable",
        "grasp_missed",
        "cup_knocked_over",
        "no_arm_path",
        "base_goal_in_collision",
        "cup_dropped",
        "no_base_path",
        "collision_during_execution",
    }
    assert not (tmp_path / "out").exists()  # nothing needed, nothing written but --html
    page = html.read_text()
    commands = recorded_commands(page)
    # The page shows the map, the goal ring, the outcome marker and the colour key.
    paths = {c.get("path", "") for c in commands}
    assert {"/drake/arplace/map", "/drake/arplace/goal/ring", "/drake/episode/outcome"} <= paths
    assert "P(success)" in page and out["outcome"] in page
    # The camera looks at a point between the goal and the cup (three.js is y-up: (x, z, -y)).
    (target,) = [c["value"] for c in commands if c.get("type") == "set_target"][-1:]
    t_W = np.array([target[0], -target[2]])
    goal = np.array(out["goals"][0][:2])
    cup = np.array([0.0, -0.2])  # the believed cup; the built-in table sits at the origin
    along = np.dot(t_W - goal, cup - goal) / np.dot(cup - goal, cup - goal)
    off = np.linalg.norm(goal + along * (cup - goal) - t_W)
    assert 0.2 < along < 0.8 and off < 0.05


def test_the_readme_embedding_snippet_runs_as_written(tmp_path):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    snippet = next(b for b in blocks if "AddArplaceChain" in b)
    p = subprocess.run([sys.executable, "-c", snippet], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "goal" in p.stdout


def test_the_installed_example_runs_with_the_shipped_model(tmp_path):
    p = subprocess.run(
        [sys.executable, "-m", "arplace_drake.examples.embed", "--cup", "0.1", "-0.2"],
        capture_output=True,
        text=True,
        timeout=600,
        cwd=tmp_path,
    )
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert np.linalg.norm(np.array(out["cup_mean"]) - [0.1, -0.2]) < 0.03


# 2. Views.


def test_the_scene_camera_looks_at_the_table_from_the_robots_side(tmp_path):
    html = tmp_path / "scene.html"
    p = subprocess.run(EXE + ["scene", "--html", str(html)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    commands = recorded_commands(html.read_text())
    (target,) = [c["value"] for c in commands if c.get("type") == "set_target"][-1:]
    (position,) = [c["value"] for c in commands if c.get("property") == "position"][-1:]
    t_W, cam_W = np.array([target[0], -target[2], target[1]]), np.array([position[0], -position[2], position[1]])
    # The built-in scene: the cup is at (0, -0.2) on the table at the origin; the view looks at the
    # point midway between it and the ARPLACE goal of the shipped model, which the page draws.
    from arplace_drake.learning.arplace_model import ArplaceModel
    from arplace_drake.probability_map import probability_map

    goal = goals.arplace_goal(probability_map(ArplaceModel.load(shipped_model("b21")), [0.0, -0.2], np.zeros((2, 2))))
    np.testing.assert_allclose(t_W[:2], (goal + [0.0, -0.2]) / 2, atol=1e-6)
    assert {"/drake/arplace/map", "/drake/arplace/goal/ring"} <= {c.get("path", "") for c in commands}
    assert cam_W[2] > 2.5  # high above the robot
    # The camera position is relative to the target in three.js's rotated camera frame; from the
    # robot's side (negative y), whatever its lateral offset.
    assert cam_W[1] < 0


# 3. Help and messages.


def test_every_option_of_every_command_shows_its_default_including_0_and_false():
    commands = list(command_parsers(build_parser()))
    shown = 0
    for path, sub in commands:
        assert sub.description, path  # every command describes itself
        text = sub.format_help()
        assert os.path.expanduser("~") not in text or os.path.expanduser("~") == "/", path
        formatter = sub._get_formatter()
        for action in sub._actions:
            if not action.option_strings or action.dest in ("help", "version") or action.required:
                continue
            help_text = formatter._get_help_string(action)
            if action.default is None:
                continue
            assert "default" in help_text, (path, action.dest, action.default)
            shown += 1
            if action.default in (0, False) and action.default is not None:
                assert re.search(r"default: (0|0\.0|False)\)", help_text % vars(action)), (path, action.dest)
    assert shown > 80


def test_the_cov_flag_has_one_default_everywhere():
    defaults = {}
    for path, sub in command_parsers(build_parser()):
        for action in sub._actions:
            if "--cov" in action.option_strings:
                defaults[path] = action.default
    assert len(defaults) >= 3 and set(defaults.values()) == {0.0}


def test_parser_warnings_of_a_model_are_one_line(tmp_path, caplog):
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    from arplace_drake.cli.app import configure_logging
    from arplace_drake.packages import MakeParser

    urdf = (models_dir() / "panda_arm.urdf").read_text()
    for j in (1, 2, 3):
        urdf = urdf.replace(
            f'<joint name="panda_joint{j}" type="revolute">',
            f'<joint name="panda_joint{j}" '
            f'type="revolute"><safety_controller k_velocity="1"/><calibration rising="0"/>',
        )
    (tmp_path / "arm.urdf").write_text(urdf)
    configure_logging(0)
    with caplog.at_level(logging.WARNING, logger="drake"):
        plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
        MakeParser(plant).AddModels(file_name=str(tmp_path / "arm.urdf"))
    lines = [r.getMessage() for r in caplog.records if "arm.urdf" in r.getMessage()]
    assert len(lines) == 1 and "-v" in lines[0]
    assert "'safety_controller'" in lines[0] or "'calibration'" in lines[0]
    configure_logging(1)  # -v: every warning
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="drake"):
        plant, _ = AddMultibodyPlantSceneGraph(DiagramBuilder(), 0.0)
        MakeParser(plant).AddModels(file_name=str(tmp_path / "arm.urdf"))
    assert len([r for r in caplog.records if "arm.urdf" in r.getMessage()]) == 6  # 2 tags x 3 joints
    configure_logging(0)


# 4. Defaults that agree.


def test_humans_learn_reads_what_the_demo_wrote_with_no_option(tmp_path):
    from arplace_drake import humans

    humans.load_or_simulate(tmp_path / "out" / "humans" / "seed-0")  # as arplace demo does
    p = subprocess.run(EXE + ["humans", "learn", "--json"], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert len(json.loads(p.stdout)["places"]) >= 1
    p = subprocess.run(
        EXE + ["humans", "simulate", "--seed", "2"], capture_output=True, text=True, timeout=300, cwd=tmp_path
    )
    assert p.returncode == 0 and (tmp_path / "out" / "humans" / "seed-2" / "tracks.csv").is_file()


def test_fixed_episodes_take_their_map_from_the_cache_and_write_nothing_into_it_but_maps(tmp_path):
    from arplace_drake.capability_map import build_or_load, config_for_arm
    from arplace_drake.robot import load_robot

    m = build_or_load(None, config_for_arm(load_robot("b21")), cache_dir=tmp_path)
    assert [p.relative_to(tmp_path).parts[0] for p in tmp_path.iterdir()] == ["capmaps"]
    assert build_or_load(None, config_for_arm(load_robot("b21")), cache_dir=tmp_path).hash == m.hash


# 5. Systems a controller can use.


def test_the_selector_gives_a_pose_facing_the_belief_and_is_valid_from_its_first_evaluation():
    from arplace_drake.systems import ArplaceGoalSelector

    v = np.zeros((9, 9))
    v[3:6, 2:5] = 0.8
    grid = ProbabilityMap((0.0, 0.0), 0.1, v, belief=(1.0, 1.5))
    sel = ArplaceGoalSelector()
    ctx = sel.CreateDefaultContext()
    sel.GetInputPort("probability_map").FixValue(ctx, grid)
    goal = sel.GetOutputPort("base_goal").Eval(ctx)
    pose = sel.GetOutputPort("goal_pose").Eval(ctx)
    np.testing.assert_allclose(goal, goals.arplace_goal(grid))
    np.testing.assert_allclose(pose[:2], goal)
    assert pose[2] == pytest.approx(np.arctan2(1.5 - goal[1], 1.0 - goal[0]))
    assert sel.GetOutputPort("goal_valid").Eval(ctx)[0] == 1.0  # no periodic update has run yet
    empty = sel.CreateDefaultContext()
    sel.GetInputPort("probability_map").FixValue(empty, ProbabilityMap.empty())
    assert sel.GetOutputPort("goal_valid").Eval(empty)[0] == 0.0


def test_the_kinematic_judge_says_what_it_checked():
    from arplace_drake.trials import TrialRunner, TrialSpec

    runner = TrialRunner(robot="b21")
    result = runner.run(TrialSpec(base_goal=[-0.19, -0.76], cup_mean=[0.0, -0.2], seed=0))
    assert result.outcome.value == "success"
    assert "kinematic check" in result.detail and "no contact simulated" in result.detail


def test_the_report_names_the_maps_voxel_size():
    from arplace_drake.report import capability_map_lines

    text = "\n".join(
        capability_map_lines(
            {"voxels": 10, "voxel_size": 0.1, "voxels_reachable": 5, "d_max": 50.0, "build_seconds": 1.0}
        )
    )
    assert "voxels of 10 cm" in text


def test_the_selector_reads_the_map_once_however_many_outputs_are_evaluated(monkeypatch):
    from arplace_drake.systems import ArplaceGoalSelector, goal_selector

    calls = []
    real = goal_selector.arplace_goal
    monkeypatch.setattr(goal_selector, "arplace_goal", lambda grid: calls.append(1) or real(grid))
    v = np.zeros((9, 9))
    v[3:6, 2:5] = 0.8
    sel = ArplaceGoalSelector()
    ctx = sel.CreateDefaultContext()
    sel.GetInputPort("probability_map").FixValue(ctx, ProbabilityMap((0.0, 0.0), 0.1, v, belief=(1.0, 1.5)))
    for port in ("base_goal", "goal_pose", "arm", "goal_probability", "goal_valid", "base_goal"):
        sel.GetOutputPort(port).Eval(ctx)
    assert len(calls) == 1


def test_a_robot_without_a_model_still_gets_its_scene_and_trial_pages(tmp_path):
    desc = make_robot(tmp_path / "r")  # a user's copy of the second robot: no shipped model
    p = subprocess.run(
        EXE + ["scene", "--robot", str(desc), "--html", str(tmp_path / "s.html")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 0 and "no map drawn" in p.stderr and (tmp_path / "s.html").is_file()
    p = subprocess.run(
        EXE
        + ["trial", "--robot", str(desc), "--arm", "arm", "--goal", "0.05", "-1.0", "--show", str(tmp_path / "t.html")],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=tmp_path,
    )
    assert p.returncode == 0 and "has no map" in p.stderr and (tmp_path / "t.html").is_file()
