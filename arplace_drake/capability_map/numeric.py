"""The numeric backend: batched numeric IK on the arm's chain read from Drake, for any arm.

For a run of adjacent voxels (a row along z), voxel by voxel:

1. voxels whose sphere has no forward-kinematics sample within ``numeric_margin`` are out of
   reach (the samples bound the workspace tightly; see :func:`reach_of_samples`), and so are
   sphere points with no sample within ``numeric_prune`` of their target's position and
   approach (a tenth of the approach vector weighs as a metre), which are not solved;
2. each sphere point's TCP position and approach (the frame's z axis) is solved in
   APPROACH mode, from the same point's solution in the previous voxel of the row (5 cm away:
   a close start) and then from the forward-kinematics samples nearest the target; a target
   still far off after two starts is out of reach, one that ends near (within
   ``numeric_near``) gets ``numeric_starts`` more starts;
3. when the last joint turns about the TCP's z axis (the PowerCube and Panda arms), every roll
   of a solved point only moves that joint: a roll is reachable when the joint angle it needs
   lies within the limits; rolls that do not are solved in POSE mode from the point's solution
   and from samples (another solution of the redundant arm may allow them);
4. frames the numeric solver leaves within ``numeric_unsettled`` of their target (a local
   minimum near a joint limit, not a frame out of reach) go to Drake's InverseKinematics, from
   the numeric solver's end.

Otherwise (the last joint is not the tool's axis) every frame is solved in POSE mode, each roll
from the previous roll's solution.

With ``self_collision`` a solution in which the arm's model touches itself does not count: the
point is solved again from each of its other starts until one is clear
(:mod:`arplace_drake.capability_map.self_collision`). The rolls of a point that turn only the
last joint (step 3) are taken to be as clear as the point's solution: turning the hand about its
approach axis moves nothing but the hand, which is one of the approximations this backend makes
(the oracle checks every frame's own solution).
"""

from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np
from scipy.spatial import cKDTree

from arplace_drake.capability_map.config import CapabilityMapConfig
from arplace_drake.capability_map.drake_ik import worker_ik
from arplace_drake.capability_map.layout import Layout, point_frames
from arplace_drake.capability_map.model_key import arm_key, arm_plant
from arplace_drake.capability_map.self_collision import clear_solution, self_collision
from arplace_drake.frames import rotz
from arplace_drake.ik import APPROACH, POSE, NumericIk, chain_from_plant

_WORKER: dict = {}


def numeric_ik(config: CapabilityMapConfig) -> NumericIk:
    """The arm's numeric IK for a config (built once per process)."""
    key = (arm_key(config), config.numeric_samples, config.random_seed)
    if key not in _WORKER:
        _WORKER.clear()
        arm = arm_plant(config)
        chain = chain_from_plant(
            arm.plant, arm.mount_frame, arm.tcp_frame, tuple(config.arm_joints) or None, config.arm_mimic
        )
        _WORKER[key] = NumericIk(chain, config.numeric_samples, seed=config.random_seed)
    return _WORKER[key]


def numeric_chunk(config_dict: dict, extent: float, idx: np.ndarray) -> np.ndarray:
    """Bits (V, P, K) of the adjacent voxels idx with the numeric backend, in a worker process.

    Each worker runs numba on one thread: the build's processes share the cores, and Drake's
    settling of the last frames (single-threaded) runs in every worker at once.
    """
    numba.set_num_threads(1)
    config = CapabilityMapConfig(**config_dict)
    return numeric_bits(config, Layout(config, extent), idx)


def reach_of_samples(ik: NumericIk) -> float:
    """The farthest forward-kinematics sample of the TCP from the mount, metres."""
    return float(np.linalg.norm(ik.sample_positions, axis=1).max())


def in_reach(layout: Layout, ik: NumericIk, idx: np.ndarray, margin: float) -> np.ndarray:
    """Which voxels idx have a forward-kinematics sample within their sphere's radius plus margin."""
    if not hasattr(ik, "_position_tree"):
        ik._position_tree = cKDTree(ik.sample_positions)
    d, _ = ik._position_tree.query(layout.centres(idx), k=1, distance_upper_bound=layout.radius + margin)
    return np.isfinite(d)


