"""``arplace trial`` and ``arplace collect``."""

from __future__ import annotations

import dataclasses
import pathlib

from arplace_drake.cli.common import (
    CliError,
    HelpFormatter,
    add_cache_dir,
    add_cov_arg,
    add_meshcat_host,
    add_pdm_arg,
    add_robot_arg,
    add_scenario_arg,
    add_task_arg,
    add_trial_cache_arg,
    finite_float,
    load_robot_arg,
    pdm_of,
    positive_int,
    print_json,
    seed,
    task_of,
    timeout,
    workers,
)

TRIAL_EPILOG = """examples:
  arplace trial --goal 0.05 -0.8                       grasp the default cup from (0.05, -0.8)
  arplace trial --goal 0.05 -0.8 --cup 0.1 -0.2 --cov 0.01 --seed 3 --json
  arplace trial --goal 0.05 -0.8 --judge physics --show out/trial.html
  arplace trial --goal -0.2 -0.75 --cov 0.01 --show out/trial.html --pdm out/pdm.npz   the map underneath
  arplace trial --task bottle_counter --goal 0.3 -0.75 --show out/bottle.html   another task (models/tasks/)
"""

# collect --random's rectangle for the B21 (dx0, dx1, dy0, dy1), metres.
B21_COLLECT_RECT = (-0.6, 0.6, -1.0, -0.2)

COLLECT_EPILOG = """examples:
  arplace collect --random 300 --store out/trials.sqlite            300 uniform base goals around the cup
  arplace collect --random 300 --cov 0.01 --workers 2 --tag default
  arplace collect --specs specs.jsonl --dask tcp://scheduler:8786   one TrialSpec JSON object per line
  arplace collect --random 100 --dask local                          a Dask LocalCluster on this machine

A killed collection keeps every finished trial; run the same command again and it skips them.
"""


def add_parser(sub) -> None:
    """Adds the ``trial`` and ``collect`` commands."""
    t = sub.add_parser(
        "trial",
        help="run one navigate-reach-grasp trial",
        epilog=TRIAL_EPILOG,
        description="Runs one trial: drive to --goal facing the believed cup, look again, reach, "
        "grasp, lift. Positions: the base goal is in the world frame W (the floor), the "
        "cup in the table-top frame S (x along the table's long edge, y into the "
        "table, origin at its centre); with the default scene the two coincide in x "
        "and y.",
        formatter_class=HelpFormatter,
    )
    t.add_argument(
        "--goal",
        type=finite_float,
        nargs=2,
        required=True,
        metavar=("X", "Y"),
        help="base goal (x, y) in the world frame W, m",
    )
    _belief_args(t)
    t.add_argument(
        "--cup-true",
        type=finite_float,
        nargs=2,
        metavar=("X", "Y"),
        help="the true cup (x, y) in the table-top frame S, m (none given: drawn from the belief)",
    )
    t.add_argument("--heading-offset", type=finite_float, default=0.0, help="base heading off facing the cup, rad")
    t.add_argument(
        "--arm",
        default="",
        help="the grasping arm (the B21's: right, left; 'either': the first that can reach; empty: the "
        "robot's first arm)",
    )
    add_robot_arg(t)
    add_scenario_arg(t)
    add_task_arg(t)
    t.add_argument(
        "--judge",
        choices=["kinematic", "physics"],
        default="kinematic",
        help="kinematic (geometric, milliseconds) or physics (contact simulation, about a second)",
    )
    t.add_argument("--seed", type=seed, default=0, help="seed of the trial's random choices")
    t.add_argument("--show", type=pathlib.Path, help="save a Meshcat recording of the trial as HTML")
    add_pdm_arg(t, "with --show: the ARPLACE model whose map of the belief is drawn under the recording")
    add_meshcat_host(t)
    t.add_argument("--json", action="store_true", help="print the result as one JSON object")
    t.set_defaults(func=_trial)

    c = sub.add_parser(
        "collect",
        help="run a batch of trials into a store",
        epilog=COLLECT_EPILOG,
        description="Runs a batch of trials into a SQLite store, in parallel; trials already "
        "stored are read back, not run again.",
        formatter_class=HelpFormatter,
    )
    src = c.add_mutually_exclusive_group(required=True)
    src.add_argument("--specs", type=pathlib.Path, help="JSON lines, one TrialSpec object each")
    src.add_argument("--random", type=positive_int, metavar="N", help="N base goals uniform in --rect around the cup")
    _belief_args(c)
    c.add_argument(
        "--rect",
        type=finite_float,
        nargs=4,
        default=None,
        metavar=("DX0", "DX1", "DY0", "DY1"),
        help="base goals relative to the believed cup in the table-top frame, m (none given: "
        "-0.6 0.6 -1.0 -0.2 for the B21, another robot's exploration rectangle)",
    )
    c.add_argument("--arm", default="", help="the grasping arm (empty: the robot's first)")
    add_robot_arg(c)
    add_scenario_arg(c)
    add_task_arg(c)
    c.add_argument(
        "--judge",
        choices=["kinematic", "physics"],
        default="kinematic",
        help="kinematic (geometric) or physics (contact simulation)",
    )
    c.add_argument("--seed", type=seed, default=0, help="seed of the base goals and the trials")
    c.add_argument("--store", type=pathlib.Path, default=pathlib.Path("out/trials.sqlite"), help="the trial store")
    c.add_argument("--tag", default="", help="label of these trials in the store")
    c.add_argument("--workers", type=workers, default=0, help="processes (0: one per core; 1: this process)")
    c.add_argument("--dask", help="Dask scheduler address, or 'local' for a LocalCluster (none given: local processes)")
    c.add_argument(
        "--timeout",
        type=timeout,
        default=300.0,
        help="seconds a trial may take in a worker before it is stopped and stored as 'timeout', to be "
        "retried by the next run (0: no limit)",
    )
    c.add_argument(
        "--keep-timeouts",
        action="store_true",
        help="treat trials stored as 'timeout' as done instead of trying them again",
    )
    add_cache_dir(c)
    add_trial_cache_arg(c)
    c.add_argument("-q", "--quiet", action="store_true", help="no progress output")
    c.add_argument("--json", action="store_true", help="print a summary as one JSON object")
    c.set_defaults(func=_collect)


