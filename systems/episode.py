"""The supervisor of a fetch episode: look, choose a goal, drive, look again, reach, grasp, lift.

:class:`EpisodeSupervisor` is a LeafSystem with discrete phases (the ``phase`` output):
``LOOK`` (the camera watches from the start for ``look_at_start`` seconds), then the goal is
read from the selector and the base path planned; ``DRIVE`` (with ``online``, least
commitment: the localiser keeps observing, the map and the goal follow, and the supervisor
replans when the goal has moved more than ``replan_threshold`` while the base is farther
than ``commit_distance`` from it); ``LOOK_AGAIN`` (``look_on_arrival`` seconds of close-range
observations, then the base turns to face the estimate); ``REACH`` (IK and an OMPL arm path
to the estimated cup, close, lift); ``DONE``. It plans with a
:class:`~arplace_drake.trials.TrialRunner`'s :class:`~arplace_drake.trials.planner.FetchPlanner`
(the goal pose, its check, the base path, the turn and the reach decided exactly as in a trial) and
judges the grasp as the physics judge does (:func:`arplace_drake.trials.physics.grasp_outcome`).
:func:`arplace_drake.systems.diagrams.MakeArplaceEpisode` builds the diagram around it.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import BasicVector, LeafSystem

from arplace_drake import frames
from arplace_drake.errors import ConfigError, shown
from arplace_drake.robot.control import drive_knots, manipulation_knots
from arplace_drake.trials.physics import grasp_outcome_of_poses
from arplace_drake.trials.planner import Failure
from arplace_drake.trials.runner import TrialRunner
from arplace_drake.trials.spec import Outcome

OUTCOMES = list(Outcome)
# The longest look an episode takes, seconds (a look of 1e9 s would simulate for ever).
MAX_LOOK_SECONDS = 120.0
# Seeds are unsigned 32-bit integers (Drake's RandomGenerator).
MAX_SEED = 2**32 - 1


@dataclasses.dataclass
class EpisodeResult:
    """How an episode went: what it decided, and how it ended (every field JSON-able)."""

    # The outcome (an Outcome's value; None while the episode runs) and its explanation.
    outcome: str | None
    detail: str
    # The phase reached (a Phase's name) and the arm used.
    phase: str
    arm: str
    # The base goal (x, y) in the world driven to last, and every goal planned to, in order.
    goal: list | None
    goals: list
    # How often the base path was replanned while driving (online episodes).
    replans: int
    # The localiser's estimate of the cup (x, y, table-top frame) the reach was planned for.
    estimate: list | None
    # The base path's (x, y, theta) knots, world frame.
    base_path: list
    # The simulated time of the supervisor's context, seconds.
    time: float
    # Simulated and wall-clock seconds of the run (set by run_episode).
    sim_seconds: float = 0.0
    wall_seconds: float = 0.0
    # The true cup (x, y, table-top frame), when the caller drew it.
    true_cup: list | None = None

    def to_dict(self) -> dict:
        """The result as a dict (for JSON)."""
        return dataclasses.asdict(self)


class Phase(enum.IntEnum):
    """The supervisor's phases, in order."""

    LOOK = 0
    DRIVE = 1
    LOOK_AGAIN = 2
    REACH = 3
    DONE = 4


@dataclasses.dataclass
class EpisodeConfig:
    """How an episode runs."""

    # Seconds the camera watches from the start before the goal is chosen (0: the goal comes
    # from the prior belief, as in Table II's trials).
    look_at_start: float = 0.0
    # Seconds of close-range observations on arrival, before turning to face the estimate.
    look_on_arrival: float = 1.0
    # Turn in place on arrival to face the estimate (as the trials do).
    turn_on_arrival: bool = True
    # The base's heading at the goal relative to facing the believed cup, radians.
    heading_offset: float = 0.0
    # The arm ("" the robot's first; "either": each in the description's order).
    arm: str = ""
    # Least commitment: replan while driving when the goal moves (beyond the paper).
    online: bool = False
    # ... by more than this, metres ...
    replan_threshold: float = 0.10
    # ... while the base is farther than this from its goal, metres.
    commit_distance: float = 0.5
    # The supervisor's and the localiser's periods, seconds.
    tick: float = 0.05
    observe_period: float = 0.1
    # The OMPL planners' seed.
    seed: int = 0

    def validate(self) -> "EpisodeConfig":
        """Refuses values an episode cannot run with (naming the field); returns self."""
        for name, lo, hi in (
            ("look_at_start", 0.0, MAX_LOOK_SECONDS),
            ("look_on_arrival", 0.0, MAX_LOOK_SECONDS),
            ("heading_offset", -2 * np.pi, 2 * np.pi),
            ("replan_threshold", 1e-3, 10.0),
            ("commit_distance", 0.0, 10.0),
            ("tick", 1e-3, 1.0),
            ("observe_period", 1e-3, 10.0),
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and lo <= v <= hi):
                raise ConfigError(f"episode {name} must be a finite number from {lo:g} to {hi:g}, not {shown(v)}")
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, (int, np.integer))
            or not 0 <= self.seed <= MAX_SEED
        ):
            raise ConfigError(f"episode seed must be an integer from 0 to {MAX_SEED}, not {shown(self.seed)}")
        return self


