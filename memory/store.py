"""The observation store: one SQLite file per memory, append-only, written in WAL mode.

Two kinds of rows: sightings (object label, world xyz, receptacle id or null, score, time, episode,
view) and misses ("searched this receptacle, object not found"). Every `add_*` call is its own
committed transaction, so a process killed mid-write loses nothing that was already committed.
Rows are never updated or deleted (triggers refuse it): memory forgets by weighting, not erasing.

The clock: `time` is simulated days, a float. Day d of habits (`explore`) writes time d; a search
on day d writes d + its simulated seconds / 86400 (`clock`), so events of one day keep their order
and a half-life (`memory.recall`) is a number of days. A new day starts, unless told otherwise, on
the first whole day after everything recorded (`next_day`): training days 0..D-1, searches on day D.
"""
from __future__ import annotations

import math
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

SCHEMA_VERSION = 1
APPLICATION_ID = 0x48534B31  # "HSK1": marks a file as a hideseek memory
SECONDS_PER_DAY = 86400.0

_SCHEMA = """
CREATE TABLE observations (
    id INTEGER PRIMARY KEY,
    label TEXT NOT NULL,
    x REAL NOT NULL, y REAL NOT NULL, z REAL NOT NULL,
    receptacle_id TEXT,
    score REAL NOT NULL,
    time REAL NOT NULL,
    episode TEXT NOT NULL,
    view_id TEXT
);
CREATE INDEX observations_label_time ON observations(label, time);
CREATE TABLE misses (
    id INTEGER PRIMARY KEY,
    label TEXT,
    receptacle_id TEXT NOT NULL,
    time REAL NOT NULL,
    episode TEXT NOT NULL
);
CREATE INDEX misses_episode ON misses(episode, time);
CREATE TRIGGER observations_no_update BEFORE UPDATE ON observations
    BEGIN SELECT RAISE(ABORT, 'hideseek memory is append-only'); END;
CREATE TRIGGER observations_no_delete BEFORE DELETE ON observations
    BEGIN SELECT RAISE(ABORT, 'hideseek memory is append-only'); END;
CREATE TRIGGER misses_no_update BEFORE UPDATE ON misses
    BEGIN SELECT RAISE(ABORT, 'hideseek memory is append-only'); END;
CREATE TRIGGER misses_no_delete BEFORE DELETE ON misses
    BEGIN SELECT RAISE(ABORT, 'hideseek memory is append-only'); END;
"""


@dataclass(frozen=True)
class Observation:
    """One sighting of an object at a world position."""

    label: str
    xyz: tuple[float, float, float]
    receptacle_id: str | None
    score: float
    time: float
    episode: str
    view_id: str | None = None


@dataclass(frozen=True)
class Miss:
    """A receptacle searched without finding the object (`label` may be None: found nothing)."""

    receptacle_id: str
    time: float
    episode: str
    label: str | None = None


def clock(day: float, seconds: float = 0.0) -> float:
    """The store's time of an event `seconds` of simulated time into `day` (days, a float)."""
    return float(day) + float(seconds) / SECONDS_PER_DAY


def _where(clauses: list[tuple[str, object]]) -> tuple[str, list[object]]:
    used = [(c, v) for c, v in clauses if v is not None]
    if not used:
        return "", []
    return " WHERE " + " AND ".join(c for c, _ in used), [v for _, v in used]


