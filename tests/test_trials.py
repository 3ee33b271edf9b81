"""Trials: spec checks, determinism, outcomes, planners, and the two judges."""

import dataclasses
import math

import numpy as np
import pytest

from arplace_drake import frames
from arplace_drake import trials as dut
from arplace_drake.errors import ConfigError


@pytest.fixture(scope="module")
def runner():
    return dut.TrialRunner()


GOOD_GOAL = [0.05, -0.8]  # 0.6 m in front of the default cup, facing it


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(cup_mean=[float("nan"), -0.2]), "finite"),
        (dict(cup_cov=[0.01, 0.0, 0.0, -0.01]), "not positive semi-definite"),
        (dict(cup_cov=[0.01, 0.005, 0.0, 0.01]), "not symmetric"),
        (dict(cup_cov=[0.01, 0.0, 0.0]), "4 finite numbers"),
        (dict(base_goal=[4.0, 0.0]), "off the map"),
        (dict(cup_mean=[0.0, -0.39]), "off the table top"),
        (dict(cup_true=[0.9, 0.0]), "off the table top"),
        (dict(arm="mid dle"), "arm must"),
        (dict(arm="middle"), "robot b21 has no arm 'middle'"),
        (dict(judge="dream"), "judge must be"),
    ],
)
def test_bad_specs_are_refused(runner, change, match):
    with pytest.raises(ConfigError, match=match):
        runner.run(dataclasses.replace(dut.TrialSpec(), **change))


def test_trial_id_is_a_hash_of_the_spec():
    a, b = dut.TrialSpec(seed=1), dut.TrialSpec(seed=1)
    assert a.trial_id == b.trial_id
    assert a.trial_id != dut.TrialSpec(seed=2).trial_id
    assert dut.TrialSpec.from_json(a.to_json()) == a


def test_same_spec_same_outcome_in_a_fresh_runner(runner):
    spec = dut.TrialSpec(cup_cov=[0.004, 0, 0, 0.004], base_goal=GOOD_GOAL, seed=7)
    first = runner.run(spec)
    for other in ([0.3, -0.9], [-0.2, -1.0]):  # other plans in between change nothing
        runner.run(dataclasses.replace(spec, base_goal=other))
    assert runner.run(spec).same_outcome(first)
    assert dut.TrialRunner().run(spec).same_outcome(first)


def test_outcomes_of_hand_picked_goals(runner):
    assert runner.run(dut.TrialSpec(base_goal=GOOD_GOAL)).outcome == dut.Outcome.SUCCESS
    # Overlapping the table's front edge (y = -0.4) with the 0.26 m base.
    assert runner.run(dut.TrialSpec(base_goal=[0.0, -0.5])).outcome == dut.Outcome.BASE_GOAL_IN_COLLISION
    # 1.4 m from the cup: beyond the 0.70 m arm.
    assert runner.run(dut.TrialSpec(base_goal=[0.0, -1.6])).outcome == dut.Outcome.UNREACHABLE


def test_a_confident_wrong_belief_fails_at_the_judge(runner):
    r = runner.run(dut.TrialSpec(base_goal=GOOD_GOAL, cup_true=[0.06, -0.2]))  # cup 6 cm to the side
    assert r.outcome in (dut.Outcome.GRASP_MISSED, dut.Outcome.CUP_KNOCKED_OVER)
    assert r.cup_estimate == pytest.approx([0.0, -0.2], abs=1e-6)  # zero covariance: no update


def test_perception_on_arrival_corrects_an_uncertain_belief(runner):
    spec = dut.TrialSpec(base_goal=GOOD_GOAL, cup_cov=[0.0025, 0, 0, 0.0025], seed=3)
    r = runner.run(spec)
    belief_error = np.linalg.norm(np.subtract(r.cup_true, spec.cup_mean))
    estimate_error = np.linalg.norm(np.subtract(r.cup_true, r.cup_estimate))
    assert estimate_error < 0.005 and estimate_error < belief_error