@dataclasses.dataclass
class _Memory:
    """What the supervisor knows: its abstract state (replaced, never changed in place)."""

    phase: Phase = Phase.LOOK
    times: np.ndarray = None  # the desired trajectory's knots (absolute times) ...
    knots: np.ndarray = None  # ... and robot positions (n, K)
    until: float = 0.0  # when the current phase's motion or wait ends
    goal: np.ndarray = None  # the base pose aimed at
    base_path: list = dataclasses.field(default_factory=list)
    goals: list = dataclasses.field(default_factory=list)  # every goal chosen (x, y), replans included
    replans: int = 0
    considered: np.ndarray = None  # the last goal input a replan was decided on
    estimate: np.ndarray = None
    arm: str = ""
    grasp: int = 0  # the grasp reached: its index in the task's grasp set
    lifted_once: bool = False
    outcome: Outcome | None = None
    detail: str = ""


class EpisodeSupervisor(LeafSystem):
    """The episode's state machine; sends the robot's desired state to its PD controllers.

    .. pydrake_system::
        name: EpisodeSupervisor
        input_ports:
        - plant_state
        - body_poses
        - cup_mean
        - base_goal
        - goal_valid
        output_ports:
        - desired_state
        - outcome
        - phase

    ``cup_mean`` (2) is the belief in the **table-top frame**, ``base_goal`` (2) the selector's
    goal in the **world frame**, ``goal_valid`` (1) whether it has one; ``desired_state``
    (2 n) the desired [q; v] of the robot's one-DOF joints (the order of
    :class:`arplace_drake.robot.control.RobotPd`); ``outcome`` (1) -1 while running, then
    the index of the :class:`~arplace_drake.trials.Outcome` in ``list(Outcome)``;
    ``phase`` (1) the :class:`Phase`. :meth:`result` reads everything it decided.
    """

    def __init__(self, runner: TrialRunner, plant, models, pd, config: EpisodeConfig):
        super().__init__()
        self.set_name("episode_supervisor")  # a readable default name, as Drake's own systems have
        self._planner, self._plant, self._models, self._pd, self._config = runner.planner, plant, models, pd, config
        self._robot = runner.robot
        self._table = runner.table
        self._arms = (
            tuple(self._robot.arm_names()) if config.arm == "either" else (self._robot.default_arm(config.arm),)
        )
        self._task = runner.task
        self._cup = plant.GetBodyByName(self._task.object_body, models.cup).index()
        # Each arm's TCP: its body and its pose on that body (poses come from the plant's body_poses port).
        self._tcp = {
            a: (
                plant.GetFrameByName(self._robot.arms[a].description.tcp_frame).body().index(),
                plant.GetFrameByName(self._robot.arms[a].description.tcp_frame).GetFixedPoseInBodyFrame(),
            )
            for a in self._arms
        }
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._mean = self.DeclareVectorInputPort("cup_mean", 2)
        self._goal = self.DeclareVectorInputPort("base_goal", 2)
        self._valid = self.DeclareVectorInputPort("goal_valid", 1)
        q0 = pd.q_default
        self._memory = self.DeclareAbstractState(
            AbstractValue.Make(_Memory(times=np.array([0.0, 1.0]), knots=np.column_stack([q0, q0])))
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.tick, 0.0, self._Update)
        memory_ticket = {self.abstract_state_ticket(self._memory)}
        self.DeclareVectorOutputPort(
            "desired_state", 2 * pd.n, self._CalcDesired, prerequisites_of_calc={self.time_ticket(), *memory_ticket}
        )
        self.DeclareVectorOutputPort("outcome", 1, self._CalcOutcome, prerequisites_of_calc=memory_ticket)
        self.DeclareVectorOutputPort(
            "phase", 1, lambda c, o: o.SetFromVector([float(self._mem(c).phase)]), prerequisites_of_calc=memory_ticket
        )

    # -- outputs --------------------------------------------------------------------------

    def _mem(self, context) -> _Memory:
        return context.get_abstract_state(self._memory).get_value()

    def _CalcDesired(self, context, output: BasicVector) -> None:
        q, v = _first_order_hold(self._mem(context), context.get_time())
        output.SetFromVector(np.concatenate([q, v]))

    def _CalcOutcome(self, context, output: BasicVector) -> None:
        m = self._mem(context)
        output.SetFromVector([-1.0 if m.outcome is None else float(OUTCOMES.index(m.outcome))])

    def result(self, context) -> "EpisodeResult":
        """What the episode decided and how it ended, from the supervisor's context."""
        m = self._mem(context)
        return EpisodeResult(
            outcome=None if m.outcome is None else m.outcome.value,
            detail=m.detail,
            phase=m.phase.name,
            arm=m.arm,
            goal=None if m.goal is None else m.goal.tolist(),
            goals=[list(map(float, g)) for g in m.goals],
            replans=m.replans,
            estimate=None if m.estimate is None else m.estimate.tolist(),
            base_path=[list(map(float, b)) for b in m.base_path],
            time=float(context.get_time()),
        )

    # -- the state machine ----------------------------------------------------------------

    def _Update(self, context, state) -> None:
        m = dataclasses.replace(self._mem(context))
        t = context.get_time()
        x = self._state.Eval(context)
        X_WO = self._poses.Eval(context)[self._cup]
        try:
            if m.phase == Phase.LOOK and t >= self._config.look_at_start - 1e-9:
                self._plan_drive(context, m, t, x)
            elif m.phase == Phase.DRIVE:
                self._drive(context, m, t)
            elif m.phase == Phase.LOOK_AGAIN and t >= m.until - 1e-9:
                self._reach(context, m, t)
            elif m.phase == Phase.REACH:
                m.lifted_once |= X_WO.translation()[2] - self._task.surface_height > 0.03
                if t >= m.until - 1e-9:
                    body, X_BT = self._tcp[m.arm]
                    X_WT = self._poses.Eval(context)[body] @ X_BT
                    m.outcome, m.detail = grasp_outcome_of_poses(
                        X_WO, X_WT, self._robot.arms[m.arm].gripper, m.lifted_once, self._task, m.grasp
                    )
                    m.phase = Phase.DONE
        except _Failure as f:
            m.outcome, m.detail, m.phase = f.outcome, f.detail, Phase.DONE
            m.times, m.knots = _hold(_first_order_hold(m, t)[0], t)
        state.get_mutable_abstract_state(self._memory).set_value(m)

    def _plan_drive(self, context, m: _Memory, t: float, x) -> None:
        """Reads the goal and plans the base path from where the base is (LOOK -> DRIVE)."""
        if self._valid.Eval(context)[0] < 0.5:
            return  # no goal yet: keep looking
        planner = self._planner
        goal = planner.goal_pose(self._goal.Eval(context), self._mean.Eval(context), self._config.heading_offset)
        cup_xy = frames.world_to_table(
            self._table, self._poses.Eval(context)[self._cup].translation()[:2], self._task.X_FS
        )
        start = x[self._models.base_q] if m.phase == Phase.LOOK else _first_order_hold(m, t)[0][self._local["base"]]
        path = planner.check_goal(goal, cup_xy) or planner.plan_base(start, goal, seed=self._config.seed + m.replans)
        if isinstance(path, Failure):
            m.goal = goal
            raise _Failure(path.outcome, path.detail)
        q_now = _first_order_hold(m, t)[0]
        times, knots = drive_knots(
            self._robot, self._arms[0], self._local, q_now, path, self._robot.arms[self._arms[0]].tuck
        )
        m.times, m.knots, m.until = t + times, knots, t + times[-1]
        m.goal, m.phase = path[-1], Phase.DRIVE
        m.base_path = m.base_path[: _driven(m.base_path, start)] + [list(p) for p in path]
        m.goals = m.goals + [self._goal.Eval(context).copy()]  # a new list: the old state keeps its own
        m.considered = m.goals[-1]

    @property
    def _local(self) -> dict:
        return self._pd.local[self._arms[0]]

    def _drive(self, context, m: _Memory, t: float) -> None:
        """Drives; with ``online``, replans when the goal moved and the base is not yet committed."""
        c = self._config
        if c.online and t < m.until - 0.5:
            here = _first_order_hold(m, t)[0][self._local["base"]]
            goal_now = self._goal.Eval(context).copy()
            moved = np.linalg.norm(goal_now - m.considered)
            if (
                moved > c.replan_threshold
                and np.linalg.norm(here[:2] - m.goal[:2]) > c.commit_distance
                and self._valid.Eval(context)[0] > 0.5
            ):
                m.considered = goal_now
                trial = dataclasses.replace(m, replans=m.replans + 1)
                try:
                    self._plan_drive(context, trial, t, None)
                except _Failure:
                    return  # a new goal it cannot reach (in collision, no path): keep the old plan
                vars(m).update(vars(trial))
                return
        if t >= m.until - 1e-9:
            m.phase, m.until = Phase.LOOK_AGAIN, t + c.look_on_arrival

    def _reach(self, context, m: _Memory, t: float) -> None:
        """Turns to face the estimate, plans the reach and its grasp and lift (LOOK_AGAIN -> REACH)."""
        c = self._config
        m.estimate = self._mean.Eval(context).copy()
        goal, q_now = m.goal, _first_order_hold(m, t)[0]
        times, knots = np.array([t]), q_now[:, None]
        turned = self._planner.turn_to_face(goal, m.estimate, c.heading_offset) if c.turn_on_arrival else None
        if turned is not None:
            dt, dq = drive_knots(
                self._robot,
                self._arms[0],
                self._local,
                q_now,
                np.stack([goal, turned]),
                self._robot.arms[self._arms[0]].tuck,
            )
            times, knots = t + dt[1:], dq[:, 1:]
            m.base_path = m.base_path + [list(turned)]
            m.goal = goal = turned
        reached = self._planner.plan_reach(goal, m.estimate, self._arms, c.seed)
        if isinstance(reached, Failure):
            m.times, m.knots = _hold(knots[:, -1], times[-1])
            raise _Failure(reached.outcome, reached.detail)
        m.arm, m.grasp, arm_path = reached.arm, reached.grasp, reached.path
        local = self._pd.local[m.arm]
        more_t, more_q = manipulation_knots(self._robot, m.arm, local, knots[:, -1], goal, arm_path, t0=times[-1])
        if times[0] > t:
            times, knots = np.concatenate([[t], times]), np.column_stack([q_now, knots])
        m.times, m.knots = np.concatenate([times, more_t]), np.column_stack([knots, more_q])
        m.until, m.phase = float(m.times[-1]), Phase.REACH


class _Failure(Exception):
    def __init__(self, outcome: Outcome, detail: str):
        super().__init__(detail)
        self.outcome, self.detail = outcome, detail


def _first_order_hold(m: _Memory, t: float) -> tuple[np.ndarray, np.ndarray]:
    """The desired positions and velocities at t on the piecewise-linear trajectory (held after its end)."""
    times, knots = m.times, m.knots
    if t <= times[0]:
        return knots[:, 0].copy(), np.zeros(len(knots))
    if t >= times[-1]:
        return knots[:, -1].copy(), np.zeros(len(knots))
    k = int(np.searchsorted(times, t, side="right")) - 1
    s = (t - times[k]) / (times[k + 1] - times[k])
    v = (knots[:, k + 1] - knots[:, k]) / (times[k + 1] - times[k])
    return knots[:, k] + s * (knots[:, k + 1] - knots[:, k]), v


def _hold(q, t: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([t, t + 1.0]), np.column_stack([q, q])


def _driven(path: list, here) -> int:
    """How many points of a base path lie before the point nearest ``here`` (a replan keeps them)."""
    if not path:
        return 0
    d = [np.linalg.norm(np.asarray(p[:2]) - np.asarray(here[:2])) for p in path]
    return int(np.argmin(d)) + 1
