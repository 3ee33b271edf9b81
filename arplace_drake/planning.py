"""Motion planning with OMPL: the base in SE(2) and an arm in joint space.

Validity comes from a Drake ``SceneGraphCollisionChecker``. Each plan first tries the
straight line; only when it is blocked does OMPL's RRTConnect run, after seeding OMPL's
random numbers with the trial's seed, and for a fixed number of iterations rather than a
time, so that a plan is a pure function of its inputs and seed whatever the machine's load
(checked: the same seed gives the same path whatever was planned before in the process).
OMPL objects are kept local to each call (module-level references make nanobind report
leaks at exit).
"""

from __future__ import annotations

import numpy as np

from arplace_drake.frames import wrap

_OMPL_READY = False


def _ompl():
    global _OMPL_READY
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    if not _OMPL_READY:
        ou.setLogLevel(ou.LOG_WARN)
        _OMPL_READY = True
    return ob, og, ou


def _seed_ompl(seed: int) -> None:
    _, _, ou = _ompl()
    # OMPL warns that re-seeding after the first plan is not deterministic; in OMPL 2.0.1
    # it is (the seed generator restarts), and tests check it. Silence that one warning.
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    ou.setLogLevel(ou.LOG_WARN)


def _solve(ss, iterations: int) -> bool:
    """Runs the planner for a number of iterations.

    Runs the planner for at most ``iterations`` iterations (its termination condition is
    polled once per iteration).
    """
    ob, _, _ = _ompl()
    count = [0]

    def done() -> bool:
        count[0] += 1
        return count[0] > iterations

    condition = ob.PlannerTerminationCondition(done)
    solved = bool(ss.solve(condition)) and ss.haveExactSolutionPath()
    del condition
    return solved


class BasePlanner:
    """Plans collision-free SE(2) paths of the base with tucked arms.

    Args:
        valid: callable (x, y, theta) -> bool.
        edge_valid: callable (start xyt, end xyt) -> bool for a straight segment.
        bounds: ((xmin, ymin), (xmax, ymax)) of the workspace, metres.
        step: collision-checking step along OMPL's edges, in configuration units (that of
            the Drake checker, so that OMPL's edges are as valid as Drake's).
    """

    def __init__(self, valid, edge_valid, bounds, *, step: float = 0.02):
        self.valid, self.edge_valid = valid, edge_valid
        self.bounds = (tuple(bounds[0]), tuple(bounds[1]))
        self.step = step

    def plan(self, start, goal, *, seed: int, iterations: int = 4000):
        """Returns an (N, 3) path from start to goal, or None when none was found."""
        start = np.array(start, float)
        goal = np.array(goal, float)
        goal[2] = start[2] + wrap(goal[2] - start[2])  # the short way round
        if self.edge_valid(start, goal):
            return np.stack([start, goal])
        ob, og, _ = _ompl()
        _seed_ompl(seed)
        space = ob.SE2StateSpace()
        b = ob.RealVectorBounds(2)
        for i in range(2):
            b.setLow(i, self.bounds[0][i])
            b.setHigh(i, self.bounds[1][i])
        space.setBounds(b)
        ss = og.SimpleSetup(space)
        ss.setStateValidityChecker(lambda s: bool(self.valid(s.getX(), s.getY(), s.getYaw())))
        ss.getSpaceInformation().setStateValidityCheckingResolution(self.step / space.getMaximumExtent())
        s0, s1 = space.allocState(), space.allocState()
        for s, v in ((s0, start), (s1, goal)):
            s.setX(float(v[0]))
            s.setY(float(v[1]))
            s.setYaw(wrap(float(v[2])))
        ss.setStartAndGoalStates(s0, s1)
        ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
        if not _solve(ss, iterations):
            return None
        path = ss.getSolutionPath()
        path.interpolate()
        out = np.array(
            [
                [path.getState(i).getX(), path.getState(i).getY(), path.getState(i).getYaw()]
                for i in range(path.getStateCount())
            ]
        )
        out[:, 2] = np.unwrap(out[:, 2])
        out[0] = start
        out[-1, :2] = goal[:2]
        out[-1, 2] = out[-2, 2] + wrap(goal[2] - out[-2, 2])
        del ss, space
        return out if _edges_valid(out, self.edge_valid) else None


class ArmPlanner:
    """Plans collision-free joint-space paths of one arm.

    Args:
        valid: callable (q6) -> bool.
        edge_valid: callable (q_start, q_end) -> bool.
        lower, upper: joint limits.
    """

    def __init__(self, valid, edge_valid, lower, upper, *, step: float = 0.02):
        self.valid, self.edge_valid = valid, edge_valid
        self.lower, self.upper = np.asarray(lower, float), np.asarray(upper, float)
        self.step = step

    def plan(self, start, goal, *, seed: int, iterations: int = 4000):
        """Returns an (N, 6) path, or None."""
        start, goal = np.asarray(start, float), np.asarray(goal, float)
        if self.edge_valid(start, goal):
            return np.stack([start, goal])
        ob, og, _ = _ompl()
        _seed_ompl(seed)
        n = len(start)
        space = ob.RealVectorStateSpace(n)
        b = ob.RealVectorBounds(n)
        for i in range(n):
            b.setLow(i, float(self.lower[i]))
            b.setHigh(i, float(self.upper[i]))
        space.setBounds(b)
        ss = og.SimpleSetup(space)
        ss.setStateValidityChecker(lambda s: bool(self.valid(np.array([s[i] for i in range(n)]))))
        ss.getSpaceInformation().setStateValidityCheckingResolution(self.step / space.getMaximumExtent())
        s0, s1 = space.allocState(), space.allocState()
        for i in range(n):
            s0[i], s1[i] = float(start[i]), float(goal[i])
        ss.setStartAndGoalStates(s0, s1)
        ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
        if not _solve(ss, iterations):
            return None
        # No simplification: OMPL's is bounded by time, so its result would depend on the
        # machine's speed, and trials must be pure functions of their inputs.
        path = ss.getSolutionPath()
        out = np.array([[path.getState(k)[i] for i in range(n)] for k in range(path.getStateCount())])
        del ss, space
        return out if _edges_valid(out, self.edge_valid) else None


def _edges_valid(path: np.ndarray, edge_valid) -> bool:
    """OMPL checks edges by its own sampling; the path is kept only if Drake agrees."""
    return all(edge_valid(a, b) for a, b in zip(path, path[1:]))
