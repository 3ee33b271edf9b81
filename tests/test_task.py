"""Tasks (issue 30): the cup as one task among others, grasp sets, furniture, obstacles, bad task files."""

import json
import math
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

from arplace_drake import frames, goals
from arplace_drake.config import TablePose
from arplace_drake.errors import ConfigError
from arplace_drake.grasp import SideGrasp
from arplace_drake.packages import models_dir
from arplace_drake.scenario import load_scenario
from arplace_drake.table import CUP_HEIGHT, CUP_RADIUS, TABLE_HEIGHT, TABLE_SIZE, training_tasks
from arplace_drake.task import BUILTIN_TASKS, load_task
from arplace_drake.task.description import GraspFamily, family_poses
from arplace_drake.task.geometry import Shape
from arplace_drake.trials import TrialRunner, TrialSpec
from arplace_drake.trials.spec import specs_around

TASKS = models_dir() / "tasks"

# Trial ids and outcomes computed at commit 011ccd0, before tasks existed (the cup task's must not change).
BEFORE_TASKS = [
    ("2f6473338a7b5ec0a09e", "unreachable"),
    ("951761377f7ffdd090b6", "success"),
    ("a8a6d456255dcc72a8ed", "base_goal_in_collision"),
    ("e5650e2a9d918430f626", "success"),
]
PANDA_BEFORE_TASKS = [("c1f34deebae3465739c3", "base_goal_in_collision"), ("2196a45980db4075d194", "unreachable")]


def test_the_cup_task_is_the_paper_cup_on_its_table():
    t = load_task("cup")
    assert t.spec_name == "" and load_task(None) is t and load_task("") is t
    assert t.surface_height == TABLE_HEIGHT and t.footprint == (-0.6, 0.6, -0.4, 0.4)
    assert (t.footprint[1] - t.footprint[0], t.footprint[3] - t.footprint[2]) == pytest.approx(TABLE_SIZE)
    assert t.front_edge == -TABLE_SIZE[1] / 2
    assert t.object_radius == CUP_RADIUS and t.object_height == pytest.approx(CUP_HEIGHT, abs=1e-15)
    assert np.array_equal(t.X_OT, SideGrasp().X_OT()) and t.standoffs.tolist() == [0.1, 0.1]
    assert t.grasp_numbers.tolist() == [0, 0]  # the two poses are one grasp
    assert t.description.positions == training_tasks() and t.obstacle_footprints == []
    assert t.grip_half_width.tolist() == [CUP_RADIUS] * 2 and t.grip_half_depth.tolist() == [CUP_RADIUS] * 2


def test_cup_trial_ids_and_outcomes_are_those_stored_before_tasks():
    specs = specs_around([0.1, -0.2], [[-0.3, -0.7], [-0.3, -0.55], [-0.3, -0.45], [0.0, -0.7]], range(4), cov=0.002)
    runner = TrialRunner()
    for spec, (trial_id, outcome) in zip(specs, BEFORE_TASKS, strict=True):
        assert spec.trial_id == trial_id and "task" not in json.loads(spec.to_json())
        result = runner.run(spec)
        assert result.outcome.value == outcome and "grasp" not in result.to_dict()
    panda = specs_around([-0.2, -0.3], [[0, -0.5], [0.2, -0.6]], [3, 4], robot="ridgeback_panda", arm="arm")
    assert [s.trial_id for s in panda] == [i for i, _ in PANDA_BEFORE_TASKS]


