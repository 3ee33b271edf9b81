"""``arplace humans simulate`` and ``arplace humans learn``."""

from __future__ import annotations

import pathlib

from arplace_drake.cli.common import HelpFormatter, positive_int, print_json, seed

EPILOG = """examples:
  arplace humans simulate                    writes out/humans/seed-0/tracks.csv and events.csv (as arplace demo)
  arplace humans simulate --seed 3 --demos 20 --out-dir out/my-humans
  arplace humans learn --json                 places and their actions, from out/humans/seed-0 (arplace demo's)
  arplace humans learn --data my_kitchen/ --figure out/fig8_places.png
"""


def add_parser(sub) -> None:
    """Adds the ``humans`` commands."""
    h = sub.add_parser("humans", help="human demonstrations (paper §IV)", epilog=EPILOG, formatter_class=HelpFormatter)
    hs = h.add_subparsers(dest="humans_command", required=True)
    s = hs.add_parser(
        "simulate", help="simulate a tracked kitchen stream", epilog=EPILOG, formatter_class=HelpFormatter
    )
    s.add_argument(
        "--out-dir",
        type=pathlib.Path,
        default=None,
        help="where tracks.csv and events.csv go (none given: out/humans/seed-SEED, where arplace demo keeps them)",
    )
    s.add_argument("--seed", type=seed, default=0, help="seed of the simulated people")
    s.add_argument("--demos", type=positive_int, default=8, help="demonstrations per cup position")
    s.set_defaults(func=_simulate)
    learn = hs.add_parser(
        "learn", help="learn places from tracks.csv and events.csv", epilog=EPILOG, formatter_class=HelpFormatter
    )
    learn.add_argument(
        "--data",
        type=pathlib.Path,
        default=pathlib.Path("out/humans/seed-0"),
        help="folder with tracks.csv and events.csv (the default is where arplace demo and arplace "
        "humans simulate write seed 0's)",
    )
    learn.add_argument("--figure", type=pathlib.Path, help="write Fig. 8 (places) as PNG")
    learn.add_argument("--json", action="store_true", help="print the places as one JSON object")
    learn.set_defaults(func=_learn)


def _simulate(args) -> int:
    from arplace_drake.humans import DemonstrationConfig, simulate, write_demonstrations

    demos = simulate(DemonstrationConfig(random_seed=args.seed, demos_per_position=args.demos))
    tp, ep = write_demonstrations(demos, args.out_dir or pathlib.Path("out/humans") / f"seed-{args.seed}")
    print(f"wrote {tp} ({len(demos.tracks)} rows) and {ep} ({len(demos.events)} events)")
    return 0


def _learn(args) -> int:
    from arplace_drake.humans import HumanPlaceModel, load_events, load_tracks
    from arplace_drake.table import training_tasks

    model = HumanPlaceModel().fit(load_tracks(args.data / "tracks.csv"), load_events(args.data / "events.csv"))
    places = [
        {"centre": [round(float(v), 3) for v in p.centre], "segments": len(p.members), "actions": p.actions}
        for p in model.places_
    ]
    attributed = sum(s is not None for _, s in model.attributions_)
    if args.figure:
        from arplace_drake.config import TablePose
        from arplace_drake.frames import X_WS
        from arplace_drake.viz.plots import plot_human_places

        plot_human_places(model, X_WS(TablePose()), args.figure, cups=training_tasks())
    if args.json:
        print_json({"places": places, "events": len(model.attributions_), "attributed": attributed})
    else:
        for p in places:
            print(f"place at {p['centre']}: {p['segments']} stays, actions {p['actions'] or 'none'}")
        print(f"{attributed} of {len(model.attributions_)} events attributed to a place")
        if args.figure:
            print(f"wrote {args.figure}")
    return 0