def numeric_bits(config: CapabilityMapConfig, layout: Layout, idx: np.ndarray, drake_ik=None) -> np.ndarray:
    """(V, P, K) reachability bits of the adjacent voxels idx.

    Args:
        config: the map's config (the numeric_* fields).
        layout: the map's layout.
        idx: flat indices of voxels in a row.
        drake_ik: a :class:`~arplace_drake.capability_map.drake_ik.DrakeIk` for unsettled
            frames (built on first need when None).
    """
    ik = numeric_ik(config)
    clear = self_collision(config)
    chain = ik.chain
    P, K = config.n_points, config.n_rolls
    bits = np.zeros((len(idx), P, K), bool)
    live = in_reach(layout, ik, idx, config.numeric_margin)
    normals = layout.normals
    R0 = point_frames(normals)  # (P, 3, 3): roll 0 of each point
    rolls = layout.rolls
    tool_roll = chain.last_axis_is_tool_axis()
    sign = float(np.sign((chain.X_post[:3, :3].T @ chain.axes[-1])[2])) if tool_roll else 1.0
    lo, hi = chain.lower[-1], chain.upper[-1]
    previous = None  # (P, n) solutions of the last voxel, NaN if none
    unsettled = []  # (voxel, point, roll, start)
    for v, voxel in enumerate(idx):
        if not live[v]:
            previous = None
            continue
        centre = layout.centres(np.array([voxel]))[0]
        targets = np.zeros((P, 4, 4))
        targets[:, :3, :3] = R0
        targets[:, :3, 3] = centre + layout.radius * normals
        targets[:, 3, 3] = 1.0
        starts, far = _starts(ik, targets, previous, config)
        if not tool_roll:
            previous = _all_rolls(ik, targets, rolls, starts, far, bits[v], unsettled, v, config, clear)
            continue
        Q, errs, ok = _solve(ik, targets, starts, APPROACH, config, far)
        collided = np.zeros(P, bool)
        if clear is not None:
            collided = _clear_of_self(ik, targets, starts, APPROACH, Q, ok, clear)
        previous = np.where(ok[:, None], Q, np.nan)
        # Each roll of a solved point: the last joint turned by the roll, within its limits?
        X = ik.fk(Q[ok])
        x_now, z_now = X[:, :3, 0], X[:, :3, 2]
        xr, yr = R0[ok][:, :, 0], R0[ok][:, :, 1]
        want = np.cos(rolls)[None, :, None] * xr[:, None] + np.sin(rolls)[None, :, None] * yr[:, None]  # (L, K, 3)
        phi = np.arctan2(
            np.einsum("lj,lkj->lk", z_now, np.cross(x_now[:, None], want)), np.einsum("lj,lkj->lk", x_now, want)
        )
        need = Q[ok][:, -1:] + sign * phi
        fits = np.zeros(need.shape, bool)
        turned = np.full(need.shape, np.nan)  # the last joint's value at each roll that fits
        for m in (-2, -1, 0, 1, 2):
            shifted = need + 2 * math.pi * m
            new = ~fits & (shifted >= lo) & (shifted <= hi)
            turned[new], fits = shifted[new], fits | new
        if clear is not None:  # the hand turned to each roll must be clear of the robot too
            ls, ks = np.nonzero(fits)
            q = Q[ok][ls]
            q[:, -1] = turned[ls, ks]
            fits[ls, ks] = clear.free(q)
        bits[v, ok] = fits
        # Rolls the first solution cannot turn to: another solution may.
        pts, ks = np.nonzero(~fits)
        if len(pts):
            which = np.flatnonzero(ok)[pts]
            pose = targets[which].copy()
            pose[:, :3, :3] = R0[which] @ rotz(rolls[ks])
            start = Q[which].copy()
            start[:, -1] = np.clip(
                need[pts, ks] + 2 * math.pi * np.round((0.5 * (lo + hi) - need[pts, ks]) / (2 * math.pi)), lo, hi
            )
            s = np.concatenate([start[:, None], ik.sample_starts(pose, config.numeric_starts)], axis=1)
            Q2, e2, ok2 = _solve(ik, pose, s, POSE, config)
            if clear is not None:
                ok2 = clear.keep(Q2, ok2)
            bits[v, which, ks] = ok2
            _collect(unsettled, v, which, ks, pose, e2, ok2, config)
        # Points not solved at all: every roll in POSE mode would fail alike; those near
        # their target are left for Drake's IK.
        bad = np.flatnonzero(~ok & ~collided)
        near = bad[(errs[bad, 0] < config.numeric_unsettled) & (errs[bad, 1] < 10 * config.numeric_unsettled)]
        for j in near:
            for k, roll in enumerate(rolls):
                pose = targets[j].copy()
                pose[:3, :3] = R0[j] @ rotz(roll)
                unsettled.append((v, j, k, pose, Q[j]))
    if unsettled:
        _settle(unsettled, bits, config, drake_ik, clear)
    return bits


def _clear_of_self(ik: NumericIk, targets, starts, mode: int, Q, ok, clear) -> np.ndarray:
    """Keeps solutions free of self-collision; for those in collision, tries each other start in turn.

    Updates Q and ok in place; returns which targets were solved only in self-collision.
    """
    hit = np.flatnonzero(ok)[~clear.free(Q[ok])]
    ok[hit] = False
    for s in range(1, starts.shape[1]):
        if not len(hit):
            break
        Q2, _, ok2 = ik.solve(targets[hit], starts[hit, s : s + 1], mode)
        good = clear.keep(Q2, ok2)
        Q[hit[good]], ok[hit[good]] = Q2[good], True
        hit = hit[~good]
    collided = np.zeros(len(targets), bool)
    collided[hit] = True
    return collided


