"""``arplace episode``: one closed-loop fetch in one Drake diagram, live in Meshcat or recorded."""

from __future__ import annotations

import pathlib

from arplace_drake.cli.common import (
    HelpFormatter,
    add_cache_dir,
    add_cov_arg,
    add_meshcat_host,
    add_pdm_arg,
    add_robot_arg,
    add_scenario_arg,
    add_task_arg,
    bounded_float,
    finite_float,
    load_robot_arg,
    pdm_of,
    positive_float,
    print_json,
    scenario_of,
    seed,
)

EPILOG = """examples:
  arplace episode --cup 0 -0.2 --cov 0.01 --html out/episode.html   an ARPLACE episode (the shipped model), recorded
  arplace episode --meshcat                                     live in Meshcat at real time; Ctrl-C ends
  arplace episode --pdm out/pdm.npz --cov 0.04                  with the model your demo fitted
  arplace episode --cup 0.2 -0.15 --cov 0.04 --online --json    least commitment: replan while driving
  arplace episode --strategy fixed --cov 0.01 --seed 4          FIXED at its a-priori offset
  arplace episode --strategy goal --goal 0.05 -0.8              a given base goal (world frame)
"""


def add_parser(sub) -> None:
    """Adds the ``episode`` command."""
    e = sub.add_parser(
        "episode",
        help="one closed-loop fetch in one Drake diagram, live in Meshcat or recorded",
        epilog=EPILOG,
        formatter_class=HelpFormatter,
        description="Runs one fetch episode in one Drake diagram (systems/episode.py): the contact "
        "simulation of the robot, the table and the cup; the camera, the Kalman "
        "localiser, the ARPLACE map and a goal selector in the loop; a supervisor that "
        "looks, drives along an OMPL path, looks again and turns, reaches, closes and "
        "lifts. The true cup is drawn from the belief (--cup, --cov) with --seed unless "
        "--cup-true is given. Positions: the cup in the table-top frame S, a base goal "
        "in the world frame W.",
    )
    e.add_argument(
        "--strategy",
        choices=["arplace", "fixed", "goal"],
        default="arplace",
        help="arplace: the map's best cell; fixed: FIXED at the robot's a-priori offset from the belief; goal: --goal",
    )
    add_pdm_arg(e, "the ARPLACE model (a PDM file) the map comes from")
    e.add_argument(
        "--cup",
        type=finite_float,
        nargs=2,
        default=None,
        metavar=("X", "Y"),
        help="believed cup (x, y) in the table-top frame S, m (none given: the scenario's cup)",
    )
    add_cov_arg(e)
    e.add_argument(
        "--cup-true",
        type=finite_float,
        nargs=2,
        metavar=("X", "Y"),
        help="the true cup (x, y) in the table-top frame S, m (none given: drawn from the belief)",
    )
    e.add_argument(
        "--goal",
        type=finite_float,
        nargs=2,
        metavar=("X", "Y"),
        help="the base goal (x, y) in the world frame W of --strategy goal, m",
    )
    e.add_argument(
        "--online",
        action="store_true",
        help="least commitment: keep observing while driving and replan when the goal moves",
    )
    e.add_argument(
        "--replan-threshold",
        type=positive_float,
        default=0.10,
        help="with --online: replan when the goal moved more than this, m",
    )
    e.add_argument(
        "--commit-distance",
        type=positive_float,
        default=0.5,
        help="with --online: no replanning closer to the goal than this, m",
    )
    e.add_argument(
        "--look",
        type=bounded_float(0.0, 120.0),
        default=0.0,
        help="seconds the camera watches from the start before the goal is chosen",
    )
    e.add_argument("--heading-offset", type=finite_float, default=0.0, help="base heading off facing the cup, rad")
    e.add_argument("--arm", default="", help="the grasping arm (empty: the robot's first; 'either')")
    add_robot_arg(e)
    add_scenario_arg(e)
    add_task_arg(e)
    e.add_argument("--seed", type=seed, default=0, help="seed of the true cup, the camera noise and the planners")
    e.add_argument(
        "--meshcat",
        action="store_true",
        help="serve a live Meshcat at real-time rate, print its URL, and stay until Ctrl-C",
    )
    e.add_argument("--html", type=pathlib.Path, help="save a recording of the contact simulation as HTML")
    add_meshcat_host(e)
    add_cache_dir(e)
    e.add_argument("--json", action="store_true", help="print the result as one JSON object")
    e.set_defaults(func=_episode)


