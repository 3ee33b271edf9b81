"""Closed-form IK of the arm against its forward kinematics."""

import numpy as np

from arplace_drake import kinematics as dut


def test_ik_recovers_every_sampled_configuration():
    arm = dut.POWERCUBE_ARM
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.lower, arm.upper, size=(5000, 6))
    X = dut.forward_kinematics(q)
    qs, ok = dut.inverse_kinematics(X)
    # Every pose reached by a joint vector within limits is solved ...
    assert ok.any(axis=1).all()
    # ... every reported solution reproduces the pose ...
    err = np.abs(dut.forward_kinematics(qs) - X[:, None]).max(axis=(-1, -2))
    assert err[ok].max() < 1e-9
    # ... and the original configuration is among the solutions.
    assert (np.abs(qs - q[:, None]).max(-1) < 1e-6).any(axis=1).all()


def test_ik_refuses_a_pose_out_of_reach_and_respects_limits():
    X = np.eye(4)[None].repeat(2, 0)
    X[0, :3, 3] = [0.0, 0.0, 0.9]  # beyond the 0.70 m reach
    X[1, :3, 3] = [0.0, 0.0, 0.70]  # straight up, TCP pointing up: q = 0
    _, ok = dut.inverse_kinematics(X)
    assert not ok[0].any() and ok[1].any()
    tight = dut.ArmGeometry(lower=(-0.1,) * 6, upper=(0.1,) * 6)
    X2 = dut.forward_kinematics(np.array([[0.5, 0, 0, 0, 0, 0]]))
    assert not dut.inverse_kinematics(X2, tight)[1].any()
    assert dut.inverse_kinematics(X2)[1].any()
