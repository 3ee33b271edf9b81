"""Trial functions without Drake for executor tests (importable by spawned worker processes)."""

from arplace_drake.trials import Outcome, TrialResult


def quick(spec):
    """Succeeds at once."""
    return TrialResult(trial_id=spec.trial_id, outcome=Outcome.SUCCESS, cup_true=list(spec.cup_mean),
                       cup_estimate=list(spec.cup_mean), base_pose=[*spec.base_goal, 0.0], timings={})


def broken(spec):
    """Raises, as a trial whose robot model is wrong would."""
    raise ValueError("the gripper melted")