def test_grasp_families_hand_computed():
    side = family_poses(GraspFamily(kind="side", count=4, yaw_range=[0, 360], height=0.1))
    assert len(side) == 8
    # Yaw 0: the approach (z) along +x of O; x axis up, then down; y = z cross x.
    np.testing.assert_array_equal(side[0][:3, :3], [[0, 0, 1], [0, -1, 0], [1, 0, 0]])
    np.testing.assert_array_equal(side[1][:3, :3], [[0, 0, 1], [0, 1, 0], [-1, 0, 0]])
    np.testing.assert_array_equal(side[2][:3, 2], [0, 1, 0])  # yaw 90: along +y
    assert all(X[2, 3] == 0.1 and np.allclose(X[:3, :3].T @ X[:3, :3], np.eye(3)) for X in side)
    top = family_poses(GraspFamily(kind="top", count=2, yaw_range=[0, 180], height=0.04))
    np.testing.assert_array_equal(top[0][:3, 2], [0, 0, -1])  # approach straight down
    np.testing.assert_array_equal(top[0][:3, 1], [1, 0, 0])  # jaws across along x at yaw 0 ...
    np.testing.assert_array_equal(top[1][:3, 1], [0, 1, 0])  # ... and along y at yaw 90
    assert all(np.linalg.det(X[:3, :3]) == pytest.approx(1.0) for X in top)
    bottle = load_task("bottle_counter")
    assert len(bottle.X_OT) == 16 and bottle.grasp_numbers.tolist() == [k // 2 for k in range(16)]
    approach = bottle.X_OT[::2, :3, 2]
    angles = np.degrees(np.arctan2(approach[:, 1], approach[:, 0])) % 360
    np.testing.assert_allclose(angles, np.arange(0, 360, 45), atol=1e-9)


@pytest.mark.parametrize(
    "shape",
    [
        Shape(
            "box",
            np.array([[0.6, -0.8, 0, 0.1], [0.8, 0.6, 0, -0.2], [0, 0, 1, 0.3], [0, 0, 0, 1.0]]),
            np.array([0.05, 0.02, 0.1]),
        ),
        Shape(
            "cylinder",
            np.array([[1, 0, 0, 0.0], [0, 0, -1, 0.1], [0, 1, 0, 0.05], [0, 0, 0, 1.0]]),
            np.array([0.03, 0.08]),
        ),
        Shape("sphere", np.array([[1, 0, 0, 0.2], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]]), np.array([0.04])),
        Shape(
            "ellipsoid",
            np.array([[0.6, 0, -0.8, 0.1], [0, 1, 0, 0.2], [0.8, 0, 0.6, 1.0], [0, 0, 0, 1.0]]),
            np.array([0.02, 0.05, 0.1]),
        ),
    ],
)
def test_support_functions_against_sampled_points(shape):
    """The support function of a shape is the max of d . p over points sampled on it (a brute-force oracle)."""
    rng = np.random.default_rng(0)
    kind, (X, sizes) = shape.kind, (shape.X, shape.sizes)
    if kind == "box":
        local = rng.choice([-1.0, 1.0], (20000, 3)) * sizes  # the corners, many times
    elif kind == "cylinder":
        a = rng.uniform(0, 2 * np.pi, 200000)
        local = np.column_stack([sizes[0] * np.cos(a), sizes[0] * np.sin(a), rng.choice([-1, 1], a.size) * sizes[1]])
    else:  # a sphere, or an ellipsoid: the unit sphere scaled along the axes
        v = rng.normal(size=(200000, 3))
        local = v / np.linalg.norm(v, axis=1, keepdims=True) * (sizes if kind == "ellipsoid" else sizes[0])
    points = local @ X[:3, :3].T + X[:3, 3]
    for d in rng.normal(size=(20, 3)):
        d /= np.linalg.norm(d)
        assert shape.support(d) == pytest.approx(float(np.max(points @ d)), abs=2e-4)


def test_a_mesh_shape_is_measured_by_its_hull(tmp_path):
    """A mesh or convex collision shape (a robot's or a task model's) is its hull's vertices, posed."""
    from pydrake.geometry import Convex, Mesh

    from arplace_drake.task.geometry import _shape

    corners = np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.2, 0], [0, 0, 0.3], [0.02, 0.02, 0.02]])  # one inside
    obj = tmp_path / "tet.obj"
    obj.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in corners) + "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n")
    X = np.eye(4)
    X[:3, 3] = [1.0, 2.0, 3.0]
    for shape in (Mesh(str(obj)), Convex(str(obj))):
        s = _shape(shape, X)
        for d in np.random.default_rng(0).normal(size=(10, 3)):
            d /= np.linalg.norm(d)
            assert s.support(d) == pytest.approx(float(np.max((corners + X[:3, 3]) @ d)), abs=1e-9)


