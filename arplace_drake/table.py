"""The table and the cup: their sizes (as in the models), the training cups, and where a cup may stand.

The table top frame S is at the top's centre, its x axis along the long edge; y = -0.4 m is
the robot-side (front) edge.
"""

import math

import numpy as np

from arplace_drake.errors import ConfigError

# Table top size and height, metres; must match models/table.sdf (a test checks it).
TABLE_SIZE = (1.2, 0.8)
TABLE_HEIGHT = 0.75
# Cup radius and height, metres; must match models/cup.sdf (a test checks it).
CUP_RADIUS = 0.035
CUP_HEIGHT = 0.10


def training_tasks() -> list[list[float]]:
    """The 12 training cup positions (Fig. 11).

    The 12 training cup positions (Fig. 11) in the table-top frame S, metres: four rows
    along the robot-side edge (x = -0.3 ... 0.3) by three columns at 0.1, 0.2 and 0.3 m from
    that edge (y = -0.3, -0.2, -0.1).
    """
    return [[x, y] for y in (-0.3, -0.2, -0.1) for x in (-0.3, -0.1, 0.1, 0.3)]


def on_table(xy) -> np.ndarray:
    """Which cup positions (N, 2) in the table-top frame keep the cup's footprint on the top."""
    xy = np.atleast_2d(np.asarray(xy, float))
    h = np.array([TABLE_SIZE[0] / 2 - CUP_RADIUS, TABLE_SIZE[1] / 2 - CUP_RADIUS])
    return np.all(np.abs(xy) <= h, axis=1)


def check_cup_on_table(x: float, y: float, what: str = "cup") -> None:
    """Refuses a cup position (table-top frame) whose footprint leaves the table top."""
    hx, hy = TABLE_SIZE[0] / 2 - CUP_RADIUS, TABLE_SIZE[1] / 2 - CUP_RADIUS
    if not (math.isfinite(x) and math.isfinite(y)) or not on_table([[x, y]])[0]:
        raise ConfigError(
            f"{what} pose (x={x}, y={y}) is off the table top: the cup's centre must lie "
            f"within |x| <= {hx:.3f} and |y| <= {hy:.3f} m of the table centre"
        )
