"""What of an arm model a capability map depends on: its kinematics (and, with self-collision, its collision geometry).

A map's hash (:func:`arplace_drake.capability_map.config.map_hash`) covers this, not the model
file's bytes, so that adding transmissions, colours or inertias to the file, or moving its folder,
keeps the map; changing a joint's origin, axis or limits, the mount-to-TCP transform, or (when the
map checks self-collision) a collision shape, a mesh's content or a collision filter makes a new one.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import pathlib

import numpy as np
from pydrake.geometry import Convex, Mesh
from pydrake.multibody.tree import BodyIndex

from arplace_drake.ik import chain_from_plant
from arplace_drake.robot.plant import MakeArmPlant

# Transforms and limits are rounded to this many decimals (metres, radians) before hashing.
DECIMALS = 9


def _numbers(*arrays) -> bytes:
    return b"".join(
        np.round(np.nan_to_num(np.asarray(a, float), posinf=1e300, neginf=-1e300), DECIMALS).tobytes() for a in arrays
    )


def arm_plant(config, *, collision: bool = False, model=None):
    """The arm's plant as a map sees it: the config's model file (or ``model``), frames, joints and TCP offset."""
    return MakeArmPlant(
        str(model or config.arm_model),
        mount_frame=config.mount_frame,
        tcp_frame=config.tcp_frame,
        joint_names=tuple(config.arm_joints) or None,
        collision=collision,
        tcp_offset=(config.tcp_parent, list(config.tcp_offset)) if config.tcp_parent else None,
        directives=list(config.arm_directives) or None,
        mimic=dict(config.arm_mimic) or None,
        turn=(config.arm_joints[0], config.turn_frame) if config.turn_frame else None,
    )


def arm_key(config) -> str:
    """The config fields :func:`arm_plant` reads, as JSON: the key of each process's caches of an arm."""
    fields = (
        "arm_model",
        "mount_frame",
        "tcp_frame",
        "arm_joints",
        "arm_mimic",
        "turn_frame",
        "tcp_parent",
        "tcp_offset",
        "arm_directives",
    )
    return json.dumps([getattr(config, f) for f in fields], sort_keys=True)


def kinematic_key(path: pathlib.Path, config) -> bytes:
    """Bytes of the chain from mount to TCP (and of the collision geometry with ``self_collision``).

    Args:
        path: the arm's model file (``config.arm_model`` resolved).
        config: the map's config (its frames, joints, TCP offset and ``self_collision``).

    Raises:
        ModelError: the model does not parse or lacks the frames or joints.
    """
    joints, collision = tuple(config.arm_joints), config.self_collision
    arm = arm_plant(config, collision=collision, model=path)
    chain = chain_from_plant(arm.plant, arm.mount_frame, arm.tcp_frame, joints or None, config.arm_mimic)
    h = hashlib.sha256(_numbers(chain.X_pre, chain.axes, chain.kinds, chain.X_post, chain.lower, chain.upper))
    h.update(",".join(chain.joint_names).encode())
    if chain.coupled:  # (an uncoupled chain's key is what it was before couplings existed)
        h.update(_numbers(chain.source, chain.scale, chain.shift))
    if collision:
        h.update(_collision_key(arm))
    return h.digest()


def _collision_key(arm) -> bytes:
    """Every collision geometry (its body, shape, pose; a mesh by its content) and which pairs are filtered."""
    plant, inspector = arm.plant, arm.scene_graph.model_inspector()
    h = hashlib.sha256()
    ids = []
    for index in range(plant.num_bodies()):
        body = plant.get_body(BodyIndex(index))
        for gid in plant.GetCollisionGeometriesForBody(body):
            shape = inspector.GetShape(gid)
            if isinstance(shape, (Mesh, Convex)):
                content = hashlib.sha256(pathlib.Path(shape.source().path()).read_bytes()).hexdigest()
                text = f"{type(shape).__name__}:{content}:{tuple(shape.scale3())}"
            else:
                text = repr(shape)
            h.update(f"{body.name()}|{text}|".encode())
            h.update(_numbers(inspector.GetPoseInFrame(gid).GetAsMatrix4()))
            ids.append(gid)
    for a, b in itertools.combinations(ids, 2):
        h.update(b"1" if inspector.CollisionFiltered(a, b) else b"0")
    return h.digest()
