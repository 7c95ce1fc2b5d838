"""What ``--db`` adds to a pipeline run (issue 28). Goal: at most 5 %.

``piezoid pipeline datasets/fleet/unit-01 --controllers pavpf,pid`` with and without
``--db``, alternated twice, best of each. Because wall times on a shared machine move by
more than 5 % from run to run, the CPU time of the runs is compared too, and the
recording itself is timed in this process on the same outputs (open the database,
describe the run, write it in one transaction), against the pipeline's own total. Each
``--db`` run records into a new database, so it pays the one-time schema creation.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
UNIT = REPO / "datasets/fleet/unit-01"
OPTS = ["--controllers", "pavpf,pid"]


def main() -> None:
    exe = shutil.which("piezoid")
    cli = [exe] if exe else [sys.executable, "-m", "piezoid"]
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    plain, with_db, cpu = [], [], {"plain": [], "db": []}
    with tempfile.TemporaryDirectory() as d:
        for i in range(2):
            for label, extra, acc in (("plain", [], plain), ("db", ["--db"], with_db)):
                out = f"{d}/{label}{i}"
                c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run(
                    [*cli, "pipeline", str(UNIT), "-o", out, *OPTS, *extra],
                    check=True,
                    capture_output=True,
                    env=env,
                )
                acc.append(time.perf_counter() - t0)
                c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu[label].append(c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime)
        from piezoid.batch import dataset_files
        from piezoid.db.engine import open_db
        from piezoid.db.record import describe_run, record_run

        outs = {p.stem: p for p in Path(d, "plain0").iterdir()}
        t0 = time.perf_counter()
        engine = open_db(f"{d}/direct.db")
        t_open = time.perf_counter() - t0
        engine.dispose()
        t0 = time.perf_counter()
        engine = open_db(f"{d}/direct.db")
        rec = describe_run("pipeline", dataset_files(UNIT), outs, dataset=str(UNIT))
        record_run(engine, rec)
        engine.dispose()
        t_rec = time.perf_counter() - t0
    best_plain, best_db = min(plain), min(with_db)
    print(f"bench_db_overhead: piezoid pipeline {UNIT.relative_to(REPO)} {' '.join(OPTS)}")
    print(f"  without --db: {best_plain:6.2f} s (runs {', '.join(f'{x:.2f}' for x in plain)})")
    print(f"  with --db:    {best_db:6.2f} s (runs {', '.join(f'{x:.2f}' for x in with_db)})")
    print(f"  wall ratio: {best_db / best_plain:.3f} (goal <= 1.05)")
    c_plain, c_db = min(cpu["plain"]), min(cpu["db"])
    print(f"  CPU: {c_plain:.2f} s without, {c_db:.2f} s with --db; ratio {c_db / c_plain:.3f}")
    print(
        f"  recording alone (open + describe + one transaction): {t_rec:.3f} s "
        f"= {100 * t_rec / best_plain:.1f} % of the run; creating the database: {t_open:.3f} s"
    )


if __name__ == "__main__":
    main()