class ObservationStore:
    """An append-only SQLite memory. Use as a context manager or call `close()`."""

    def __init__(self, path: str | Path, *, create: bool = True) -> None:
        self.path = Path(path)
        exists = self.path.exists() and self.path.stat().st_size > 0
        if not exists and not create:
            raise FileNotFoundError(f"no memory file at {self.path}")
        if not exists:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self._con = sqlite3.connect(str(self.path), isolation_level=None, timeout=10.0)
        try:
            if exists:
                self._check_header()
            self._con.execute("PRAGMA journal_mode=WAL")
            # FULL: a commit survives a power cut too, not only a killed process; sightings are rare.
            self._con.execute("PRAGMA synchronous=FULL")
            if not exists:
                self._create()
        except BaseException:
            self._con.close()
            raise

    # -- set-up --------------------------------------------------------------------------------
    def _check_header(self) -> None:
        try:
            app = self._con.execute("PRAGMA application_id").fetchone()[0]
            ver = self._con.execute("PRAGMA user_version").fetchone()[0]
        except sqlite3.DatabaseError as exc:
            raise ValueError(f"{self.path} is not a hideseek memory file ({exc})") from None
        if app != APPLICATION_ID:
            raise ValueError(f"{self.path} is not a hideseek memory file (SQLite application_id {app:#x})")
        if ver != SCHEMA_VERSION:
            raise ValueError(
                f"{self.path} has memory schema version {ver}; this hideseek reads version "
                f"{SCHEMA_VERSION} only (start a new memory file or use the matching hideseek)"
            )

    def _create(self) -> None:
        # One transaction: a half-created file (killed here) has user_version 0 and is refused.
        try:
            self._con.executescript(
                "BEGIN IMMEDIATE;" + _SCHEMA
                + f"PRAGMA application_id={APPLICATION_ID}; PRAGMA user_version={SCHEMA_VERSION}; COMMIT;")
        except BaseException:
            if self._con.in_transaction:
                self._con.execute("ROLLBACK")
            raise

    def close(self) -> None:
        self._con.close()

    def __enter__(self) -> "ObservationStore":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- writing -------------------------------------------------------------------------------
    def add_observation(
        self,
        label: str,
        xyz: Sequence[float],
        *,
        receptacle_id: str | None = None,
        score: float = 1.0,
        time: float = 0.0,
        episode: str | int = "0",
        view_id: str | int | None = None,
    ) -> int:
        """Append one sighting (at `time`, in days) and commit it; returns its row id."""
        return self.add_observations([Observation(label, tuple(xyz), receptacle_id, score, time,
                                                  str(episode), view_id)])[0]

    def add_observations(self, observations: Iterable[Observation]) -> list[int]:
        """Append several sightings in one transaction (all or none)."""
        rows = []
        for o in observations:
            xyz = np.asarray(o.xyz, dtype=float).reshape(-1)
            if xyz.shape != (3,) or not np.all(np.isfinite(xyz)):
                raise ValueError(f"observation of {o.label!r}: xyz must be 3 finite numbers, got {o.xyz}")
            if not o.label:
                raise ValueError("observation label must be a non-empty string")
            rows.append((o.label, *map(float, xyz), o.receptacle_id, float(o.score), float(o.time),
                         str(o.episode), None if o.view_id is None else str(o.view_id)))
        return self._insert(
            "INSERT INTO observations(label, x, y, z, receptacle_id, score, time, episode, view_id)"
            " VALUES (?,?,?,?,?,?,?,?,?)", rows)

    def add_miss(self, receptacle_id: str, *, time: float = 0.0, episode: str | int = "0",
                 label: str | None = None) -> int:
        """Append one "searched here, not found" event (at `time`, in days) and commit it."""
        if not receptacle_id:
            raise ValueError("a miss needs a receptacle id")
        return self._insert("INSERT INTO misses(label, receptacle_id, time, episode) VALUES (?,?,?,?)",
                            [(label, receptacle_id, float(time), str(episode))])[0]

    def _insert(self, sql: str, rows: list[tuple]) -> list[int]:
        con = self._con
        ids = []
        con.execute("BEGIN IMMEDIATE")
        try:
            for r in rows:
                ids.append(con.execute(sql, r).lastrowid)
            con.execute("COMMIT")
        except BaseException:
            con.execute("ROLLBACK")
            raise
        return ids

    # -- reading -------------------------------------------------------------------------------
    def observations(self, label: str | None = None, *, since: float | None = None,
                     until: float | None = None, episode: str | int | None = None) -> list[Observation]:
        """Sightings, oldest first, filtered by label, time window [since, until] and episode."""
        where, args = _where([("label = ?", label), ("time >= ?", since), ("time <= ?", until),
                              ("episode = ?", None if episode is None else str(episode))])
        rows = self._con.execute(
            "SELECT label, x, y, z, receptacle_id, score, time, episode, view_id FROM observations"
            + where + " ORDER BY time, id", args).fetchall()
        return [Observation(r[0], (r[1], r[2], r[3]), r[4], r[5], r[6], r[7], r[8]) for r in rows]

    def positions(self, label: str, *, since: float | None = None, until: float | None = None,
                  scores: bool = False) -> tuple:
        """(xyz (n, 3), times (n,), receptacle ids) of one label's sightings: what the GMM fits;
        with `scores`, their scores (n,) too (a sighting stored without one counts as 1)."""
        obs = self.observations(label, since=since, until=until)
        xyz = np.array([o.xyz for o in obs], dtype=float).reshape(-1, 3)
        out = (xyz, np.array([o.time for o in obs], dtype=float), [o.receptacle_id for o in obs])
        if scores:
            out += (np.array([1.0 if o.score is None else o.score for o in obs], dtype=float),)
        return out

    def misses(self, *, episode: str | int | None = None, label: str | None = None,
               since: float | None = None, until: float | None = None) -> list[Miss]:
        """Misses, oldest first. With `label`, misses logged for that label or for none."""
        clauses: list[tuple[str, object]] = [
            ("episode = ?", None if episode is None else str(episode)),
            ("time >= ?", since), ("time <= ?", until)]
        if label is not None:
            clauses.append(("(label = ? OR label IS NULL)", label))
        where, args = _where(clauses)
        rows = self._con.execute("SELECT receptacle_id, time, episode, label FROM misses" + where
                                 + " ORDER BY time, id", args).fetchall()
        return [Miss(*r) for r in rows]

    def labels(self) -> list[str]:
        return [r[0] for r in self._con.execute("SELECT DISTINCT label FROM observations ORDER BY label")]

    def count(self) -> int:
        return int(self._con.execute("SELECT COUNT(*) FROM observations").fetchone()[0])

    def next_day(self) -> float:
        """The first whole day after every sighting and miss recorded (0 for an empty memory): when
        a new day of habits or a new search starts by default."""
        latest = self._con.execute(
            "SELECT MAX(t) FROM (SELECT MAX(time) AS t FROM observations UNION ALL SELECT MAX(time) FROM misses)"
        ).fetchone()[0]
        return 0.0 if latest is None else float(math.floor(latest) + 1)


def check_file(path: str | Path) -> None:
    """Refuse a memory file that SQLite cannot read whole: a ValueError naming the file and the
    first problem `PRAGMA quick_check` finds (a damaged page, a torn write), before anything uses
    it. The file is opened read-only, nothing is written beside it; a missing file is a
    FileNotFoundError."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no memory file at {p}")
    # immutable: no lock, no -wal/-shm files created; with a -wal beside it, read-only through the WAL
    wal = p.with_name(p.name + "-wal").exists()
    try:
        con = sqlite3.connect(f"{p.resolve().as_uri()}?{'mode=ro' if wal else 'immutable=1'}", uri=True)
        try:
            rows = con.execute("PRAGMA quick_check").fetchall()
        finally:
            con.close()
    except sqlite3.DatabaseError as exc:
        what = "is damaged" if "malformed" in str(exc) else "is not a hideseek memory"
        raise ValueError(f"memory {p} {what} ({exc}); it was left as it is") from None
    # quick_check's rows may hold several lines each: the refusal names the first, on one line
    problems = [line.strip() for r in rows if str(r[0]) != "ok" for line in str(r[0]).splitlines() if line.strip()]
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise ValueError(f"memory {p} is damaged (quick_check: {problems[0]}{more}); it was left as it is")