def test_builtin_tasks_measure_their_models():
    bottle, bowl, box = (load_task(n) for n in BUILTIN_TASKS[1:])
    assert (bottle.surface_height, bowl.surface_height, box.surface_height) == (0.9, 0.45, 0.8)
    assert bottle.object_radius == pytest.approx(0.03) and bottle.object_height == pytest.approx(0.22)
    assert bottle.obstacle_footprints == [pytest.approx((-1.5, 1.5, 0.3, 0.4))]  # the wall behind the counter
    # The bowl from above: 1.5 cm of it above the TCP (the pads must reach that far down), 3.5 cm across.
    assert bowl.grip_half_depth == pytest.approx([0.015] * 4) and bowl.grip_half_width == pytest.approx([0.035] * 4)
    # The box: 6 cm across its faces, sqrt(2) * 3 cm to its corners (its footprint's radius).
    assert box.grip_half_width == pytest.approx([0.03, 0.03]) and box.object_radius == pytest.approx(
        0.03 * math.sqrt(2)
    )
    chair = bowl.obstacle_footprints[0]  # turned a quarter turn about its centre at (0.85, -0.05)
    assert chair == pytest.approx((0.625, 1.075, -0.275, 0.175), abs=1e-6)
    assert bowl.furniture_name == "coffee_table" and box.object_body == "box"