def _belief_args(p) -> None:
    p.add_argument(
        "--cup",
        type=finite_float,
        nargs=2,
        default=None,
        metavar=("X", "Y"),
        help="believed cup (the task's object) (x, y) in the support frame S, m (none given: the scenario's "
        "cup, else the task's object_at: 0 -0.2 for the cup)",
    )
    add_cov_arg(p)


def _scene_of(args, robot) -> tuple[list, dict, object]:
    """The believed cup, the spec fields a --scenario sets (its table and the robot's start), the task.

    Without --scenario the specs keep their defaults (and so the ids of trials stored before).
    """
    from arplace_drake.scenario import load_scenario

    if args.scenario is None:
        task = task_of(args)
        return list(args.cup or task.description.object_at), {}, task
    sc = load_scenario(args.scenario, robot=robot)
    task = task_of(args, sc)
    cup = list(args.cup) if args.cup else ([sc.cup.x, sc.cup.y] if not args.task else task.description.object_at)
    s = sc.robot_start
    robot.check_start(sc.table, (s.x, s.y, s.theta), f"{args.scenario}: robot_start", task=task)
    return cup, {"table": sc.table, "start": [s.x, s.y, s.theta]}, task


def _trial(args) -> int:
    import sys

    from arplace_drake.files import check_output_file
    from arplace_drake.trials import TrialRunner, TrialSpec

    robot = load_robot_arg(args)
    arm = args.arm if args.arm == "either" else robot.default_arm(args.arm)
    cup, where, task = _scene_of(args, robot)
    spec = TrialSpec(
        cup_mean=cup,
        cup_cov=[args.cov, 0.0, 0.0, args.cov],
        cup_true=list(args.cup_true or []),
        base_goal=list(args.goal),
        heading_offset=args.heading_offset,
        arm=arm,
        judge=args.judge,
        seed=args.seed,
        robot=robot.spec_robot,
        task=task.spec_name,
        **where,
    )
    model = None
    if args.show:
        check_output_file(args.show, "--show recording")
        try:
            model = pdm_of(args, robot, quiet=args.json, task=task)
        except CliError as e:  # no --pdm, no out/pdm.npz, no shipped model
            print(f"arplace trial: the recording has no map: {e}", file=sys.stderr)
    result = TrialRunner(robot=robot, table=spec.table, task=task).run(spec)
    if args.show:
        import numpy as np

        from arplace_drake.probability_map import probability_map
        from arplace_drake.viz.meshcat import RecordTrialHtml

        grid = (
            None
            if model is None
            else probability_map(model, spec.cup_mean, np.reshape(spec.cup_cov, (2, 2)), table=spec.table)
        )
        RecordTrialHtml(spec, result, args.show, host=args.meshcat_host, probability_map=grid)
    if args.json:
        d = result.to_dict()
        d.pop("base_path")
        d.pop("arm_path")
        print_json({**d, "success": result.success})
    else:
        print(f"{result.outcome.value}: {result.detail} (trial {result.trial_id})")
        if args.show:
            print(f"wrote {args.show}")
    return 0


