#!/usr/bin/env python3
"""Compares two trial stores: the same trial ids, and for each the same outcome and result.

Used to check that a change which should not change behaviour (a restructuring, a new
robot beside the B21) leaves every stored trial as it was: run ``arplace demo`` into two
folders, before and after, then

    python scripts/compare_stores.py before/trials.sqlite after/trials.sqlite

Prints one JSON object: the row counts, ``same_ids``, ``same_outcomes`` (outcome and the
whole result but its wall-clock timings and its ``detail`` sentence, trial by trial),
``identical`` (both), ``changed_details`` (trials whose sentence alone was reworded: the
kinematic judge's success sentence was in round 3), and up to ten differences. Exits 1 when
the stores differ.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sqlite3
import sys


def _rows(path: str) -> dict:
    db = sqlite3.connect(pathlib.Path(path).resolve().as_uri() + "?mode=ro", uri=True)
    try:
        out = {}
        for trial_id, tag, outcome, result in db.execute("SELECT trial_id, tag, outcome, result FROM trials"):
            r = json.loads(result)
            r.pop("timings", None)
            detail = r.pop("detail", "")
            out[trial_id] = (tag, outcome, r, detail)
        return out
    finally:
        db.close()


def compare(a_path: str, b_path: str) -> dict:
    """The comparison of two stores as a JSON-able dict."""
    a, b = _rows(a_path), _rows(b_path)
    only_a, only_b = sorted(set(a) - set(b)), sorted(set(b) - set(a))
    common = sorted(set(a) & set(b))
    changed = [t for t in common if a[t][:3] != b[t][:3]]
    details = sum(a[t][3] != b[t][3] for t in common if a[t][:3] == b[t][:3])
    diffs = [{"trial_id": t, "before": a[t][:2], "after": b[t][:2]} for t in changed[:10]]
    return {
        "before": a_path,
        "after": b_path,
        "trials_before": len(a),
        "trials_after": len(b),
        "only_before": len(only_a),
        "only_after": len(only_b),
        "changed": len(changed),
        "changed_details": details,
        "same_ids": not only_a and not only_b,
        "same_outcomes": not changed,
        "identical": not only_a and not only_b and not changed,
        "differences": diffs,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("before")
    ap.add_argument("after")
    args = ap.parse_args()
    result = compare(args.before, args.after)
    json.dump(result, sys.stdout, sort_keys=True)
    print()
    return 0 if result["identical"] else 1


if __name__ == "__main__":
    sys.exit(main())