def _user_task(tmp_path: pathlib.Path, edit=None, name="bottle_counter.yaml") -> pathlib.Path:
    """A copy of the bottle task and its models in a folder of the user's, edited."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    for f in ("counter.sdf", "bottle.sdf", "wall.sdf", name):
        shutil.copy(TASKS / f, tmp_path / f)
    path = tmp_path / name
    if edit:
        path.write_text(edit(path.read_text()))
    return path


BAD_TASKS = [
    # (edit of the bottle task file, what the one-line error must name)
    (
        lambda t: t.replace("region: {x: [-0.6, 0.6], y: [-0.3, 0.3]}", "region: {x: [-0.02, 0.02], y: [-0.3, 0.3]}"),
        r"region: the object .* cannot lie",
    ),
    (
        lambda t: t.replace("region: {x: [-0.6, 0.6], y: [-0.3, 0.3]}", "region: {x: [-0.6, 0.6], y: [-0.3, 0.6]}"),
        r"no surface of the furniture",
    ),
    (
        lambda t: t.replace("  - {kind: side, count: 8", "  # - {kind: side, count: 8").replace(
            "grasps:", "grasps: []"
        ),
        r"grasps: the grasp set is empty",
    ),
    (
        lambda t: t + "grasp_poses:\n  - {xyz: [0, 0, 0.1], rotation: [[1, 0, 0], [0, 2, 0], [0, 0, 1]]}\n",
        r"grasp_poses\[0\].rotation is not a rotation",
    ),
    (
        lambda t: t.replace("support_frame: counter_top", "support_frame: worktop"),
        r"furniture.support_frame: the model has no frame 'worktop'",
    ),
    (lambda t: t.replace("height: 0.10, standoff", "height: .nan, standoff"), r"grasps\[0\].height"),
    (lambda t: t.replace("model: bottle.sdf", "model: missing.sdf"), r"object.model"),
    (lambda t: t.replace("[-0.3, -0.2]", "[-0.3, -0.29]", 1), r"positions\[0\] pose .* is off the counter top"),
    (lambda t: t.replace("count: 8", "count: 0"), r"grasps\[0\].count"),
]


@pytest.mark.parametrize("edit,message", BAD_TASKS)
def test_bad_task_files_name_the_file_and_the_field(tmp_path, edit, message):
    good = load_task(_user_task(tmp_path))
    assert good.name == "bottle_counter" and len(good.X_OT) == 16  # the unedited copy loads
    (tmp_path / "bad").mkdir()
    path = _user_task(tmp_path / "bad", edit)
    with pytest.raises(ConfigError, match=message) as e:
        load_task(path)
    assert str(path) in str(e.value) and "\n" not in str(e.value)


def test_a_model_that_does_not_parse_is_named(tmp_path):
    path = _user_task(tmp_path)
    (tmp_path / "bottle.sdf").write_text("<sdf version='1.9'><model name='bottle'><link name='bottle'>")
    with pytest.raises(ConfigError, match=r"object.model: .*bottle.sdf does not parse"):
        load_task(path)


def test_a_user_task_is_named_by_its_content_not_its_path(tmp_path):
    (tmp_path / "a").mkdir(), (tmp_path / "b").mkdir()
    a, b = load_task(_user_task(tmp_path / "a")), load_task(_user_task(tmp_path / "b"))
    assert a.spec_name == b.spec_name and a.spec_name.startswith("bottle_counter@") and not a.builtin
    assert load_task(a.spec_name).spec_name == a.spec_name  # trial specs find it by that name
    (tmp_path / "c").mkdir()
    _user_task(tmp_path / "c")
    (tmp_path / "c" / "wall.sdf").write_text((TASKS / "wall.sdf").read_text().replace("3.0 0.1 2.0", "3.0 0.1 2.5"))
    assert load_task(tmp_path / "c" / "bottle_counter.yaml").spec_name != a.spec_name  # a model changed
    with pytest.raises(ConfigError, match="trial spec task"):
        TrialSpec(task="/etc/passwd").validate()  # a spec names a task by name, never by path


def test_an_obstacle_over_the_robots_start_is_refused(tmp_path):
    task = _user_task(
        tmp_path, lambda t: t.replace("pose: {x: 0.0, y: 0.35, yaw: 0.0}", "pose: {x: 0.0, y: -1.5, yaw: 0.0}")
    )
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(f"task: {task.name}\ncup: {{x: 0.0, y: -0.1}}\n")
    with pytest.raises(
        ConfigError, match=r"scenario.yaml: robot_start .* the bottle_counter task's furniture or an obstacle"
    ):
        load_scenario(scenario)
    _user_task(tmp_path / "free")  # the same task without the wall at the start
    scenario = tmp_path / "free" / "scenario.yaml"
    scenario.write_text("task: bottle_counter.yaml\ncup: {x: 0.0, y: -0.29}\n")  # 1 cm from the counter's edge
    with pytest.raises(ConfigError, match=r"scenario.cup pose \(x=0.0, y=-0.29\) is off the counter top"):
        load_scenario(scenario)
    scenario.write_text("task: bottle_counter.yaml\n")  # the default cup (0, -0.2) stands on the counter
    assert load_scenario(scenario).task == str(tmp_path / "free" / "bottle_counter.yaml")


def test_cli_refuses_a_bad_task_with_one_line_and_writes_nothing(tmp_path):
    bad = _user_task(tmp_path, lambda t: t.replace("support_frame: counter_top", "support_frame: worktop"))
    out = tmp_path / "trial.html"
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "arplace_drake.cli",
            "trial",
            "--task",
            str(bad),
            "--goal",
            "0.3",
            "-0.75",
            "--show",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2 and not out.exists()
    lines = [ln for ln in p.stderr.splitlines() if ln.strip() and "INFO" not in ln]
    assert len(lines) == 1 and "furniture.support_frame" in lines[0] and str(bad) in lines[0], p.stderr


def test_ik_over_the_grasp_set_takes_the_bottle_from_where_the_front_grasp_does_and_more(tmp_path):
    """IK over the 8-yaw set: every base goal of a grid from which the front grasp alone succeeds, and more, by
    other grasps of the set (measured: 12 against 11 of these 36 goals for the B21)."""
    front = load_task(
        _user_task(tmp_path, lambda t: t.replace("count: 8, yaw_range: [0, 360]", "count: 1, yaw_range: [90, 90]"))
    )
    offsets = [[dx, dy] for dx in np.arange(-0.6, 0.61, 0.15) for dy in (-0.45, -0.6, -0.75, -0.9)]
    ok, grasps = {}, set()
    for task in (load_task("bottle_counter"), front):
        specs = specs_around([0.0, -0.1], offsets, range(len(offsets)), task=task.spec_name)
        runner = TrialRunner(task=task)
        results = [runner.run(s) for s in specs]
        ok[task.name if task.builtin else "front"] = {k for k, r in enumerate(results) if r.success}
        grasps |= {r.to_dict().get("grasp", 0) for r in results if r.success and task.builtin}
    assert ok["front"] and ok["front"] < ok["bottle_counter"], ok
    assert grasps - {2} and grasps <= set(range(8))  # number 2 is the front grasp (yaw 90)


def test_the_box_is_lifted_off_the_shelf_in_contact_simulation():
    spec = TrialSpec(task="box_shelf", cup_mean=[0.0, -0.1], base_goal=[0.3, -0.65], judge="physics", seed=0)
    result = TrialRunner(task="box_shelf").run(spec)
    assert result.success and result.detail.startswith("lifted"), result.detail
    with pytest.raises(ConfigError, match="built for task box_shelf, not cup"):
        TrialRunner(task="box_shelf").run(TrialSpec())


def test_reachability_scores_pair_each_grasp_with_its_own_pregrasp():
    """A base position counts when one grasp and that grasp's own pre-grasp are reachable (a hand-made map)."""

    def reachable(X):  # approaching along +x: from x > -5 cm; along -x: from x > 5 cm (in O)
        a, x = X[0, 2], X[0, 3]
        return (a > 0 and x > -0.05) or (a < 0 and x > 0.05)

    class Map:
        def reachable_from_bases(self, xy, X_WO, X_BA, X_OT, per_pose=False, heading_offset=0.0):
            bits = np.array([[reachable(X) for X in X_OT]] * len(xy))
            return bits if per_pose else bits.any(1)

        def index_at(self, p):
            return np.full(len(p), 50.0)

    X_OT = np.eye(4)[None].repeat(2, 0)
    X_OT[:, :3, :3] = [[[0, 0, 1], [0, 1, 0], [-1, 0, 0]], [[0, 0, -1], [0, 1, 0], [1, 0, 0]]]  # approach +x, -x
    xy, args = np.array([[-0.5, 0.0], [-0.6, 0.0]]), (Map(), np.eye(4), X_OT, np.eye(4))
    # Grasp 0 is reached, its pre-grasp (10 cm back, x = -0.1) is not; grasp 1's pre-grasp is, grasp 1 is not.
    score, n = goals.reachability_scores(*args, xy, standoff=0.1, grasp_numbers=[0, 1])
    assert n == 0 and score.tolist() == [-1.0, -1.0]
    # Taken as one grasp's two equivalent frames (the cup's rule), a frame and a pre-grasp of either do.
    score, n = goals.reachability_scores(*args, xy, standoff=0.1)
    assert n == 2 and score.tolist() == [50.0, 50.0]
    # With grasp 0's pre-grasp where it is reached (no standoff), grasp 0 makes the positions feasible.
    score, n, best = goals.reachability_scores(*args, xy, standoff=[0.0, 0.1], grasp_numbers=[0, 1], best_grasp=True)
    assert n == 2 and best.tolist() == [0, 0]


