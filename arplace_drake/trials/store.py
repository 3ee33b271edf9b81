"""The trial store: an append-only SQLite database in WAL mode, one row per trial.

Rows are keyed by the trial id (a hash of the spec), so a trial is never stored twice and
a collection that is run again skips what is done. A trial stored as ``timeout`` (no result
within the executor's limit, e.g. on a loaded machine) is not done: a later run tries it
again and replaces the row, and the learning's queries leave it out. Each trial is committed on its own, so
a collection killed at any moment loses no finished trial. Opening a file that is not a
trial store, or one written by an incompatible version, is refused and the file is left
as it is.

Schema (version 1): ``meta(key, value)`` with ``format = arplace-trial-store`` and
``version = 1``; ``trials(trial_id PRIMARY KEY, tag, spec JSON, outcome, success,
cup_mean_x, cup_mean_y, cup_true_x, cup_true_y, base_x, base_y, base_theta, result JSON,
code_version, created)``.
"""

from __future__ import annotations

import functools
import json
import os
import pathlib
import secrets
import socket
import sqlite3
import time
from importlib.metadata import PackageNotFoundError, version

import numpy as np

from arplace_drake.errors import ArplaceError
from arplace_drake.files import sqlite_uri
from arplace_drake.trials.spec import TrialResult, TrialSpec, id_of_json

FORMAT = "arplace-trial-store"
VERSION = 1
TIMEOUT = "timeout"  # Outcome.TIMEOUT: retryable, not a sample
_COLUMNS = (
    "trial_id",
    "tag",
    "spec",
    "outcome",
    "success",
    "cup_mean_x",
    "cup_mean_y",
    "cup_true_x",
    "cup_true_y",
    "base_x",
    "base_y",
    "base_theta",
    "result",
    "code_version",
    "created",
)


def _cannot_write(e: sqlite3.OperationalError) -> bool:
    text = str(e).lower()
    return "readonly" in text or "read-only" in text or "unable to open" in text


@functools.cache
def code_version() -> str:
    """The installed package's version, recorded with every trial (looked up once: it takes milliseconds)."""
    try:
        return version("arplace-drake")
    except PackageNotFoundError:
        return "unknown"


def lease_owner() -> str:
    """This process as a lease owner: host, process id and a random part (a reused pid is another owner)."""
    return f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(4)}"


def _owner_alive(owner: str) -> bool:
    """Is the lease owner alive? Processes of this machine are checked; others are trusted until expiry."""
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    if host != socket.gethostname() or not pid.isdigit():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class TrialStoreError(ArplaceError, RuntimeError):
    """A store file that cannot be used; nothing in it was changed."""