# Starts before a target still this far off (metres, plus ANGLE_WEIGHT metres per radian) is
# taken to be out of reach, and how near a target must end to get more starts.
FIRST_STARTS, HOPELESS, NEAR = 2, 0.1, 0.01


def _solve(ik: NumericIk, targets, starts, mode: int, config: CapabilityMapConfig, far=None):
    """Solves from the starts, giving up early on hopeless targets; near misses get more starts.

    Targets marked ``far`` (no sample near them) are not solved: out of reach, errors infinite.
    """
    if far is not None and far.any():
        Q, errs, ok = starts[:, 0].copy(), np.full((len(targets), 2), np.inf), np.zeros(len(targets), bool)
        todo = np.flatnonzero(~far)
        if len(todo):
            Q[todo], errs[todo], ok[todo] = _solve(ik, targets[todo], starts[todo], mode, config)
        return Q, errs, ok
    Q, errs, ok = ik.solve(targets, starts, mode, give_up_after=FIRST_STARTS, give_up_cost=HOPELESS)
    near = np.flatnonzero(~ok & (errs[:, 0] + 0.2 * errs[:, 1] < NEAR))
    if len(near):
        more = ik.sample_starts(targets[near], 4 * config.numeric_starts)[:, starts.shape[1] - 1 :]
        Q2, e2, ok2 = ik.solve(targets[near], more, mode)
        better = ok2 | (e2[:, 0] + 0.2 * e2[:, 1] < errs[near, 0] + 0.2 * errs[near, 1])
        Q[near[better]], errs[near[better]], ok[near[better]] = Q2[better], e2[better], ok2[better]
    return Q, errs, ok


def _starts(ik: NumericIk, targets: np.ndarray, previous, config: CapabilityMapConfig):
    """The starts and which targets are far from every sample (``numeric_prune``; None: no prune).

    The starts (P, k + 1, n): the previous voxel's solution (or the nearest sample), then samples.
    """
    samples, nearest = ik.nearest_samples(targets, config.numeric_starts)
    first = samples[:, 0] if previous is None else np.where(np.isnan(previous), samples[:, 0], previous)
    far = nearest > config.numeric_prune if config.numeric_prune > 0 else None
    return np.concatenate([first[:, None], samples], axis=1), far


def _all_rolls(ik, targets, rolls, starts, far, bits_v, unsettled, v, config, clear=None):
    """Every roll of every point in POSE mode, each from the previous roll's solution (far points: none)."""
    P = len(targets)
    previous = np.full((P, ik.chain.n), np.nan)
    last = starts
    for k, roll in enumerate(rolls):
        pose = targets.copy()
        pose[:, :3, :3] = targets[:, :3, :3] @ rotz(roll)
        Q, errs, ok = _solve(ik, pose, last, POSE, config, far)
        if clear is not None:
            ok = clear.keep(Q, ok)
        bits_v[:, k] = ok
        if k == 0:
            previous = np.where(ok[:, None], Q, np.nan)
        last = np.concatenate([Q[:, None], starts[:, 1:]], axis=1)
        _collect(unsettled, v, np.arange(P), np.full(P, k), pose, errs, ok, config, Q)
    return previous


def _collect(unsettled, v, points, ks, poses, errs, ok, config, Q=None) -> None:
    near = ~ok & (errs[:, 0] < config.numeric_unsettled) & (errs[:, 1] < 10 * config.numeric_unsettled)
    for i in np.flatnonzero(near):
        unsettled.append((v, int(points[i]), int(ks[i]), poses[i], None if Q is None else Q[i]))


def _settle(unsettled: list, bits: np.ndarray, config: CapabilityMapConfig, drake_ik, clear=None) -> None:
    """Drake's InverseKinematics for the frames the numeric solver could not settle.

    From the numeric solver's near solution (a random start when it has none). Measured on the
    Panda arm: such frames settle only when the numeric run ended within about 0.8 mm of the
    target (hence the default ``numeric_unsettled``); farther ones are out of reach. On the Gen3
    (10 voxel rows, 504 such frames) a random start after the near solution settled 8 more frames
    (0.005 % of the reachable) for 45 % of the time spent here, so there is none.
    """
    if drake_ik is None:
        _, drake_ik = worker_ik(dataclasses.asdict(dataclasses.replace(config, backend="drake")))
    rng = np.random.default_rng([config.random_seed, len(unsettled)])
    for v, j, k, pose, q in unsettled:
        if q is None:
            guess = rng.uniform(drake_ik.lower, drake_ik.upper)
        else:
            guess = drake_ik.arm.positions(q, drake_ik.lower * 0.0)
        bits[v, j, k] = clear_solution(clear, *drake_ik.solve(pose, guess))
