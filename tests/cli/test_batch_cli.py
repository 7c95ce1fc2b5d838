"""piezoid batch: local processes and a real Dask cluster; piezoid fleet on the result."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner
from conftest import DATASETS

pytest.importorskip("sqlalchemy")

from piezoid.cli.main import cli

UNIT = DATASETS / "fleet" / "unit-01"
OPTS = ("--controllers", "pavpf")


def piezoid(*args: object, env: dict | None = None) -> subprocess.CompletedProcess:
    """The real command in its own process (what a user or a scheduler job runs)."""
    return subprocess.run(
        [sys.executable, "-m", "piezoid", *map(str, args)],
        capture_output=True,
        text=True,
        env={**os.environ, "OPENBLAS_NUM_THREADS": "1", **(env or {})},
        timeout=900,
    )


def files(d: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(d.iterdir()) if p.is_file()}


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    """The sequential pipeline run the batch results must equal, byte for byte."""
    out = tmp_path_factory.mktemp("seq") / "unit-01"
    r = CliRunner().invoke(cli, ["pipeline", str(UNIT), "-o", str(out), *OPTS])
    assert r.exit_code == 0, r.output
    return files(out)


@pytest.fixture
def broken(tmp_path):
    d = tmp_path / "data" / "broken"
    d.mkdir(parents=True)
    (d / "ident_multirate.csv").write_text("t_s,u_V,y_um\n")
    return d


@pytest.mark.slow
def test_local_batch_equals_sequential_records_errors_and_skips(sequential, broken, tmp_path):
    out = tmp_path / "out"
    r = piezoid("batch", UNIT, broken, "-o", out, "--jobs", "2", *OPTS)
    assert r.returncode == 1, r.stderr
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith("batch: 2 datasets, 1 passed, 0 failed their criteria, 1 error")
    assert "(broken)" in last
    assert files(out / "unit-01") == sequential  # byte-identical to `piezoid pipeline`
    assert not (out / "broken").exists()
    db = out / "piezoid.db"
    runs = json.loads(
        CliRunner().invoke(cli, ["history", "--db", str(db), "--stage", "unit-01", "--json"]).stdout
    )["runs"]
    assert [(x["command"], x["status"]) for x in runs] == [("pipeline", "pass")]
    assert {a["name"] for a in runs[0]["artifacts"]} == set(sequential)
    assert runs[0]["data_time"] == "2026-12-14T08:00:00"
    # the broken dataset is recorded with its error (no header: named by its folder)
    import sqlalchemy as sa

    eng = sa.create_engine(f"sqlite:///{db}")
    with eng.connect() as conn:
        err = conn.execute(sa.text("SELECT status, error FROM runs WHERE stage = 'broken'"))
        status, message = err.one()
    eng.dispose()
    assert status == "error" and "ident_multirate.csv" in message
    # a re-run skips what is recorded (same inputs, same options) and retries the error
    r2 = piezoid("batch", UNIT, broken, "-o", out, *OPTS)
    assert r2.returncode == 1
    assert "unit-01: skipped, recorded as run" in r2.stderr
    assert "1 skipped (already recorded)" in r2.stdout
    # every dataset passed (here: recorded as passed): exit 0
    r4 = piezoid("batch", UNIT, "-o", out, *OPTS)
    assert r4.returncode == 0, r4.stderr
    assert r4.stdout.strip().splitlines()[-1].startswith("batch: 1 dataset, 1 passed")
    # other options are another result: not skipped (and the folder is not silently replaced)
    r3 = piezoid("batch", UNIT, "-o", out, "--controllers", "pid")
    assert r3.returncode == 1 and "pass --overwrite" in r3.stderr


@pytest.mark.slow
def test_batch_on_a_dask_cluster(sequential, tmp_path):
    distributed = pytest.importorskip("distributed")
    # a real cluster: scheduler here, two worker processes, reached over TCP by the batch
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        host="127.0.0.1",
    ) as cluster:
        out = tmp_path / "out"
        r = piezoid(
            "batch",
            UNIT,
            "-o",
            out,
            "--scheduler",
            cluster.scheduler_address,
            *OPTS,
            "--max-rmse",
            "1e-6",
        )
    assert r.returncode == 3, r.stderr
    assert "1 failed their criteria (unit-01)" in r.stdout
    got = files(out / "unit-01")
    report = json.loads(got.pop("report.json"))
    assert report["summary"]["pass"] is False
    assert any("1e-06 um: FAIL" in c for c in report["summary"]["criteria"])
    got.pop("report.html")

    def content(files):
        # the set's build record names the whole set, whose report (carrying the
        # criteria) differs: compare each artifact without it, and not the manifest
        out = {}
        for k, v in files.items():
            if k.startswith((".piezoid-set-", "report.")):
                continue
            doc = json.loads(v)
            doc.pop("build", None)
            out[k] = doc
        return out

    # every artifact but the report (which carries the criteria) is the sequential one
    assert content(got) == content(sequential)


def test_batch_usage_errors(tmp_path, broken):
    r = CliRunner().invoke(
        cli, ["batch", str(UNIT), "-o", str(tmp_path / "o"), "--jobs", "2", "--scheduler", "x"]
    )
    assert r.exit_code == 2 and "--jobs sets local processes" in r.output
    other = tmp_path / "b" / "unit-01"
    other.mkdir(parents=True)
    r = CliRunner().invoke(cli, ["batch", str(UNIT), str(other), "-o", str(tmp_path / "o")])
    assert r.exit_code == 2 and "would share the output folder" in r.output
    r = CliRunner().invoke(
        cli, ["batch", str(broken), "-o", str(tmp_path / "o2"), "--db", str(broken / "x.db")]
    )
    assert r.exit_code == 2 and "inside the input folder" in r.output
    assert not (tmp_path / "o2").exists()
