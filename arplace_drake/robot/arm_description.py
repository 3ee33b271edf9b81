"""One arm of a robot description and its gripper (see :mod:`arplace_drake.robot.description`).

No ``from __future__ import annotations`` here: pydrake's YAML loader needs the field types
as real types, not strings.
"""

import dataclasses
import math
import typing

from arplace_drake.errors import ConfigError, shown
from arplace_drake.robot.tcp_offset import TcpOffset


def check_range(field: str, value, lo: float, hi: float, unit: str) -> None:
    """Refuses a number that is not finite or lies outside [lo, hi], naming the field."""
    if not (isinstance(value, (int, float)) and math.isfinite(value) and lo <= value <= hi):
        raise ConfigError(
            f"{field} must be a finite number from {lo:g} to {hi:g}{' ' + unit if unit else ''}, not {shown(value)}"
        )


@dataclasses.dataclass
class GripperDescription:
    """A parallel-jaw gripper."""

    # The finger joints (prismatic; their positions open the jaws).
    finger_joints: list[str] = dataclasses.field(default_factory=list)
    # Each finger joint's position when open and when closed, metres.
    open: float = 0.04
    closed: float = 0.0
    # The pads' half length along the approach, metres, and where their centre lies along the
    # approach from the TCP (negative: towards the palm).
    pad_half_length: float = 0.04
    pad_center: float = 0.0
    # Friction between pads and cup (the pinch holds inside this friction cone).
    friction: float = 0.8
    # Per finger joint, +1 or -1: its position is that times the opening (open, closed); empty:
    # all +1. (A hand whose fingers open in opposite joint directions, as URDF mimic joints with
    # multiplier -1 describe them.)
    finger_signs: list[float] = dataclasses.field(default_factory=list)
    # How far each pad's inner face lies from the TCP's z axis when open, metres; 0: ``open``
    # (the built-in hands, whose finger joints measure exactly that).
    jaw_half_width: float = 0.0

    def half_width(self) -> float:
        """How far each open pad's inner face lies from the TCP's z axis, metres."""
        return self.jaw_half_width or self.open

    def positions(self, opening: float) -> list[float]:
        """The finger joints' positions at an opening (``open``, ``closed`` or between)."""
        signs = self.finger_signs or [1.0] * len(self.finger_joints)
        return [s * opening for s in signs]


@dataclasses.dataclass
class ArmDescription:
    """One arm and its gripper."""

    # The arm's name in trial specs and scenarios ("right", "left", "arm", ...).
    name: str = "arm"
    # The model file (by its name) holding the arm; its file alone is the arm's model for the
    # capability map and IK.
    model: str = ""
    # The arm's independent joints in chain order (the IK's and the planner's variables).
    joints: list[str] = dataclasses.field(default_factory=list)
    # Joints on the arm's chain that follow one of ``joints`` (a telescoping arm's segments, URDF's
    # <mimic>): follower -> [driver, multiplier, offset], the follower at multiplier * driver + offset.
    mimic: dict[str, list[typing.Any]] = dataclasses.field(default_factory=dict)
    # The base turns in place as part of the reach: its heading, relative to the goal's, is the
    # IK's and the planner's first variable (for an arm of fewer than six joints, which cannot put
    # its TCP at an arbitrary frame alone; arplace robot import sets it for such arms).
    turn_base: bool = False
    mount_frame: str = ""
    # The TCP frame: a frame of the arm's model, or (with tcp_offset) the name of the one added.
    tcp_frame: str = ""
    tcp_offset: TcpOffset = dataclasses.field(default_factory=TcpOffset)
    # The joints' tuck configuration (driving around, clear of the table).
    tuck: list[float] = dataclasses.field(default_factory=list)
    # "closed_form" (this project's PowerCube arm only) or "numeric".
    ik: str = "numeric"
    # Joint speed when moving along a path, rad/s.
    speed: float = 0.8
    gripper: GripperDescription = dataclasses.field(default_factory=GripperDescription)

    def check(self, here: str) -> None:
        """Checks the arm's values that YAML types alone cannot (``here``: its field, ``arms[k]``)."""
        for i, v in enumerate(self.tuck):
            check_range(f"{here}.tuck[{i}]", v, -100.0, 100.0, "")
        for follower, m in self.mimic.items():
            if not (
                isinstance(m, list)
                and len(m) == 3
                and m[0] in self.joints
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in m[1:])
                and m[1] != 0
                and follower not in self.joints
            ):
                raise ConfigError(
                    f"{here}.mimic.{follower} must be [driver, multiplier, offset]: a joint of {here}.joints, a "
                    f"nonzero number and a number (and {follower} not one of the joints), not {shown(m)}"
                )
        self.tcp_offset.check(here, self.tcp_frame)
        check_range(f"{here}.speed", self.speed, 0.01, 20.0, "rad/s")
        g = self.gripper
        if not g.finger_joints:
            raise ConfigError(f"{here}.gripper.finger_joints is empty: a gripper needs its finger joints")
        check_range(f"{here}.gripper.open", g.open, -1.0, 1.0, "m")
        check_range(f"{here}.gripper.closed", g.closed, -1.0, 1.0, "m")
        check_range(f"{here}.gripper.pad_half_length", g.pad_half_length, 1e-4, 0.5, "m")
        check_range(f"{here}.gripper.pad_center", g.pad_center, -0.5, 0.5, "m")
        check_range(f"{here}.gripper.friction", g.friction, 0.01, 10.0, "")
        if g.finger_signs and (
            len(g.finger_signs) != len(g.finger_joints) or any(v not in (1, -1) for v in g.finger_signs)
        ):
            raise ConfigError(
                f"{here}.gripper.finger_signs must be +1 or -1 per finger joint, not {shown(g.finger_signs)}"
            )
        if g.jaw_half_width:
            check_range(f"{here}.gripper.jaw_half_width", g.jaw_half_width, 1e-3, 0.5, "m")
        if not g.open > g.closed:
            raise ConfigError(f"{here}.gripper: open ({g.open:g}) must be more than closed ({g.closed:g})")
