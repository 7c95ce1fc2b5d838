"""Recording runs: one transaction each, byte-exact artifacts, concurrent writers."""

from __future__ import annotations

import datetime as dt
import os
import signal
import subprocess
import sys
import time

import sqlalchemy as sa
from dbkit import db_url_fixture, make_record  # noqa: F401 (the db_url fixture)

from piezoid.db.engine import open_db
from piezoid.db.figures import Figure
from piezoid.db.queries import get_artifact, stage_history
from piezoid.db.record import header_info, record_run

T0 = dt.datetime(2026, 3, 2, 9, 0)


def _counts(url: str) -> dict[str, int]:
    engine = open_db(url)
    with engine.connect() as conn:
        out = {
            t: conn.execute(sa.text(f"SELECT COUNT(*) FROM {t}")).scalar_one()
            for t in ("runs", "inputs", "artifacts", "figures")
        }
    engine.dispose()
    return out


def test_round_trip_bytes_and_figures(db_url):
    blob = bytes(range(256)) * 40 + b"\x00\xff"  # every byte value, binary-safe
    rec = make_record(
        "s1",
        T0,
        [Figure("plant.resonance_1_hz", 205.7, "Hz", 204.0, 207.1, 0.9)],
        files={"plant.json": blob},
    )
    engine = open_db(db_url)
    run_id = record_run(engine, rec)
    hist = stage_history(engine, "s1")
    with engine.connect() as conn:
        art_id = conn.execute(sa.text("SELECT id FROM artifacts WHERE run_id = :r"), {"r": run_id})
        art = get_artifact(engine, art_id.scalar_one())
        # the figures are columns one can query with plain SQL
        hz = conn.execute(
            sa.text("SELECT value, lo, hi FROM figures WHERE name = 'plant.resonance_1_hz'")
        ).one()
    engine.dispose()
    assert art.content == blob
    assert tuple(hz) == (205.7, 204.0, 207.1)
    assert hist[0].figures["plant.resonance_1_hz"].level == 0.9
    assert hist[0].data_time == T0


# the child records one run whose figure insert blocks until the parent kills it
KILLED_CHILD = """
import datetime as dt, sys, time
sys.path.insert(0, {tests!r})
from dbkit import db_url_fixture, make_record  # noqa: F401 (the db_url fixture)
from piezoid.db import record
from piezoid.db.engine import open_db
from piezoid.db.figures import Figure

orig = record._insert_figures
def slow(conn, run_id, figures):
    orig(conn, run_id, figures)
    print("inside", flush=True)
    time.sleep(120)
record._insert_figures = slow
engine = open_db({url!r})
rec = make_record("killed", dt.datetime(2026, 5, 1), [Figure("x", 1.0)], files={{"a": b"1"}})
record.record_run(engine, rec)
"""


def test_killed_run_leaves_no_partial_record(db_url):
    engine = open_db(db_url)
    record_run(engine, make_record("kept", T0, [Figure("x", 2.0)], files={"b": b"2"}))
    engine.dispose()
    before = _counts(db_url)
    code = KILLED_CHILD.format(tests=os.path.dirname(__file__), url=db_url)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert child.stdout.readline().strip() == "inside"  # run, artifact, figures inserted
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait(30)
    child.stdout.close()
    assert _counts(db_url) == before  # nothing of the killed run
    engine = open_db(db_url)
    record_run(engine, make_record("after", T0, [Figure("x", 3.0)]))  # not left locked
    engine.dispose()


WRITER = """
import datetime as dt, sys
sys.path.insert(0, {tests!r})
from dbkit import db_url_fixture, make_record  # noqa: F401 (the db_url fixture)
from piezoid.db.engine import open_db
from piezoid.db.figures import Figure
from piezoid.db.record import record_run

engine = open_db({url!r})
for i in range({n}):
    figs = [Figure(f"f{{k}}", float(i * 100 + k)) for k in range(20)]
    rec = make_record({stage!r}, dt.datetime(2026, 1, 1) + dt.timedelta(hours=i), figs,
                      files={{"a.json": bytes(5000) + bytes([i])}})
    record_run(engine, rec)
engine.dispose()
"""


def test_two_processes_write_at_once(db_url):
    # a fresh database: both writers also race to create the schema
    n = 12
    procs = [
        subprocess.Popen(
            [
                sys.executable,
                "-c",
                WRITER.format(tests=os.path.dirname(__file__), url=db_url, n=n, stage=st),
            ],
            stderr=subprocess.PIPE,
            text=True,
        )
        for st in ("w1", "w2")
    ]
    errs = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errs
    engine = open_db(db_url)
    for st in ("w1", "w2"):
        hist = stage_history(engine, st)
        assert len(hist) == n
        assert all(len(r.figures) == 20 for r in hist)
        assert [r.figures["f3"].value for r in hist] == [i * 100 + 3.0 for i in range(n)]
    engine.dispose()
    assert _counts(db_url)["artifacts"] == 2 * n


def test_header_time_and_stage(tmp_path):
    log = tmp_path / "a.csv"
    log.write_text(
        "# piezoid simulate --stage x.json --recorded 2026-06-15T09:30:00+02:00\n"
        "# stage lab-3; 1 actuator(s)\nt_s,u_V,y_um\n0,0,0\n"
    )
    when, stage = header_info(log)
    assert when == dt.datetime(2026, 6, 15, 7, 30)  # stored in UTC
    assert stage == "lab-3"
    other = tmp_path / "b.csv"
    other.write_text("# date: 2026-01-02\nt,u,y\n")
    assert header_info(other) == (dt.datetime(2026, 1, 2), None)
    plain = tmp_path / "c.csv"
    plain.write_text("t,u,y\n0,0,0\n")
    assert header_info(plain) == (None, None)


def test_describe_run_falls_back_to_mtime(tmp_path):
    from piezoid.db.record import describe_run

    log = tmp_path / "data" / "log.csv"
    log.parent.mkdir()
    log.write_text("t,u,y\n0,0,0\n")
    stamp = time.mktime((2026, 2, 3, 4, 5, 6, 0, 0, -1))
    os.utime(log, (stamp, stamp))
    rec = describe_run("fit-plant", [log], {})
    assert rec.data_time_source == "mtime"
    assert rec.data_time == dt.datetime.fromtimestamp(stamp, dt.timezone.utc).replace(tzinfo=None)
    assert rec.stage == "log"  # no header, no dataset: the input's name
