"""The analytic backend: the closed-form IK of this project's arm, vectorised over frames."""

from __future__ import annotations

import numpy as np

from arplace_drake import kinematics
from arplace_drake.capability_map.layout import Layout, point_frames
from arplace_drake.frames import roty, rotz, wrap


def analytic_bits(layout: Layout, idx: np.ndarray, arm=kinematics.POWERCUBE_ARM) -> np.ndarray:
    """(V, P, K) reachability bits of the voxels idx by closed-form IK.

    At a sphere point every roll shares the wrist centre c + (r + d_T) n and, since
    R_AT(roll) = R_AT(0) Rz(roll), joints 1-5; joint 6 is q6(0) + roll. So the position
    and wrist branches are solved once per point and the rolls cost one comparison each.
    """
    c = layout.centres(idx)
    n = layout.normals
    V, P, K = len(c), len(n), layout.config.n_rolls
    p_W = (c[:, None] + (layout.radius + arm.tcp_offset) * n[None]).reshape(-1, 3)
    R0 = np.broadcast_to(point_frames(n)[None], (V, P, 3, 3)).reshape(-1, 3, 3)
    q123, ok123 = kinematics.position_branches(p_W, arm)  # (VP, 4, 3)
    bits = np.zeros((V * P, K), bool)
    live = ok123.any(axis=1)
    if not live.any():
        return bits.reshape(V, P, K)
    q123, ok123, R0 = q123[live], ok123[live], R0[live]
    R03 = rotz(q123[..., 0]) @ roty(q123[..., 1] + q123[..., 2])
    q456 = kinematics.wrist_branches(np.swapaxes(R03, -1, -2) @ R0[:, None])  # (L, 4, 2, 3)
    lo, hi = np.asarray(arm.lower), np.asarray(arm.upper)
    ok45 = (
        ok123[:, :, None]
        & (q456[..., 0] >= lo[3])
        & (q456[..., 0] <= hi[3])
        & (q456[..., 1] >= lo[4])
        & (q456[..., 1] <= hi[4])
    )
    q6 = wrap(q456[..., 2][..., None] + layout.rolls)  # (L, 4, 2, K)
    ok6 = (q6 >= lo[5]) & (q6 <= hi[5])
    bits[live] = np.any(ok45[..., None] & ok6, axis=(1, 2))
    return bits.reshape(V, P, K)
