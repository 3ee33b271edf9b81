"""Numeric kinematics: the chain read from Drake, its forward kinematics, and the batched IK."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant

from arplace_drake.ik import APPROACH, POSE, ChainError, NumericIk, chain_from_plant
from arplace_drake.packages import MakeParser
from arplace_drake.robot import MakeArmPlant

ARMS = {
    "panda": ("package://arplace/panda_arm.urdf", "panda_link0", "panda_tcp", 7),
    "powercube": ("package://arplace/powercube_arm.urdf", "arm_arm_mount", "arm_tcp", 6),
}


def _arm(name):
    url, mount, tcp, n = ARMS[name]
    arm = MakeArmPlant(
        url,
        mount_frame=mount,
        tcp_frame=tcp,
        joint_names=tuple(f"panda_joint{i}" for i in range(1, 8)) if name == "panda" else None,
    )
    return arm, chain_from_plant(arm.plant, arm.mount_frame, arm.tcp_frame)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_forward_kinematics_equal_drakes(name):
    """On random configurations within the limits, to 1e-9 (the model file is the one source)."""
    arm, chain = _arm(name)
    assert chain.n == ARMS[name][3]
    plant, ctx = arm.plant, arm.plant.CreateDefaultContext()
    ik = NumericIk(chain, n_samples=1000)
    rng = np.random.default_rng(3)
    Q = rng.uniform(chain.lower, chain.upper, (200, chain.n))
    mine = ik.fk(Q)
    for q, X in zip(Q, mine):
        full = plant.GetPositions(ctx)
        full[arm.arm_q] = q
        plant.SetPositions(ctx, full)
        drake = plant.CalcRelativeTransform(ctx, arm.mount_frame, arm.tcp_frame).GetAsMatrix4()
        np.testing.assert_allclose(X, drake, atol=1e-9)
    # The limits are the model's.
    for k, j in enumerate(chain.joint_names):
        joint = plant.GetJointByName(j)
        assert (chain.lower[k], chain.upper[k]) == (joint.position_lower_limits()[0], joint.position_upper_limits()[0])


@pytest.mark.parametrize("name", sorted(ARMS))
def test_ik_solves_poses_of_random_configurations(name):
    """Targets made by forward kinematics are reachable: the solver finds them, and its answer is exact."""
    _, chain = _arm(name)
    ik = NumericIk(chain, n_samples=50_000)
    rng = np.random.default_rng(4)
    targets = ik.fk(rng.uniform(chain.lower, chain.upper, (400, chain.n)))
    for mode in (POSE, APPROACH):
        Q, errs, ok = ik.solve(targets, ik.sample_starts(targets, 8), mode)
        assert ok.mean() > 0.97, (mode, ok.mean())
        X = ik.fk(Q[ok])
        np.testing.assert_array_less(np.linalg.norm(X[:, :3, 3] - targets[ok, :3, 3], axis=1), 5e-4 + 1e-12)
        cos = np.einsum("ij,ij->i", X[:, :3, 2], targets[ok, :3, 2])
        assert np.all(cos > np.cos(5e-3) - 1e-12)
        assert np.all((Q >= chain.lower - 1e-12) & (Q <= chain.upper + 1e-12))


def test_ik_does_not_claim_an_unreachable_pose():
    _, chain = _arm("panda")
    ik = NumericIk(chain, n_samples=20_000)
    far = np.eye(4)
    far[:3, 3] = [2.0, 0.0, 0.5]  # beyond the arm's 1.28 m
    _, errs, ok = ik.solve(far[None], ik.sample_starts(far[None], 8), POSE)
    assert not ok[0] and errs[0, 0] > 0.5


def test_chain_of_a_tcp_not_below_the_mount_is_refused():
    plant = MultibodyPlant(0.0)
    MakeParser(plant).AddModels(url="package://arplace/b21.urdf")
    plant.Finalize()
    with pytest.raises(ChainError, match="not below the mount frame"):
        chain_from_plant(plant, plant.GetFrameByName("right_arm_mount"), plant.GetFrameByName("left_tcp"))
    with pytest.raises(ChainError, match="not"):
        chain_from_plant(
            plant, plant.GetFrameByName("right_arm_mount"), plant.GetFrameByName("right_tcp"), ["right_joint1"]
        )