def test_true_cups_drawn_from_a_belief_near_the_edge_stay_on_the_table():
    spec = dut.TrialSpec(cup_mean=[0.0, -0.33], cup_cov=[0.01, 0, 0, 0.01])
    rng = np.random.default_rng(0)
    xy = np.array([dut.draw_true_cup(spec, rng) for _ in range(500)])
    assert xy[:, 1].min() >= -0.4 + 0.035 - 1e-12
    assert xy[:, 1].std() > 0.02


def test_base_path_around_the_table_is_collision_free(runner):
    spec = dut.TrialSpec(start=[0.0, 1.3, -math.pi / 2], base_goal=GOOD_GOAL, seed=4)
    r = runner.run(spec)
    path = np.array(r.base_path)
    assert len(path) > 2  # the straight line crosses the table
    assert np.allclose(path[0], spec.start) and np.allclose(path[-1][:2], GOOD_GOAL)
    for a, b in zip(path, path[1:]):
        assert runner.checker.edge_free(runner.checker.q(a), runner.checker.q(b))
    again = dut.TrialRunner().run(spec)
    np.testing.assert_allclose(np.array(again.base_path), path)  # seeded OMPL: same path


def test_arm_path_starts_tucked_and_ends_at_the_grasp(runner):
    from arplace_drake import kinematics

    r = runner.run(dut.TrialSpec(base_goal=GOOD_GOAL))
    path = np.array(r.arm_path)
    np.testing.assert_allclose(path[0], runner.robot.arm("right").tuck)
    X_WB = frames.X_WB(r.base_pose)
    p_WT = (X_WB @ runner.robot.arm("right").X_BA @ kinematics.forward_kinematics(path[-1]))[:3, 3]
    p_WO = frames.X_WO(dut.TrialSpec().table, r.cup_estimate)[:3, 3]
    np.testing.assert_allclose(p_WT, p_WO + [0, 0, 0.05], atol=1e-6)


def test_physics_judge_agrees_with_the_kinematic_judge_on_clear_cases(runner):
    good = dut.TrialSpec(base_goal=GOOD_GOAL)
    assert runner.run(dataclasses.replace(good, judge="physics")).outcome == dut.Outcome.SUCCESS
    off = dataclasses.replace(good, cup_true=[0.07, -0.2])
    assert not runner.run(dataclasses.replace(off, judge="physics")).success
    assert not runner.run(off).success


def test_closed_loop_belief_from_the_localizer(runner):
    """From 1.4 m the camera narrows a broad prior to a few centimetres, then to millimetres."""
    spec = dut.TrialSpec(
        cup_mean=[0.1, -0.1],
        cup_cov=[0.04, 0, 0, 0.04],
        cup_true=[0.0, -0.2],
        belief="localizer",
        base_goal=GOOD_GOAL,
        seed=2,
    )
    r = runner.run(spec)
    assert r.outcome == dut.Outcome.SUCCESS
    assert np.linalg.norm(np.subtract(r.cup_estimate, r.cup_true)) < 0.005
    with pytest.raises(ConfigError, match="belief must be"):
        runner.run(dataclasses.replace(spec, belief="oracle"))


def test_either_arm_uses_the_right_arm_when_it_can_and_the_left_when_only_it_can(runner):
    for x in (-0.3, 0.3):  # standing left of the cup, then right of it
        spec = dut.TrialSpec(base_goal=[x, -0.78], seed=1)
        right = runner.run(spec)
        left = runner.run(dataclasses.replace(spec, arm="left"))
        either = runner.run(dataclasses.replace(spec, arm="either"))
        expected = right if right.arm == "right" else left
        assert either.outcome == expected.outcome and either.arm == expected.arm
        assert either.arm_path == expected.arm_path
    # The hand-checked geometry: the right arm reaches from the left of the cup, the left arm from its right.
    assert runner.run(dut.TrialSpec(base_goal=[-0.3, -0.78], arm="either", seed=1)).arm == "right"
    assert runner.run(dut.TrialSpec(base_goal=[0.3, -0.78], arm="either", seed=1)).arm == "left"
    with pytest.raises(ConfigError, match="no arm 'both'"):
        runner.run(dut.TrialSpec(arm="both"))
