"""Bad input to the closed-loop commands: one line of error, exit status 2, memory never touched.
No simulator: every check runs before the kitchen is built."""
from __future__ import annotations

import sqlite3


from scripts.cli import main


def _err(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith("hideseek: error:"), err
    return err


def test_unknown_object_and_policy(capsys):
    assert "unknown object 'unicorn'" in _err(capsys, ["find", "unicorn"])
    assert "unknown search policy 'magic'" in _err(capsys, ["find", "keys", "--policy", "magic"])
    assert "unknown search policy" in _err(capsys, ["eval", "closed-loop", "--policies", "bayes,magic",
                                                    "--json", "x.json"])


def test_corrupt_and_foreign_memory_are_refused_and_left_alone(capsys, tmp_path):
    from memory.store import ObservationStore
    from policies.evaluation.closed_loop import open_memory

    bad = tmp_path / "bad.sqlite"
    bad.write_bytes(b"not a database at all" * 10)
    assert "not a hideseek memory" in _err(capsys, ["find", "keys", "--memory", str(bad)])
    assert bad.read_bytes() == b"not a database at all" * 10
    plain = tmp_path / "plain.sqlite"
    con = sqlite3.connect(plain)
    con.execute("CREATE TABLE t(x)")
    con.close()
    assert "not a hideseek memory" in _err(capsys, ["find", "keys", "--memory", str(plain)])
    mem = tmp_path / "m.sqlite"
    with open_memory(mem, layout_seed=0) as store:
        store.add_observation("keys", [1.0, 0.5, 0.5], receptacle_id="drawer_1")
    assert "built in kitchen layout 0, not layout 3" in _err(capsys, ["find", "keys", "--memory", str(mem),
                                                                      "--layout-seed", "3"])
    with ObservationStore(mem, create=False) as store:
        assert store.count() == 1  # nothing lost
    assert "no memory file" in _err(capsys, ["find", "keys", "--memory", str(tmp_path / "missing.sqlite")])


def test_bad_habit_reference_and_flags(capsys, tmp_path):
    h = tmp_path / "h.json"
    h.write_text("{bad")
    assert "not valid JSON" in _err(capsys, ["find", "keys", "--habit", str(h)])
    assert "names no receptacle" in _err(capsys, ["find", "keys in the garage"])
    assert "--days must be at least 1" in _err(capsys, ["explore", "--memory", str(tmp_path / "m.sqlite"),
                                                        "--days", "0"])
    assert "KEY=VALUE" in _err(capsys, ["find", "keys", "--place", "keys"])


def test_empty_memory_gives_the_prior():
    from memory.boxes import Box
    from policies.robot.agent import belief_from_memory

    boxes = [Box(f"drawer_{i}", [i, 0, 0.5], [0.2, 0.2, 0.1]) for i in range(4)]
    b, n = belief_from_memory(None, "keys", boxes)
    assert n.sightings == 0 and n.receptacles == () and max(b.p) - min(b.p) < 1e-12
