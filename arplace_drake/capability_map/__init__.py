"""Capability map of an arm (paper §III, after Zacharias et al.).

A cube around the arm mount A is cut into voxels. In each voxel sits an inscribed sphere
with ``n_points`` points spread evenly on it (a Fibonacci spiral); at each point, TCP
frames whose z axis lies along the sphere normal pointing to the centre, with
``n_rolls`` rolls about that axis. Each frame gets one bit: does inverse kinematics
(within joint limits) reach it? The reachability index D of a voxel is the percentage of
its sphere points with at least one reachable frame.

The package's modules, each with one job:

* :mod:`.config`: :class:`CapabilityMapConfig`, the model file and the map's hash;
* :mod:`.layout`: voxels, sphere points and rolls;
* :mod:`.analytic`: the closed-form IK of this project's arm, vectorised; all rolls at a
  sphere point share the wrist centre and joints 1-5, only joint 6 changes;
* :mod:`.drake_ik`: :class:`pydrake.multibody.inverse_kinematics.InverseKinematics` for any
  arm model the config names; frames provably out of reach are rejected without solving,
  the others are warm-started from their neighbours' solutions;
* :mod:`.pool`: one pool of worker processes for the Drake work (builds and the oracle);
* :mod:`.chunks`: finished chunks of a build on disk, so a killed build resumes;
* :mod:`.symmetry`: an arm that turns its base reaches alike at every turn, so its map is
  solved on one slab of voxels and the rest filled by turning their frames onto it;
* :mod:`.builder`: :func:`build` and :func:`build_or_load`;
* :mod:`.map`: :class:`CapabilityMap` and its vectorised queries
  (:meth:`~CapabilityMap.is_reachable`, :meth:`~CapabilityMap.is_position_reachable` as
  §V-A uses it, :meth:`~CapabilityMap.base_placements` for Fig. 7); :mod:`.kernel` holds
  the interpolated query's numba kernel;
* :mod:`.oracle`: :func:`compare_with_ik_oracle`, the map against Drake IK with random restarts.
"""

from arplace_drake.capability_map.builder import arm_reach, build, build_or_load, drake_jobs
from arplace_drake.capability_map.config import (
    FORMAT_VERSION,
    CapabilityMapConfig,
    CapabilityMapError,
    config_for_arm,
    map_hash,
    model_path,
)
from arplace_drake.capability_map.drake_ik import DrakeIk, drake_chunk
from arplace_drake.capability_map.layout import Layout, point_frames, resolve_extent, sphere_points
from arplace_drake.capability_map.map import CapabilityMap
from arplace_drake.capability_map.oracle import compare_with_ik_oracle, confusion, random_workspace_poses
from arplace_drake.capability_map.pool import run_jobs, worker_pool

__all__ = [
    "FORMAT_VERSION",
    "CapabilityMap",
    "CapabilityMapConfig",
    "CapabilityMapError",
    "DrakeIk",
    "Layout",
    "arm_reach",
    "build",
    "build_or_load",
    "compare_with_ik_oracle",
    "config_for_arm",
    "confusion",
    "drake_chunk",
    "drake_jobs",
    "map_hash",
    "model_path",
    "point_frames",
    "random_workspace_poses",
    "resolve_extent",
    "run_jobs",
    "sphere_points",
    "worker_pool",
]
