"""Recording a run: what it read, what it wrote and its figures, in one transaction.

:func:`describe_run` gathers everything from the files (pure I/O on the inputs and the
written outputs, no database); :func:`record_run` writes it. A run killed before the
commit leaves nothing behind: the database rolls the transaction back.

The time of the data is read from the inputs' comment lines: ``--recorded ISO`` in a
``# piezoid simulate`` line, or a line ``# recorded: ISO`` / ``# date: ISO`` that a
logger writes (``data_time_source = "header"``); without one, the newest modification
time of the input files (``"mtime"``). An artifact input (a plant for
``design-controller``) carries the data time of the run that wrote it when that run
is in the database (``"lineage"``).
"""

from __future__ import annotations

import datetime as dt
import hashlib
import json
import re
import socket
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from piezoid.db.figures import Figure, artifact_figures

__all__ = [
    "RunRecord",
    "StoredFile",
    "describe_run",
    "file_sha256",
    "header_info",
    "inputs_hash",
    "record_run",
]

_DATE = r"(\d{4}-\d{2}-\d{2}(?:[T ]\d{2}:\d{2}(?::\d{2}(?:\.\d+)?)?)?(?:Z|[+-]\d{2}:?\d{2})?)"
_RECORDED = re.compile(r"(?:--recorded|\brecorded:?|\bdate:?)\s+'?" + _DATE, re.IGNORECASE)
_STAGE = re.compile(r"^#\s*stage:?\s+([^;\s]+)", re.IGNORECASE)
#: Comment lines read from the top of a log for the header information.
_HEADER_LINES = 20


@dataclass(frozen=True)
class StoredFile:
    """A file of a run: its name, role, kind, hash and (for outputs) its bytes."""

    name: str
    role: str
    kind: str
    sha256: str
    size_bytes: int
    content: bytes | None = None


@dataclass
class RunRecord:
    """Everything the database keeps of one run (see :mod:`piezoid.db.schema`)."""

    stage: str
    command: str
    data_time: dt.datetime
    data_time_source: str
    inputs: list[StoredFile]
    outputs: list[StoredFile]
    figures: list[Figure]
    status: str = "ok"
    error: str | None = None
    dataset: str = ""
    out_dir: str = ""
    options_hash: str = ""
    input_hash: str = ""
    recorded_at: dt.datetime = field(
        default_factory=lambda: dt.datetime.now(dt.timezone.utc).replace(tzinfo=None)
    )
    piezoid_version: str = ""
    host: str = field(default_factory=socket.gethostname)

    def __post_init__(self) -> None:
        if not self.input_hash:
            self.input_hash = inputs_hash([(f.name, f.sha256) for f in self.inputs])
        if not self.piezoid_version:
            from piezoid import __version__

            self.piezoid_version = __version__


def file_sha256(path: str | Path) -> str:
    """sha256 of a file's bytes, hex."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def inputs_hash(items: list[tuple[str, str]]) -> str:
    """sha256 over sorted (file name, file sha256) pairs: the identity of a run's inputs."""
    h = hashlib.sha256()
    for name, sha in sorted(items):
        h.update(f"{name}\0{sha}\n".encode())
    return h.hexdigest()


def _parse_time(text: str) -> dt.datetime | None:
    t = text.strip().replace(" ", "T", 1)
    if t.endswith("Z"):
        t = t[:-1] + "+00:00"
    try:
        value = dt.datetime.fromisoformat(t)
    except ValueError:
        return None
    if value.tzinfo is not None:
        value = value.astimezone(dt.timezone.utc).replace(tzinfo=None)
    return value


def header_info(path: str | Path) -> tuple[dt.datetime | None, str | None]:
    """(time of the data, stage name) from a log's leading comment lines (Nones if absent)."""
    when = stage = None
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            for _ in range(_HEADER_LINES):
                line = fh.readline()
                if not line:
                    break
                if not line.startswith("#"):
                    if line.strip():
                        break
                    continue
                if when is None and (m := _RECORDED.search(line)):
                    when = _parse_time(m.group(1))
                if stage is None and (m := _STAGE.match(line)):
                    stage = m.group(1)
    except OSError:
        return None, None
    return when, stage


def _kind(path: Path, content: bytes) -> str:
    if path.suffix.lower() != ".json":
        return "file"
    try:
        doc = json.loads(content)
    except (ValueError, UnicodeDecodeError):
        return "file"
    return str(doc.get("piezoid", "file")) if isinstance(doc, dict) else "file"


def _channel(doc: dict[str, Any]) -> str | None:
    """The actuator channel an artifact belongs to (None for a single-actuator one)."""
    prov = doc.get("provenance", {})
    prov = prov.get("plant_provenance", prov) if doc.get("piezoid") == "controller" else prov
    chans = prov.get("channels") if isinstance(prov, dict) else None
    if isinstance(chans, list) and len(chans) == 1 and chans[0]:
        return str(chans[0])
    return None


