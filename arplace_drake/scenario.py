"""The scenario: everything a user describes once, which every builder takes.

:class:`ArplaceScenario` is to this project what Drake's ``Scenario`` is to
``MakeHardwareStation(scenario, meshcat)``: the robot (a built-in's name or a robot
description file) and the ``package.xml`` files its models need, where the table stands, the
true cup on it and the robot's belief about it, the robot's start, the grasping arm, the
camera's noise model, the map's settings and FIXED's offset. It is plain data, loaded from
YAML by :func:`load_scenario` (or by Drake's ``yaml_load_typed``: the field types are real
types); :func:`arplace_drake.systems.MakeArplaceStation`,
:func:`~arplace_drake.systems.AddArplaceChain` and :func:`~arplace_drake.systems.MakeArplaceEpisode`
read what they need from it, so nothing defaults to "the B21 at an origin table" behind a
user's back: the scenario's defaults say so, in one place.

No ``from __future__ import annotations`` here (see :mod:`arplace_drake.config`).
"""

import dataclasses
import math
import pathlib

import numpy as np
from pydrake.multibody.parsing import PackageMap

from arplace_drake.config import WORLD_HALF_SIZE, ArplaceConfig, BasePose, CupOnTable, TablePose, check_finite, is_name
from arplace_drake.errors import ConfigError, shown
from arplace_drake.localization import CameraConfig, check_covariance
from arplace_drake.robot import Robot, load_robot
from arplace_drake.task import BUILTIN_TASKS, Task, load_task
from arplace_drake.yaml_io import load_yaml


@dataclasses.dataclass
class CupBelief:
    """What the robot believes of the cup before it looks: a Gaussian on the table top (frame S)."""

    # The believed cup (x, y), metres; empty: where the cup truly is (``cup``).
    mean: list[float] = dataclasses.field(default_factory=list)
    # Its covariance, a row-major 2x2 matrix, m^2 (symmetric positive semi-definite; 0: certain).
    covariance: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0, 0.0])


@dataclasses.dataclass
class ArplaceScenario:
    """A robot in a kitchen scene with a table and a cup (see the module docstring)."""

    # The robot: a built-in's name (b21, the paper's; ridgeback_panda) or a robot description
    # file (a path relative to the scenario file's folder, or absolute).
    robot: str = "b21"
    # package.xml files of the packages the robot's models name (package://NAME/...), as Drake's
    # MakeHardwareStation takes them; paths relative to the scenario file's folder.
    package_xmls: list[str] = dataclasses.field(default_factory=list)
    # The task: what is grasped, how, from what furniture, among which obstacles: a built-in's
    # name (cup, bottle_counter, bowl_coffee_table, box_shelf) or a task file (relative to the
    # scenario file's folder); "": the paper's cup on its table.
    task: str = ""
    # Pose of the table (the task's furniture: its model frame, on the floor) in the world.
    table: TablePose = dataclasses.field(default_factory=TablePose)
    # Where the cup (the task's object) truly stands, in the support frame S (the simulation puts it there).
    cup: CupOnTable = dataclasses.field(default_factory=CupOnTable)
    # The robot's belief about the cup before it looks (the localiser's prior, the map's belief).
    belief: CupBelief = dataclasses.field(default_factory=CupBelief)
    # Where the robot starts, clear of the table.
    robot_start: BasePose = dataclasses.field(default_factory=lambda: BasePose(0.0, -1.5, math.pi / 2))
    # Arm used for grasping: one of the robot's arms ("right" or "left" on the B21); "": the
    # robot's first (the B21's right).
    arm: str = ""
    # The head camera's cup detector.
    camera: CameraConfig = dataclasses.field(default_factory=CameraConfig)
    # How the ARPLACE map is computed.
    arplace: ArplaceConfig = dataclasses.field(default_factory=ArplaceConfig)
    # FIXED's offset (dx, dy) from the believed cup in the table-top frame, metres; empty: the
    # robot's a-priori rule, from its capability map (arplace_drake.goals.robot_fixed_offset).
    fixed_offset: list[float] = dataclasses.field(default_factory=list)

    def validate(self) -> "ArplaceScenario":
        """Checks values that YAML types alone cannot (not the robot: :func:`load_scenario` does); returns self."""
        check_finite(self, "scenario")
        if not (self.arm == "" or is_name(self.arm)) or self.arm == "either":
            raise ConfigError(f"scenario.arm must name one of the robot's arms (or be empty), not {shown(self.arm)}")
        if not isinstance(self.robot, str) or not self.robot.strip():
            raise ConfigError("scenario.robot must name a built-in robot or a robot description file")
        for name, pose in (("table", self.table), ("robot_start", self.robot_start)):
            if max(abs(pose.x), abs(pose.y)) > WORLD_HALF_SIZE:
                raise ConfigError(
                    f"scenario.{name} (x={pose.x:g}, y={pose.y:g}) is more than {WORLD_HALF_SIZE:g} m "
                    f"from the world's origin"
                )
        if len(self.belief.mean) not in (0, 2):
            raise ConfigError(f"scenario.belief.mean must be (x, y) or empty, not {shown(self.belief.mean)}")
        if not isinstance(self.task, str):
            raise ConfigError("scenario.task must name a built-in task or a task file")
        if not self.task or self.task in BUILTIN_TASKS or pathlib.Path(self.task).is_absolute():
            self.check_task(load_task(self.task))  # a relative file: load_scenario checks it once resolved
        check_covariance(self.belief.covariance, "scenario.belief.covariance")
        if len(self.fixed_offset) not in (0, 2):
            raise ConfigError(f"scenario.fixed_offset must be (dx, dy) or empty, not {shown(self.fixed_offset)}")
        self.arplace.validate()
        return self

    def check_task(self, task: Task) -> None:
        """Refuses a cup (object) or belief mean off the task's support surface."""
        task.check_on_surface(self.cup.x, self.cup.y, "scenario.cup")
        if self.belief.mean:
            task.check_on_surface(*self.belief.mean, "scenario.belief.mean")

    @property
    def prior_mean(self) -> np.ndarray:
        """The belief's mean (x, y) on the table top (the true cup when the belief names none)."""
        return np.asarray(self.belief.mean or [self.cup.x, self.cup.y], float)

    @property
    def prior_cov(self) -> np.ndarray:
        """The belief's 2x2 covariance, m^2."""
        return np.asarray(self.belief.covariance, float).reshape(2, 2)

    def with_robot(self, robot: Robot) -> "ArplaceScenario":
        """The scenario with another robot (a loaded one: the built-in's name or its description file)."""
        source = robot.description.source
        builtin = not source or source.startswith("package://arplace/robots/")
        return dataclasses.replace(self, robot=robot.spec_name if builtin else source)

    def with_task(self, task: Task) -> "ArplaceScenario":
        """The scenario with another task (a loaded one: by its built-in name or its file)."""
        return dataclasses.replace(
            self, task="" if task.spec_name == "" else (task.name if task.builtin else task.description.source)
        )

    def with_cup(self, true_cup) -> "ArplaceScenario":
        """The scenario with the true cup at (x, y) of the table-top frame."""
        return dataclasses.replace(self, cup=CupOnTable(float(true_cup[0]), float(true_cup[1])))

    def with_belief(self, mean, cov) -> "ArplaceScenario":
        """The scenario with the belief N(mean, cov) (table-top frame)."""
        cov = check_covariance(cov)
        return dataclasses.replace(
            self,
            belief=CupBelief(
                [float(v) for v in np.asarray(mean, float).reshape(2)], [float(v) for v in cov.reshape(4)]
            ),
        )


