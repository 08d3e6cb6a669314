"""The observation store: round trip, queries, append-only, refusal of foreign files, kill safety."""
import sqlite3
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from memory.store import ObservationStore

ROOT = Path(__file__).resolve().parents[1]


def test_round_trip_and_queries(tmp_path):
    path = tmp_path / "m.sqlite"
    with ObservationStore(path) as s:
        s.add_observation("apple", (1, 2, 3), receptacle_id="drawer_0", score=0.9, time=10, episode=1, view_id=4)
        s.add_observation("apple", (1.1, 2, 3), time=20, episode=2)
        s.add_observation("keys", (0, 0, 1), receptacle_id="countertop_0", time=15, episode=1)
        s.add_miss("drawer_1", time=21, episode=2, label="apple")
        s.add_miss("drawer_2", time=22, episode=3)
    with ObservationStore(path, create=False) as s:
        assert s.count() == 3
        assert s.labels() == ["apple", "keys"]
        apples = s.observations("apple")
        assert [o.time for o in apples] == [10, 20]
        assert apples[0].receptacle_id == "drawer_0" and apples[0].episode == "1" and apples[0].view_id == "4"
        assert apples[1].receptacle_id is None
        assert [o.time for o in s.observations("apple", since=15)] == [20]
        assert [o.time for o in s.observations(until=15)] == [10, 15]
        xyz, t, rec = s.positions("apple", until=10)
        assert xyz.shape == (1, 3) and list(rec) == ["drawer_0"]
        assert [m.receptacle_id for m in s.misses(episode=2)] == ["drawer_1"]
        assert [m.receptacle_id for m in s.misses(label="apple")] == ["drawer_1", "drawer_2"]
        assert s._con.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_append_only_and_bad_rows(tmp_path):
    with ObservationStore(tmp_path / "m.sqlite") as s:
        s.add_observation("apple", (1, 2, 3), time=1)
        with pytest.raises(sqlite3.DatabaseError, match="append-only"):
            s._con.execute("DELETE FROM observations")
        with pytest.raises(sqlite3.DatabaseError, match="append-only"):
            s._con.execute("UPDATE observations SET x = 0")
        with pytest.raises(ValueError, match="finite"):
            s.add_observation("apple", (float("nan"), 0, 0), time=2)
        assert s.count() == 1


def test_refuses_foreign_and_old_files(tmp_path):
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not a database at all" * 10)
    with pytest.raises(ValueError, match="not a hideseek memory"):
        ObservationStore(junk)
    other = tmp_path / "other.sqlite"
    con = sqlite3.connect(other)
    con.execute("CREATE TABLE t(x)")
    con.commit()
    con.close()
    with pytest.raises(ValueError, match="not a hideseek memory"):
        ObservationStore(other)
    old = tmp_path / "old.sqlite"
    ObservationStore(old).close()
    con = sqlite3.connect(old)
    con.execute("PRAGMA user_version=0")
    con.commit()
    con.close()
    with pytest.raises(ValueError, match="schema version 0"):
        ObservationStore(old)
    with pytest.raises(FileNotFoundError):
        ObservationStore(tmp_path / "missing.sqlite", create=False)


def test_kill_mid_write_loses_nothing_committed(tmp_path):
    path = tmp_path / "m.sqlite"
    child = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {str(ROOT)!r})
        from memory.store import ObservationStore
        s = ObservationStore({str(path)!r})
        i = 0
        while True:
            s.add_observation("apple", (i, 0, 0), time=i)
            i += 1
            print(i, flush=True)
    """)
    proc = subprocess.Popen([sys.executable, "-c", child], stdout=subprocess.PIPE, text=True)
    committed = 0
    try:
        for line in proc.stdout:
            committed = int(line)
            if committed >= 40:
                break
    finally:
        proc.kill()
        proc.wait()
    with ObservationStore(path) as s:
        assert s._con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
        assert s.count() >= committed >= 40
        xs = [o.xyz[0] for o in s.observations("apple")]
        assert xs == list(range(len(xs)))  # no gaps, no torn rows