def describe_run(
    command: str,
    inputs: list[str | Path],
    outputs: dict[str, str | Path],
    *,
    stage: str | None = None,
    dataset: str = "",
    out_dir: str = "",
    status: str | None = None,
    error: str | None = None,
    options_hash: str = "",
    lineage: dict[str, tuple[dt.datetime, str]] | None = None,
) -> RunRecord:
    """A :class:`RunRecord` from the files of a finished (or failed) run.

    Parameters
    ----------
    command : str
        The piezoid command (``pipeline``, ``fit-plant`` ...).
    inputs : list of path
        Every file the run read.
    outputs : dict
        Role -> path of every file the run wrote (missing files are skipped).
    stage : str, optional
        The stage's name; default from the inputs' headers (``# stage NAME``), else the
        dataset's directory name, else the first input's stem.
    status : str, optional
        ``pass``/``fail`` (from a written report), ``ok`` or ``error``; default from the
        report among the outputs, else ``ok``.
    lineage : dict, optional
        Input sha256 -> (data time, stage) of the run that wrote it (from the database).

    The figures of an artifact fitted on one channel of a multi-actuator log carry that
    channel as a prefix (from its provenance).
    """
    ins: list[StoredFile] = []
    times: list[dt.datetime] = []
    stages: list[str] = []
    mtimes: list[float] = []
    inherited: list[tuple[dt.datetime, str]] = []
    for p in map(Path, inputs):
        if not p.is_file():
            continue
        sha = file_sha256(p)
        ins.append(StoredFile(p.name, "input", "file", sha, p.stat().st_size))
        mtimes.append(p.stat().st_mtime)
        if lineage and sha in lineage:
            inherited.append(lineage[sha])
            continue
        if p.suffix.lower() != ".json":
            when, st = header_info(p)
            if when is not None:
                times.append(when)
            if st:
                stages.append(st)
    if times:
        data_time, source = max(times), "header"
    elif inherited:
        data_time, source = max(t for t, _ in inherited), "lineage"
    elif mtimes:
        data_time = dt.datetime.fromtimestamp(max(mtimes), dt.timezone.utc).replace(tzinfo=None)
        source = "mtime"
    else:
        data_time, source = dt.datetime.now(dt.timezone.utc).replace(tzinfo=None), "now"
    if stage is None:
        if stages:
            stage = stages[0]
        elif inherited:
            stage = inherited[0][1]
        elif dataset:
            stage = Path(dataset).name
        elif ins:
            stage = Path(ins[0].name).stem
        else:
            stage = "unnamed"
    outs: list[StoredFile] = []
    figures: list[Figure] = []
    passed: bool | None = None
    for role, path in outputs.items():
        p = Path(path)
        if not p.is_file():
            continue
        content = p.read_bytes()
        kind = _kind(p, content)
        sha = hashlib.sha256(content).hexdigest()
        outs.append(StoredFile(p.name, role, kind, sha, len(content), content))
        if kind != "file":
            doc = json.loads(content)
            figures += artifact_figures(doc, _channel(doc))
            if kind == "report":
                passed = bool(doc.get("summary", {}).get("pass"))
    if status is None:
        status = "ok" if passed is None else ("pass" if passed else "fail")
    return RunRecord(
        stage=stage,
        command=command,
        data_time=data_time,
        data_time_source=source,
        inputs=ins,
        outputs=outs,
        figures=figures,
        status=status,
        error=error,
        dataset=dataset,
        out_dir=out_dir,
        options_hash=options_hash,
    )


def record_run(engine: Any, rec: RunRecord) -> int:
    """Write one run and everything of it in a single transaction; returns its id."""
    from sqlalchemy import insert

    from piezoid.db import schema as s
    from piezoid.db.engine import write_transaction

    with write_transaction(engine) as conn:
        run_id = conn.execute(
            insert(s.runs).values(
                stage=rec.stage,
                command=rec.command,
                dataset=rec.dataset,
                data_time=rec.data_time,
                data_time_source=rec.data_time_source,
                recorded_at=rec.recorded_at,
                piezoid_version=rec.piezoid_version,
                input_hash=rec.input_hash,
                options_hash=rec.options_hash,
                status=rec.status,
                error=rec.error,
                out_dir=rec.out_dir,
                host=rec.host,
            )
        ).inserted_primary_key[0]
        if rec.inputs:
            conn.execute(
                insert(s.inputs),
                [
                    {
                        "run_id": run_id,
                        "name": f.name,
                        "sha256": f.sha256,
                        "size_bytes": f.size_bytes,
                    }
                    for f in rec.inputs
                ],
            )
        _insert_artifacts(conn, run_id, rec.outputs)
        _insert_figures(conn, run_id, rec.figures)
    return int(run_id)


def _insert_artifacts(conn: Any, run_id: int, outputs: list[StoredFile]) -> None:
    from sqlalchemy import insert

    from piezoid.db import schema as s

    if outputs:
        conn.execute(
            insert(s.artifacts),
            [
                {
                    "run_id": run_id,
                    "name": f.name,
                    "role": f.role,
                    "kind": f.kind,
                    "sha256": f.sha256,
                    "size_bytes": f.size_bytes,
                    "content": f.content or b"",
                }
                for f in outputs
            ],
        )


def _insert_figures(conn: Any, run_id: int, figures: list[Figure]) -> None:
    from sqlalchemy import insert

    from piezoid.db import schema as s

    if figures:
        conn.execute(
            insert(s.figures),
            [
                {
                    "run_id": run_id,
                    "name": f.name,
                    "value": f.value,
                    "unit": f.unit,
                    "lo": f.lo,
                    "hi": f.hi,
                    "level": f.level,
                }
                for f in figures
            ],
        )
