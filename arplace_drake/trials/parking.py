"""Idle local trial workers kept between the runs of one process (a demo's stages, a session's collections).

Starting a worker costs a few CPU-seconds (a spawned interpreter, its imports, its first trial
runner), which every stage paid again. A worker is reused only for the same trial function and the
same environment (ARPLACE_ROBOTS and the like reach a worker only when it starts), and only the last
run's kind is kept; the workers are daemons, stopped when the process ends.
"""

from __future__ import annotations

import os
import pathlib

_PARKED: dict = {}  # (trial_fn, environment) -> [(connection, process)]


def parking_key(trial_fn) -> tuple:
    """What a parked worker must match to be reused: the trial function and the environment."""
    return trial_fn, tuple(sorted(os.environ.items()))


def unpark(key):
    """A parked worker (connection, process) of key that is still alive, or None."""
    parked = _PARKED.get(key, [])
    while parked:
        conn, proc = parked.pop()
        if proc.is_alive():
            return conn, proc
        conn.close()
    return None


def park(key, idle: list, most: int) -> None:
    """Keeps up to ``most`` idle workers of key; shuts down the others and those of any other key.

    A worker of another key holds a trial runner's memory for a run that will not come.
    """
    retired = [w for k in list(_PARKED) if k != key for w in _PARKED.pop(k)]
    parked = _PARKED.setdefault(key, [])
    for conn, proc in idle:
        if proc.is_alive() and len(parked) < most:
            parked.append((conn, proc))
        else:
            retired.append((conn, proc))
    for conn, proc in retired:
        try:
            conn.send(None)
        except OSError:
            pass
        proc.join(timeout=5)
        if proc.is_alive():
            proc.kill()
        conn.close()


def parked_cpu_seconds() -> float:
    """User and system CPU-seconds of the parked workers so far.

    They are live children, which ``RUSAGE_CHILDREN`` counts only once they end; 0 where /proc
    cannot be read.
    """
    tick, total = os.sysconf("SC_CLK_TCK"), 0.0
    for _, proc in (w for parked in _PARKED.values() for w in parked):
        try:
            fields = pathlib.Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
            total += (int(fields[11]) + int(fields[12])) / tick  # utime, stime (fields 14, 15)
        except (OSError, IndexError, ValueError):
            pass
    return total
