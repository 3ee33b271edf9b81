"""Numeric kinematics of any arm: its chain read from the Drake plant, and batched IK in numba."""

from arplace_drake.ik.chain import PRISMATIC, REVOLUTE, ChainError, KinematicChain, chain_from_plant
from arplace_drake.ik.forward import fk_batch
from arplace_drake.ik.solver import APPROACH, POSE, TOL_ANGLE, TOL_POSITION, NumericIk, solve_batch

__all__ = [
    "APPROACH",
    "POSE",
    "PRISMATIC",
    "REVOLUTE",
    "TOL_ANGLE",
    "TOL_POSITION",
    "ChainError",
    "KinematicChain",
    "NumericIk",
    "chain_from_plant",
    "fk_batch",
    "solve_batch",
]