def test_fixed_keeps_the_base_behind_each_tasks_front_edge():
    for name in BUILTIN_TASKS:
        task = load_task(name)
        goal = goals.fixed_goal([0.0, task.front_edge + 0.05], TablePose(), (0.0, 0.0), 0.3, task)
        assert goal[1] == pytest.approx(task.front_edge - 0.3)


def test_fixed_clearance_keeps_the_tucked_robot_off_the_furniture_checked_by_collision():
    """FIXED's clearance counts what of the robot is below the furniture's top: the B21's arms,
    folded at 1.05-1.25 m, pass over the table and the counter but meet the shelf. Oracle: Drake's
    collision checker with the robot tucked, facing the furniture: free at the clearance, in
    collision at the old 0.30 m and 6 cm nearer than the clearance."""
    from arplace_drake.robot import load_robot
    from arplace_drake.scene import SceneChecker

    robot = load_robot("b21")
    assert robot.edge_clearance() == 0.3
    for name, moved in [("cup", False), ("bottle_counter", False), ("box_shelf", True)]:
        task = load_task(name)
        clearance = robot.edge_clearance(task.furniture_top)
        assert (clearance > 0.3) == moved, name
        scenario = load_scenario(None)
        checker = SceneChecker(scenario, robot, task)

        def free(gap, task=task):
            xy = task.X_WO(scenario.table, (0.0, task.front_edge - gap))[:2, 3]
            return checker.free(checker.q([xy[0], xy[1], scenario.table.yaw + math.pi / 2]))

        assert free(clearance), name
        if moved:  # the old rule's clearance, and anything nearer than the arms' front, collides
            assert not free(0.3) and not free(clearance - 0.06)
    # Turned towards a cup off its side (FIXED's box offset is 29 cm lateral), the arms reach
    # farther towards the shelf: FIXED steps back until the turned robot is clear.
    cup = np.array([0.0, -0.1])
    goal = goals.fixed_goal(cup, scenario.table, (0.2875, -0.3125), goals.robot_clearance(robot, task), task)
    heading = frames.facing(goal, task.X_WO(scenario.table, cup)[:2, 3])[2]
    assert checker.free(checker.q([goal[0], goal[1], heading]))
    square = goals.fixed_goal(cup, scenario.table, (0.2875, -0.3125), robot.edge_clearance(task.furniture_top), task)
    assert goal[1] < square[1] - 0.05
    assert not checker.free(
        checker.q([square[0], square[1], frames.facing(square, task.X_WO(scenario.table, cup)[:2, 3])[2]])
    )


