#!/usr/bin/env python3
"""Load benchmark: a large kinematic collection on local workers, its memory, and the store.

Runs ``--trials`` kinematic trials (default 10,000: base goals uniform in the Table I
rectangle around the 12 training cups) with ``--workers`` processes into a fresh store,
sampling the resident memory of this process and its workers every half second. Then
times the store queries the learning needs at that size. Prints one JSON object:

- ``peak_rss_mb``: the highest summed RSS of this process and its workers;
- ``rss_mb_at``: summed RSS when 10 %, 50 % and 90 % of the trials were stored, and
  ``rss_growth`` = RSS at 90 % / RSS at 10 % (flat memory: near 1);
- ``trials_per_s`` and ``seconds``;
- ``query_ms``: ``done`` for every id, ``samples`` for a tag and for each of the 12 cups,
  ``outcomes``, ``count``, and 100 ``get`` calls;
- ``stored`` and ``distinct_ids`` (both must equal the trials).

Usage: python scripts/bench_load.py [--trials 10000] [--workers 2] [--store /tmp/load.sqlite]
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import sys
import tempfile
import threading
import time

import numpy as np


def _rss_kb(pid: int) -> int:
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:
        pass
    return 0


def _children(pid: int) -> list[int]:
    out = []
    for task in pathlib.Path(f"/proc/{pid}/task").glob("*"):
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def tree_rss_mb(pid: int) -> float:
    """Summed RSS of a process and all its descendants, MB."""
    todo, total = [pid], 0
    while todo:
        p = todo.pop()
        total += _rss_kb(p)
        todo += _children(p)
    return total / 1024.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=10_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--store", type=pathlib.Path, help="the store file (default: a fresh temporary one)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    from arplace_drake import exploration
    from arplace_drake.table import training_tasks
    from arplace_drake.trials import TrialStore, run_trials, specs_around

    tasks = training_tasks()
    rng = np.random.default_rng(args.seed)
    per = -(-args.trials // len(tasks))
    specs = []
    for k, cup in enumerate(tasks):
        rel = exploration.uniform(per, exploration.ExplorationConfig(), rng)
        specs += specs_around(cup, rel, [args.seed * 10_000_019 + k * 1_000_003 + i for i in range(per)])
    specs = specs[: args.trials]
    path = args.store or pathlib.Path(tempfile.mkdtemp()) / "load.sqlite"

    samples, stop = [], threading.Event()

    def sample():
        import sqlite3

        while not stop.is_set():
            try:
                with sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5) as db:
                    n = db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
            except sqlite3.Error:
                n = 0
            samples.append((n, tree_rss_mb(os.getpid())))
            stop.wait(0.5)

    t0 = time.perf_counter()
    with TrialStore(path) as store:
        watcher = threading.Thread(target=sample, daemon=True)
        watcher.start()
        run_trials(specs, store=store, tag="load", workers=args.workers, quiet=False, stage="load trials")
        seconds = time.perf_counter() - t0
        stop.set()
        watcher.join()
        n_all = len(specs)

        def rss_at(share):
            cands = [r for n, r in samples if n >= share * n_all]
            return round(cands[0], 1) if cands else None

        def timed(fn, repeat=3):
            best = float("inf")
            for _ in range(repeat):
                t = time.perf_counter()
                fn()
                best = min(best, time.perf_counter() - t)
            return round(1000 * best, 2)

        ids = [s.trial_id for s in specs]
        query_ms = {
            "done_all_ids": timed(lambda: store.done(ids)),
            "samples_tag": timed(lambda: store.samples("load")),
            "samples_each_cup": timed(lambda: [store.samples("load", cup) for cup in tasks]),
            "outcomes": timed(lambda: store.outcomes("load")),
            "count": timed(lambda: store.count()),
            "get_100": timed(lambda: [store.get(i) for i in ids[:: max(1, n_all // 100)][:100]]),
        }
        stored, distinct = store.count(), len(store.done(ids))
    at = {"10%": rss_at(0.1), "50%": rss_at(0.5), "90%": rss_at(0.9)}
    print(
        json.dumps(
            {
                "trials": n_all,
                "workers": args.workers,
                "seconds": round(seconds, 1),
                "trials_per_s": round(n_all / seconds, 1),
                "peak_rss_mb": round(max(r for _, r in samples), 1),
                "rss_mb_at": at,
                "rss_growth": round(at["90%"] / at["10%"], 3) if at["10%"] and at["90%"] else None,
                "query_ms": query_ms,
                "stored": stored,
                "distinct_ids": distinct,
                "store": str(path),
                "store_mb": round(path.stat().st_size / 2**20, 1),
            },
            sort_keys=True,
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
