"""``piezoid history`` on a database of 1000 runs of one stage (issue 28).

Goal: the table printed in <= 1 s (plots apart). The CPU time of the command is
printed too: on a shared, loaded machine the wall time is several times its CPU time.
Fills an SQLite database with 1000 pipeline-sized runs (about 80 figures and 13
artifacts of 2-20 kB each, as a real ``piezoid pipeline`` records), then times the
whole command in a fresh process, and the query plus the drift analysis alone in this
one. Baseline in the same run: ``piezoid --version`` (interpreter start-up).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

N_RUNS = 1000
N_FIGURES = 80


def fill(db: str) -> None:
    from piezoid.db.engine import open_db
    from piezoid.db.figures import Figure
    from piezoid.db.record import RunRecord, StoredFile, record_run

    engine = open_db(db)
    t0 = dt.datetime(2024, 1, 1)
    for i in range(N_RUNS):
        figs = [
            Figure(
                "plant.resonance_1_hz",
                207.0 - 0.01 * i,
                "Hz",
                205.0 - 0.01 * i,
                209.0 - 0.01 * i,
                0.9,
            ),
            Figure("plant.dc_gain", 0.54, "um/V"),
            Figure("hysteresis.width_pct", 14.0 + 0.002 * i, "%"),
            Figure("pavpf.gain_margin_db", 11.8 - 0.001 * i, "dB"),
            Figure("validation.rmse_um", 0.2, "um"),
        ]
        figs += [Figure(f"extra.f{k}", float(k + i), "") for k in range(N_FIGURES - len(figs))]
        arts = [
            StoredFile(f"a{k}.json", "file", "controller", "0" * 64, 0, bytes(2000 + 1500 * k))
            for k in range(13)
        ]
        sha = hashlib.sha256(str(i).encode()).hexdigest()
        rec = RunRecord(
            "bench-stage",
            "pipeline",
            t0 + dt.timedelta(days=i),
            "header",
            [StoredFile("log.csv", "input", "file", sha, 1)],
            arts,
            figs,
            status="pass",
        )
        record_run(engine, rec)
    engine.dispose()


def main() -> None:
    exe = shutil.which("piezoid")
    cli = [exe] if exe else [sys.executable, "-m", "piezoid"]
    with tempfile.TemporaryDirectory() as d:
        db = str(Path(d) / "bench.db")
        t0 = time.perf_counter()
        fill(db)
        fill_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        subprocess.run([*cli, "--version"], check=True, capture_output=True)
        base = time.perf_counter() - t0
        walls, cpus = [], []
        for _ in range(3):
            c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            r = subprocess.run(
                [*cli, "history", "--db", db, "--stage", "bench-stage"],
                check=True,
                capture_output=True,
                text=True,
            )
            walls.append(time.perf_counter() - t0)
            c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime)
        from piezoid.db.drift import changes
        from piezoid.db.engine import open_db
        from piezoid.db.queries import stage_history

        engine = open_db(db)
        t0 = time.perf_counter()
        hist = stage_history(engine, "bench-stage")
        changes(hist)
        query = time.perf_counter() - t0
        engine.dispose()
        size_mb = Path(db).stat().st_size / 1e6
    lines = r.stdout.splitlines()
    print(
        f"bench_history: piezoid history on {N_RUNS} runs x {N_FIGURES} figures "
        f"(database {size_mb:.0f} MB, filled in {fill_s:.1f} s)"
    )
    print(f"  printed {len(lines)} lines; last: {lines[-1].strip()}")
    print(
        f"  whole command, best of 3: {min(walls):.3f} s wall (goal <= 1 s), "
        f"{min(cpus):.3f} s CPU (about the wall time on an idle machine)"
    )
    print(f"  query + drift in-process: {query:.3f} s")
    print(f"  piezoid --version start-up: {base:.3f} s; ratio {min(walls) / base:.1f}x")


if __name__ == "__main__":
    main()