def test_a_closed_loop_fixed_episode_takes_the_box_off_the_shelf():
    """The episode diagram with a task: FIXED's selector steps the turned robot back from the shelf
    (the goal the function computes), the arm comes in under the upper board, the box is lifted."""
    from arplace_drake.cache import default_cache_dir
    from arplace_drake.robot import load_robot
    from arplace_drake.systems.diagrams import run

    task = load_task("box_shelf")
    cup = task.description.object_at
    scenario = load_scenario().with_task(task).with_cup(cup).with_belief(cup, np.zeros((2, 2)))
    result = run(scenario=scenario, strategy="fixed", cache_dir=default_cache_dir())
    robot = load_robot("b21")
    offset = goals.scenario_fixed_offset(scenario, robot, cache_dir=default_cache_dir())
    expected = goals.fixed_goal(cup, scenario.table, offset, goals.robot_clearance(robot, task), task)
    np.testing.assert_allclose(result.goals[0], expected)
    assert result.outcome == "success" and result.detail.startswith("lifted"), result


def test_table2_of_a_task_at_the_tiny_profile(tmp_path):
    """Table II (with its Table I, the fitted PDM and its calibration) runs for a task: its positions,
    its furniture's edge for FIXED, its grasp set for reachability_only, its specs and tags."""
    import sqlite3

    from arplace_drake.cache import default_cache_dir
    from arplace_drake.experiments import RunSettings, run_table1, run_table2
    from arplace_drake.viz.plots import plot_arplace, plot_exploration

    task = load_task("box_shelf")
    run = RunSettings(profile="tiny", out_dir=tmp_path, task="box_shelf", cache_dir=default_cache_dir(), workers=2)
    result = run_table2(run)
    s = result.summary
    assert s["task"] == "box_shelf" and s["cups"] == task.description.test_positions
    assert {r["strategy"] for r in s["rows"]} >= {"arplace", "fixed", "reachability_only"}
    for r in s["rows"]:
        if r["strategy"] in ("fixed", "reachability_only"):  # behind the shelf's front edge by the clearance
            assert r["goal"][1] <= task.front_edge - run.robot.edge_clearance(task.furniture_top) + 1e-9
    rows = sqlite3.connect(tmp_path / "trials.sqlite").execute("select spec, tag from trials").fetchall()
    assert rows and all(json.loads(spec)["task"] == "box_shelf" and tag.endswith("-box_shelf") for spec, tag in rows)
    assert result.task is task and result.tasks == task.description.positions
    first = run_table1(run)  # its trials are stored: read back, not run again
    assert first.summary["task"] == "box_shelf"
    paths = plot_arplace(result, tmp_path) + plot_exploration(first, tmp_path)
    assert all(p.stat().st_size > 10_000 for p in paths)


