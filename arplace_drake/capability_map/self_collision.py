"""Self-collision of an arm's model: is a configuration free of contact between its own links?

The arm's model file (for an imported robot, the whole robot: its base and mast too) is loaded
with its collision geometry and its collision filters (a URDF's ``drake:collision_filter_group``,
which :mod:`arplace_drake.robot.importer` writes from the SRDF's ``disable_collisions``); Drake
already ignores pairs of links joined by a joint. A mesh collides as its convex hull, as in
the trials. Joints outside the arm (the fingers) stay at their defaults.
"""

from __future__ import annotations

import numpy as np

from arplace_drake.capability_map.config import CapabilityMapConfig
from arplace_drake.capability_map.model_key import arm_key, arm_plant


class SelfCollision:
    """Self-collision queries of one arm model (see the module docstring).

    Args:
        config: the map's config (its arm model, frames and joints).
    """

    def __init__(self, config: CapabilityMapConfig):
        self.arm = arm_plant(config, collision=True)
        plant, self._scene_graph = self.arm.plant, self.arm.scene_graph
        self._context = self.arm.diagram.CreateDefaultContext()
        self._plant_context = plant.GetMyMutableContextFromRoot(self._context)
        self._sg_context = self._scene_graph.GetMyContextFromRoot(self._context)
        self._q = plant.GetPositions(self._plant_context).copy()

    def free_full(self, q: np.ndarray) -> bool:
        """Is a full position vector of the arm's plant free of self-collision?"""
        self.arm.plant.SetPositions(self._plant_context, q)
        return not self._scene_graph.get_query_output_port().Eval(self._sg_context).HasCollisions()

    def free(self, Q: np.ndarray) -> np.ndarray:
        """(m,) bools: which arm configurations (m, dof) are free of self-collision."""
        out = np.zeros(len(Q), bool)
        q = self._q.copy()
        for i, qa in enumerate(np.asarray(Q, float)):
            out[i] = self.free_full(self.arm.positions(qa, q))
        return out

    def keep(self, Q: np.ndarray, ok: np.ndarray) -> np.ndarray:
        """``ok`` with the solutions Q (m, dof) in self-collision turned False."""
        out = np.array(ok, bool)
        out[out] = self.free(np.asarray(Q)[out])
        return out


def clear_solution(clear: "SelfCollision | None", ok: bool, q: np.ndarray) -> bool:
    """Is a solver's solution (full plant positions q) found and, when self-collision counts, clear of it?"""
    return bool(ok) and (clear is None or clear.free_full(q))


_WORKER: dict = {}


def self_collision(config: CapabilityMapConfig) -> SelfCollision | None:
    """The process's self-collision checker of a config (None when the map ignores self-collision)."""
    if not config.self_collision:
        return None
    key = arm_key(config)
    if key not in _WORKER:
        _WORKER.clear()
        _WORKER[key] = SelfCollision(config)
    return _WORKER[key]