def _collect(args) -> int:
    import contextlib

    import numpy as np

    from arplace_drake.errors import ConfigError, shown
    from arplace_drake.files import read_text
    from arplace_drake.trials import TrialSpec, TrialStore, run_trials, specs_around
    from arplace_drake.trials.cache import open_trial_cache
    from arplace_drake.trials.seeds import trial_seeds

    if args.specs:
        specs = []
        for i, line in enumerate(read_text(args.specs, "trial specs file").splitlines(), 1):
            if line.strip():
                try:
                    specs.append(TrialSpec.from_json(line, what=f"{args.specs}:{i}"))
                except (TypeError, KeyError) as e:
                    raise ConfigError(f"{args.specs}:{i}: not a TrialSpec ({shown(str(e))})") from None
    else:
        robot = load_robot_arg(args)
        rng = np.random.default_rng(args.seed)
        lower, upper = robot.exploration_box()
        # The B21 keeps the rectangle this command always had (its trial ids depend on it).
        default = B21_COLLECT_RECT if robot.is_default else (lower[0], upper[0], lower[1], upper[1])
        dx0, dx1, dy0, dy1 = args.rect or default
        if not (dx0 < dx1 and dy0 < dy1):
            raise ConfigError(f"--rect {dx0:g} {dx1:g} {dy0:g} {dy1:g}: give DX0 < DX1 and DY0 < DY1")
        offsets = rng.uniform([dx0, dy0], [dx1, dy1], size=(args.random, 2))
        cup, where, task = _scene_of(args, robot)
        specs = specs_around(
            cup,
            offsets,
            trial_seeds("collect", args.seed, args.random),
            cov=args.cov,
            judge=args.judge,
            arm=robot.default_arm(args.arm),
            robot=robot.spec_robot,
            table=where.get("table"),
            task=task.spec_name,
        )
        if "start" in where:
            specs = [dataclasses.replace(s, start=where["start"]) for s in specs]
    with contextlib.ExitStack() as stack:
        store = stack.enter_context(TrialStore(args.store))
        cache = None if args.no_trial_cache else stack.enter_context(open_trial_cache(args.cache_dir))
        results = run_trials(
            specs,
            store=store,
            tag=args.tag,
            workers=args.workers,
            dask=args.dask,
            cache=cache,
            quiet=args.quiet or args.json,
            stage=f"collect {args.tag or 'trials'}",
            timeout=args.timeout,
            keep_timeouts=args.keep_timeouts,
        )
        counts: dict = {}
        for r in results:
            counts[r.outcome.value] = counts.get(r.outcome.value, 0) + 1
        summary = {
            "trials": len(results),
            "stored": store.count(),
            "outcomes": counts,
            "success_rate": sum(r.success for r in results) / max(len(results), 1),
            "store": str(args.store),
        }
    if args.json:
        print_json(summary)
    elif not args.quiet:
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
        print(
            f"{summary['trials']} trials ({outcomes}); success rate {summary['success_rate']:.2f}; "
            f"{args.store} holds {summary['stored']} trials"
        )
    return 0