class TrialStore:
    """Append-only store of trials.

    Args:
        path: the SQLite file; created when missing.
        readonly: open without creating or writing.
    """

    def __init__(self, path: str | os.PathLike, *, readonly: bool = False):
        self.path = pathlib.Path(path)
        if self.path.is_dir():
            raise TrialStoreError(
                f"{self.path} is a folder; give the store's file name (e.g. {self.path / 'trials.sqlite'})"
            )
        exists = self.path.exists() and self.path.stat().st_size > 0
        if readonly and not exists:
            raise TrialStoreError(f"no trial store at {self.path}")
        if not exists:
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as e:
                raise TrialStoreError(
                    f"cannot create the folder of the trial store {self.path}: {e.strerror}"
                ) from None
        uri = sqlite_uri(self.path, "ro" if readonly else "rwc")
        self._db = None
        try:
            self._db = sqlite3.connect(uri, uri=True, timeout=30.0, isolation_level=None)
            if exists:
                self._check()
            else:
                self._create()
            if not readonly:
                self._db.execute("PRAGMA journal_mode=WAL")
                self._db.execute("PRAGMA synchronous=NORMAL")
        except (sqlite3.DatabaseError, TrialStoreError) as e:
            if self._db is not None:
                self._db.close()  # no lock or handle left behind on a refused file
            if isinstance(e, TrialStoreError):
                raise
            if isinstance(e, sqlite3.OperationalError) and _cannot_write(e):
                raise TrialStoreError(
                    f"cannot write the trial store {self.path} ({e}): is its disk or folder read-only?"
                ) from None
            raise TrialStoreError(f"{self.path} is not a trial store ({e})") from None

    def _check(self) -> None:
        try:
            meta = dict(self._db.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError as e:
            raise TrialStoreError(f"{self.path} is not a trial store ({e})") from None
        if meta.get("format") != FORMAT:
            raise TrialStoreError(f"{self.path} is not a trial store (format {meta.get('format')!r})")
        if meta.get("version") != str(VERSION):
            raise TrialStoreError(
                f"{self.path} is a trial store of version {meta.get('version')}; this code reads version {VERSION}"
            )
        problems = [r[0] for r in self._db.execute("PRAGMA quick_check(3)").fetchall()]
        if problems != ["ok"]:
            raise TrialStoreError(
                f"{self.path} is a damaged trial store ({'; '.join(problems)}); the file is left as it is"
            )

    def _create(self) -> None:
        with self._db:
            self._db.execute("BEGIN")
            self._db.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
            self._db.executemany("INSERT INTO meta VALUES (?, ?)", [("format", FORMAT), ("version", str(VERSION))])
            self._db.execute(
                "CREATE TABLE trials (trial_id TEXT PRIMARY KEY, tag TEXT NOT NULL, spec TEXT NOT NULL, "
                "outcome TEXT NOT NULL, success INTEGER NOT NULL, cup_mean_x REAL, cup_mean_y REAL, "
                "cup_true_x REAL, cup_true_y REAL, base_x REAL, base_y REAL, base_theta REAL, "
                "result TEXT NOT NULL, code_version TEXT NOT NULL, created REAL NOT NULL)"
            )
            self._db.execute("CREATE INDEX trials_task ON trials (tag, cup_mean_x, cup_mean_y)")
            self._db.execute("COMMIT")

    def close(self) -> None:
        """Closes the database."""
        self._db.close()

    def __enter__(self) -> "TrialStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def add(self, spec: TrialSpec, result: TrialResult, tag: str = "") -> bool:
        """Stores a trial; returns False when it was stored already (nothing changes).

        A row stored as ``timeout`` is replaced by a result that has one.

        Raises:
            TrialStoreError: the disk is full or the store cannot be written (every trial
                stored before is kept).
        """
        text = spec.to_json()
        trial_id = id_of_json(text)  # spec.trial_id, from the JSON made once
        if result.trial_id != trial_id:
            raise ValueError("the result is not of this spec")
        try:
            cur = self._db.execute(
                f"INSERT INTO trials VALUES ({', '.join('?' * 15)}) ON CONFLICT(trial_id) DO UPDATE SET "
                + ", ".join(f"{c} = excluded.{c}" for c in _COLUMNS[1:])
                + f" WHERE trials.outcome = '{TIMEOUT}'",
                (
                    trial_id,
                    tag,
                    text,
                    result.outcome.value,
                    int(result.success),
                    spec.cup_mean[0],
                    spec.cup_mean[1],
                    result.cup_true[0],
                    result.cup_true[1],
                    result.base_pose[0],
                    result.base_pose[1],
                    result.base_pose[2],
                    json.dumps(result.to_dict()),
                    code_version(),
                    time.time(),
                ),
            )
        except sqlite3.OperationalError as e:
            hint = "is its disk or folder read-only?" if _cannot_write(e) else "run again when there is room"
            raise TrialStoreError(
                f"cannot write trial {trial_id} to {self.path} ({e}); the trials stored before are kept; {hint}"
            ) from None
        return cur.rowcount == 1

    def add_many(self, items, tag: str = "") -> None:
        """Stores (spec, result) pairs as :meth:`add` does, in one transaction.

        For copies of trials kept elsewhere (the trial cache's): a run killed during the copy loses
        no work, and one commit instead of one per trial copies 4,000 trials in 1.38 s instead of 1.86.
        """
        try:
            self._db.execute("BEGIN IMMEDIATE")
        except sqlite3.OperationalError as e:
            raise TrialStoreError(f"cannot write to {self.path} ({e}); the trials stored before are kept") from None
        try:
            for spec, result in items:
                self.add(spec, result, tag)
        except BaseException:
            self._db.execute("ROLLBACK")
            raise
        self._db.execute("COMMIT")

    def claim(self, trial_id: str, owner: str, seconds: float, *, timeouts: bool = False) -> str:
        """Claims a trial for one collector, so that two collectors on one store do the work once.

        A lease (table ``leases``: trial id, owner, expiry) says who runs a trial; it ends when the
        trial is stored, when it expires, or when its owner is a process of this machine that is no
        longer alive (a killed collector's leases do not hold up the next run).

        Args:
            trial_id: the trial.
            owner: this collector (:func:`lease_owner`).
            seconds: how long the lease holds without a result.
            timeouts: a trial stored as ``timeout`` counts as done.

        Returns:
            "run" (the lease is this owner's), "done" (the trial is stored: read it) or "wait"
            (another live collector holds it).
        """
        now = time.time()
        try:
            self._db.execute("BEGIN IMMEDIATE")
            try:
                self._db.execute(
                    "CREATE TABLE IF NOT EXISTS leases (trial_id TEXT PRIMARY KEY, owner TEXT NOT NULL, "
                    "expires REAL NOT NULL)"
                )
                if self.done([trial_id], timeouts=timeouts):
                    return "done"
                row = self._db.execute("SELECT owner, expires FROM leases WHERE trial_id = ?", (trial_id,)).fetchone()
                if row and row[0] != owner and row[1] > now and _owner_alive(row[0]):
                    return "wait"
                self._db.execute("INSERT OR REPLACE INTO leases VALUES (?, ?, ?)", (trial_id, owner, now + seconds))
                return "run"
            finally:
                self._db.execute("COMMIT")
        except sqlite3.OperationalError as e:
            raise TrialStoreError(f"cannot claim trial {trial_id} in {self.path} ({e})") from None

    def release(self, owner: str) -> None:
        """Ends every lease of an owner (its collection is over, finished or not)."""
        try:
            self._db.execute("DELETE FROM leases WHERE owner = ?", (owner,))
        except sqlite3.OperationalError:
            pass  # no leases table (nothing was claimed), or a read-only store

    def done(self, trial_ids, *, timeouts: bool = False) -> set:
        """The ids among trial_ids that are stored (those stored as ``timeout`` only when asked)."""
        ids = list(trial_ids)
        out = set()
        skip = "" if timeouts else f" AND outcome != '{TIMEOUT}'"
        for i in range(0, len(ids), 500):
            part = ids[i : i + 500]
            q = f"SELECT trial_id FROM trials WHERE trial_id IN ({','.join('?' * len(part))}){skip}"
            out.update(r[0] for r in self._db.execute(q, part))
        return out

    def get(self, trial_id: str) -> TrialResult | None:
        """The stored result of a trial, or None."""
        row = self._db.execute("SELECT result FROM trials WHERE trial_id = ?", (trial_id,)).fetchone()
        return TrialResult.from_dict(json.loads(row[0])) if row else None

    def count(self, tag: str | None = None) -> int:
        """Stored trials (with the tag, when given)."""
        if tag is None:
            return self._db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
        return self._db.execute("SELECT COUNT(*) FROM trials WHERE tag = ?", (tag,)).fetchone()[0]

    def samples(self, tag: str | None = None, cup_mean=None):
        """Base positions and outcomes, as the learning needs them.

        Returns:
            (base_xy (N, 2), success (N,), cup_mean (N, 2)) for the trials with the tag (all
            when None) and, when given, the believed cup position (x, y) in S.
        """
        q = f"SELECT base_x, base_y, success, cup_mean_x, cup_mean_y FROM trials WHERE outcome != '{TIMEOUT}'"
        args: list = []
        if tag is not None:
            q += " AND tag = ?"
            args.append(tag)
        if cup_mean is not None:
            q += " AND cup_mean_x = ? AND cup_mean_y = ?"
            args += [float(cup_mean[0]), float(cup_mean[1])]
        rows = np.array(self._db.execute(q + " ORDER BY rowid", args).fetchall(), float).reshape(-1, 5)
        return rows[:, :2], rows[:, 2] > 0.5, rows[:, 3:5]

    def outcomes(self, tag: str | None = None) -> dict:
        """Counts of each outcome."""
        q = "SELECT outcome, COUNT(*) FROM trials" + (" WHERE tag = ?" if tag is not None else "") + " GROUP BY outcome"
        return dict(self._db.execute(q, (tag,) if tag is not None else ()).fetchall())