def _episode(args) -> int:
    import dataclasses

    import numpy as np

    from arplace_drake.errors import ConfigError
    from arplace_drake.files import check_output_file
    from arplace_drake.systems.diagrams import run
    from arplace_drake.systems.episode import EpisodeConfig
    from arplace_drake.task import load_task
    from arplace_drake.trials.spec import TrialSpec, draw_true_cup

    robot = load_robot_arg(args)
    sc = scenario_of(args, robot)
    task = load_task(sc.task)
    cup = np.asarray(args.cup if args.cup else (sc.cup.x, sc.cup.y), float)
    cov = np.diag([args.cov, args.cov])
    # The episode's spec is checked exactly as a trial's (cup and true cup on the table, the goal
    # on the map, the arm's name) before any Drake system is built.
    start = [sc.robot_start.x, sc.robot_start.y, sc.robot_start.theta]
    spec = TrialSpec(
        cup_mean=cup.tolist(),
        cup_cov=cov.reshape(4).tolist(),
        cup_true=list(args.cup_true or []),
        table=sc.table,
        seed=args.seed,
        start=start,
        heading_offset=args.heading_offset,
        arm=robot.default_arm(args.arm) if args.arm != "either" else "either",
        base_goal=list(args.goal) if args.goal else TrialSpec().base_goal,
        task=task.spec_name,
    ).validate()
    true_cup = draw_true_cup(spec, np.random.default_rng(args.seed))
    config = EpisodeConfig(
        look_at_start=args.look,
        heading_offset=args.heading_offset,
        arm=args.arm,
        online=args.online,
        replan_threshold=args.replan_threshold,
        commit_distance=args.commit_distance,
        seed=args.seed,
    ).validate()
    model = None
    if args.strategy == "arplace":
        model = pdm_of(args, robot, quiet=args.json, task=task)
    elif args.strategy == "goal" and args.goal is None:
        raise ConfigError("--strategy goal needs --goal X Y (world frame)")
    if args.html:
        check_output_file(args.html, "--html recording")
    # FIXED's a-priori offset is that of the arm the episode uses (the first for 'either'); its map
    # comes from the cache (built there on first use), nothing is written into an output folder.
    scenario = dataclasses.replace(
        sc.with_cup(true_cup).with_belief(cup, cov), arm=args.arm if args.arm != "either" else ""
    )
    meshcat = None
    if args.meshcat or args.html:
        from arplace_drake.viz.meshcat import MakeMeshcat

        meshcat = MakeMeshcat(args.meshcat_host)
        if args.meshcat:
            print(f"Meshcat: {meshcat.web_url()} (open it now: the episode runs at real time)", flush=True)
    result = run(
        scenario=scenario,
        model=model,
        strategy=args.strategy,
        goal=args.goal,
        config=config,
        seed=args.seed,
        meshcat=meshcat,
        html=args.html,
        realtime_rate=1.0 if args.meshcat else 0.0,
        cache_dir=args.cache_dir,
    )
    result = dataclasses.replace(result, true_cup=true_cup.tolist())
    if args.json:
        print_json({k: v for k, v in result.to_dict().items() if k != "base_path"})
    else:
        replans = f", {result.replans} replans" if args.online else ""
        print(
            f"{result.outcome}: {result.detail} ({result.sim_seconds:.1f} s simulated in "
            f"{result.wall_seconds:.1f} s{replans}; goal {np.round(result.goal or [], 3).tolist()})"
        )
        if args.html:
            print(f"wrote {args.html}")
    if args.meshcat:
        import time

        print(f"Meshcat stays at {meshcat.web_url()}; Ctrl-C ends", flush=True)
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            return 0
    return 0