def scenario_robot(scenario: ArplaceScenario) -> Robot:
    """The scenario's robot, loaded and checked, with the scenario's packages added to its description's.

    Raises:
        ConfigError: the robot does not load, or a package.xml cannot be read (naming it).
    """
    robot = load_robot(scenario.robot)
    if not scenario.package_xmls:
        return robot
    packages = {}
    for path in scenario.package_xmls:
        if not pathlib.Path(path).is_file():
            raise ConfigError(f"scenario.package_xmls: no package.xml at {shown(path)}")
        found = PackageMap.MakeEmpty()
        try:
            found.AddPackageXml(str(path))
        except Exception as e:
            raise ConfigError(
                f"scenario.package_xmls: {path} is not a package.xml Drake can read: "
                f"{str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__}"
            ) from None
        packages.update({name: found.GetPath(name) for name in found.GetPackageNames()})
    description = dataclasses.replace(robot.description, packages={**packages, **robot.description.packages})
    return load_robot(description)


def load_scenario(
    path: str | pathlib.Path | None = None, *, data: str | None = None, robot: Robot | None = None
) -> ArplaceScenario:
    """Loads and validates an :class:`ArplaceScenario` (the defaults when neither is given).

    A relative ``robot`` file and ``package_xmls`` are taken relative to the file's folder.
    The robot (``robot`` when given, which replaces the file's; else the file's) is loaded, its
    ``arm`` must be one of the robot's and its start must leave the robot's footprint clear of
    the table.

    Raises:
        ConfigError: naming the file and the field.
    """
    what = str(path) if path is not None else "scenario"
    if path is None and data is None:
        scenario = ArplaceScenario().validate()
    else:
        scenario = load_yaml(ArplaceScenario, path, data=data)
    folder = pathlib.Path(path).resolve().parent if path is not None else pathlib.Path.cwd()

    def local(text: str) -> str:
        return str(folder / pathlib.Path(text).expanduser())

    if robot is not None:
        scenario = scenario.with_robot(robot)
    elif scenario.robot.endswith((".yaml", ".yml")) or "/" in scenario.robot:
        scenario.robot = local(scenario.robot)
    if scenario.task and scenario.task not in BUILTIN_TASKS and not pathlib.Path(scenario.task).is_absolute():
        scenario.task = local(scenario.task)
    try:
        task = load_task(scenario.task)
        scenario.check_task(task)
    except ConfigError as e:
        raise ConfigError(f"{what}: {e}") from None
    scenario.package_xmls = [local(p) for p in scenario.package_xmls]
    try:
        loaded = robot if robot is not None and not scenario.package_xmls else scenario_robot(scenario)
    except ConfigError as e:
        raise ConfigError(f"{what}: {e}") from None
    if scenario.arm and scenario.arm not in loaded.arm_names():
        raise ConfigError(
            f"{what}: arm {shown(scenario.arm)} is not an arm of robot {loaded.name} (its arms: "
            f"{', '.join(loaded.arm_names())})"
        )
    s = scenario.robot_start
    loaded.check_start(scenario.table, (s.x, s.y, s.theta), f"{what}: robot_start", task=task)
    return scenario
