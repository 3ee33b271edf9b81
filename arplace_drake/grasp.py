"""The grasp the paper's robot uses: a side grasp approaching perpendicular to the table edge."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class SideGrasp:
    """A horizontal side grasp of an upright cup.

    The TCP's z axis (approach) is horizontal and perpendicular to the robot-side table
    edge, pointing into the table; the jaws close horizontally. The gripper is symmetric,
    so the grasp with the TCP's x axis up and the one with it down are the same grasp.
    """

    # Height of the TCP above the cup's bottom face, metres (half the cup's height).
    height: float = 0.05
    # Approach direction in the table-top frame S: +y points from the robot-side edge
    # (y = -0.4 m) into the table.
    approach_S: tuple[float, float] = (0.0, 1.0)
    # Distance of the pre-grasp pose before the grasp pose along the approach, metres.
    standoff: float = 0.10

    def X_OT(self) -> np.ndarray:
        """(2, 4, 4) TCP poses in the cup frame O (axes aligned with S) for the grasp."""
        a = np.array([*self.approach_S, 0.0], float)
        a /= np.linalg.norm(a)
        out = np.zeros((2, 4, 4))
        for k, up in enumerate((1.0, -1.0)):
            x = np.array([0.0, 0.0, up])
            y = np.cross(a, x)
            out[k, :3, :3] = np.stack([x, y, a], axis=1)
            out[k, :3, 3] = [0.0, 0.0, self.height]
            out[k, 3, 3] = 1.0
        return out
