"""A TCP frame a robot description adds to its arm's model (``tcp_offset``), for arms shipped without one.

Both the robot's plant (:func:`arplace_drake.robot.plant.AddRobot`) and the arm's plant of the
capability map (:func:`arplace_drake.robot.plant.MakeArmPlant`) add it with :func:`add_tcp_frame`,
so the map's chain ends where the trials' TCP is.

No ``from __future__ import annotations`` here (see :mod:`arplace_drake.config`).
"""

import dataclasses
import math

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.tree import FixedOffsetFrame

from arplace_drake.errors import ConfigError, shown


@dataclasses.dataclass
class TcpOffset:
    """A TCP frame added at a fixed offset from a frame of the arm's model (a bare arm has none)."""

    # The frame of the arm's model the TCP is fixed to (the flange, a hand link); empty: the
    # model has the TCP frame itself.
    frame: str = ""
    # The TCP's position in that frame, metres, and its orientation as roll, pitch, yaw (radians,
    # Drake's RollPitchYaw): z along the approach, y across the jaws.
    xyz: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])
    rpy: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, 0.0])

    def numbers(self) -> list[float]:
        """The position then the roll, pitch and yaw, as the capability map's config keeps them."""
        return [float(v) for v in (*self.xyz, *self.rpy)]

    def check(self, here: str, tcp_frame: str) -> None:
        """Refuses an offset that is not three positions and three angles, or a TCP frame named as its parent."""
        if not self.frame:
            return
        for field, values, bound in (("xyz", self.xyz, 5.0), ("rpy", self.rpy, 10.0)):
            if len(values) != 3 or not all(
                isinstance(v, (int, float)) and math.isfinite(v) and abs(v) <= bound for v in values
            ):
                raise ConfigError(
                    f"{here}.tcp_offset.{field} must be three finite numbers within +-{bound:g}, not {shown(values)}"
                )
        if not tcp_frame or tcp_frame == self.frame:
            raise ConfigError(
                f"{here}.tcp_frame must name the frame tcp_offset adds (a new name, not "
                f"{shown(self.frame)}), not {shown(tcp_frame)}"
            )


def add_tcp_frame(plant, models: list, name: str, parent: str, xyz_rpy, where: str) -> None:
    """Adds the TCP frame ``name`` fixed to the frame ``parent`` at (x, y, z, roll, pitch, yaw).

    ``parent`` is looked up in ``models`` (model instances) in order, the arm's own first: the
    first that has it holds the new frame.

    Raises:
        ConfigError: no model has a frame ``parent``, or that model has a frame ``name`` already.
    """
    owner = next((m for m in models if plant.HasFrameNamed(parent, m)), None)
    if owner is None:
        raise ConfigError(f"{where}: frame: the arm's models have no frame {shown(parent)}")
    if plant.HasFrameNamed(name, owner):
        raise ConfigError(f"{where}: the arm's model has a frame {shown(name)} already; tcp_frame names the one added")
    X = RigidTransform(RollPitchYaw(*xyz_rpy[3:6]), np.asarray(xyz_rpy[:3], float))
    plant.AddFrame(FixedOffsetFrame(name, plant.GetFrameByName(parent, owner), X))