def test_an_arplace_model_knows_the_task_it_was_learnt_for(tmp_path, pdm_file):
    from pydrake.systems.framework import DiagramBuilder
    from support import rewrite_npz

    from arplace_drake.learning.arplace_model import ArplaceModel
    from arplace_drake.learning.pdm import PdmError
    from arplace_drake.systems import AddArplaceChain

    cup = ArplaceModel.load(pdm_file)
    assert cup.task == ""
    cup.save(tmp_path / "cup.npz")
    assert (tmp_path / "cup.npz").read_bytes() == pdm_file.read_bytes()  # a cup's file is as before tasks
    ArplaceModel(cup.pdms, None, "box_shelf").save(tmp_path / "box.npz")
    assert ArplaceModel.load(tmp_path / "box.npz").task == "box_shelf"

    def hostile(arrays):
        meta = json.loads(arrays["meta"].tobytes().decode())
        arrays["meta"] = np.frombuffer(json.dumps({**meta, "task": "../../etc/passwd"}).encode(), np.uint8)

    rewrite_npz(tmp_path / "box.npz", tmp_path / "hostile.npz", hostile)
    with pytest.raises(PdmError, match="hostile.npz: its task must be"):
        ArplaceModel.load(tmp_path / "hostile.npz")
    shelf = load_scenario().with_task(load_task("box_shelf")).with_cup([0.0, -0.1])
    with pytest.raises(ValueError, match="learnt for task cup, not the scenario's box_shelf"):
        AddArplaceChain(DiagramBuilder(), shelf, cup)
    AddArplaceChain(DiagramBuilder(), shelf, ArplaceModel.load(tmp_path / "box.npz"))  # its own task: fine


def test_a_recording_of_another_task_does_not_draw_the_cups_map(tmp_path):
    out = tmp_path / "box.html"
    p = subprocess.run(
        [sys.executable, "-m", "arplace_drake.cli", "trial", "--task", "box_shelf", "--goal", "0.3", "-0.65"]
        + ["--show", str(out)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert p.returncode == 0 and out.stat().st_size > 100_000, p.stderr
    assert "learnt for task cup, not box_shelf" in p.stderr and "the recording has no map" in p.stderr


def test_a_task_the_arm_cannot_reach_is_refused_before_any_trial(tmp_path):
    """The B21's PowerCube arm has no top grasp of the bowl at 0.45 m (its closed-form IK has no solution
    from any base pose: measured over 475 of them), and its capability map says so before a trial runs."""
    from arplace_drake.cache import default_cache_dir
    from arplace_drake.experiments import ExperimentError, RunSettings, run_table1

    run = RunSettings(profile="tiny", out_dir=tmp_path, task="bowl_coffee_table", cache_dir=default_cache_dir())
    with pytest.raises(ExperimentError, match="reaches none of task bowl_coffee_table's grasps"):
        run_table1(run)
    assert not (tmp_path / "trials.sqlite").exists()
