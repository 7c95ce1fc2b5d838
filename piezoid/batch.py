"""Batch runs of the pipeline over many datasets, in local processes or on a Dask cluster.

Each dataset runs in a worker by :func:`run_dataset`: the pipeline writes into a
private temporary directory, and the worker hands back every file it wrote as bytes,
with the report's summary, the timings and any error. The caller writes those bytes
into the batch's output folder and records the run, so a cluster worker needs to read
the datasets (a shared file system, as every cluster has) but never to write where the
caller does, and the files are those a sequential ``piezoid pipeline`` writes, byte
for byte (same code, same data, same seeds).

Failures stay per dataset: an exception in one becomes its outcome's ``error`` and the
others go on.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    "Outcome",
    "dataset_files",
    "options_hash",
    "run_dask",
    "run_dataset",
    "run_local",
]


@dataclass
class Outcome:
    """What one dataset's run produced (picklable: it crosses process boundaries)."""

    dataset: str
    #: role -> (file name, bytes) of every file written
    files: dict[str, tuple[str, bytes]] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    timings: list[tuple[str, float]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    error: str | None = None
    wall_s: float = 0.0

    @property
    def status(self) -> str:
        """``error``, ``pass`` or ``fail`` (the report's verdict)."""
        if self.error is not None:
            return "error"
        return "pass" if self.summary.get("pass", True) else "fail"


def dataset_files(dataset_dir: str | Path) -> list[Path]:
    """The files of a dataset directory that identify it (every regular, non-hidden file)."""
    d = Path(dataset_dir)
    return sorted(p for p in d.iterdir() if p.is_file() and not p.name.startswith("."))


def options_hash(controllers: Sequence[str] | None, criteria: dict[str, float]) -> str:
    """sha256 of the options that shape a batch result (same options: same result)."""
    doc = {"controllers": list(controllers) if controllers else None, "criteria": criteria}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def run_dataset(
    dataset_dir: str,
    controllers: tuple[str, ...] | None = None,
    criteria: dict[str, float] | None = None,
) -> Outcome:
    """Run the pipeline on one dataset in a temporary directory; every error is caught.

    Parameters
    ----------
    dataset_dir : str
        The dataset directory (absolute, when a cluster runs it).
    controllers : tuple of str, optional
        Methods to design (default every one).
    criteria : dict, optional
        Acceptance limits of the report (``max_rmse``, ``max_error`` [µm]).
    """
    from piezoid.pipeline import run_pipeline

    t0 = time.perf_counter()
    out = Outcome(dataset=dataset_dir)
    try:
        from piezoid.publish import output_set, outside_set

        # the dataset's outputs as one set of their own, as `piezoid pipeline` publishes
        # them (same build record, same manifest: byte-identical), in a scratch folder
        # outside any set the caller runs; read back and returned with the manifest
        with tempfile.TemporaryDirectory(prefix="piezoid-batch-") as tmp, outside_set():
            from piezoid.pipeline import dataset_channels, pipeline_outputs

            # its members planned before any work, as the command plans them
            members = pipeline_outputs(tmp, dataset_channels(dataset_dir), controllers)
            with output_set() as pub:
                pub.plan(list(members.values()))
                res = run_pipeline(
                    dataset_dir, tmp, jobs=1, controllers=controllers, criteria=criteria
                )
            for role, path in res.outputs.items():
                p = Path(path)
                out.files[role] = (p.name, p.read_bytes())
            for k, m in enumerate(sorted(Path(tmp).glob(".piezoid-set-*.json"))):
                out.files[f"manifest{k or ''}"] = (m.name, m.read_bytes())
            out.summary = res.summary
            out.timings = list(res.timings)
            out.warnings = list(res.warnings)
    except Exception as exc:  # one dataset's failure is its outcome, not the batch's
        out.error = f"{type(exc).__name__}: {exc}" if not str(exc) else str(exc)
        out.files = {}
    out.wall_s = time.perf_counter() - t0
    return out


def _init_worker() -> None:
    # one BLAS thread per worker: the workers are the parallelism
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def run_local(
    datasets: Sequence[str],
    jobs: int,
    controllers: tuple[str, ...] | None,
    criteria: dict[str, float],
) -> Iterator[Outcome]:
    """Outcomes as they finish, ``jobs`` worker processes (1: in this process, in turn)."""
    if jobs <= 1 or len(datasets) <= 1:
        for d in datasets:
            yield run_dataset(d, controllers, criteria)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    ctx = multiprocessing.get_context("spawn")  # no inherited database handles or threads
    with ProcessPoolExecutor(
        max_workers=min(jobs, len(datasets)), mp_context=ctx, initializer=_init_worker
    ) as pool:
        futures = {pool.submit(run_dataset, d, controllers, criteria): d for d in datasets}
        for fut in as_completed(futures):
            try:
                yield fut.result()
            except Exception as exc:  # the worker process died
                yield Outcome(dataset=futures[fut], error=f"worker failed: {exc}")


def run_dask(
    datasets: Sequence[str],
    address: str,
    controllers: tuple[str, ...] | None,
    criteria: dict[str, float],
) -> Iterator[Outcome]:
    """Outcomes as they finish on the Dask distributed scheduler at ``address``.

    Raises
    ------
    ImportError
        ``dask[distributed]`` is not installed (``pip install piezoid[fleet]``).
    OSError
        The scheduler does not answer.
    """
    from distributed import Client, as_completed

    with Client(address, timeout="20s") as client:
        futures = {
            client.submit(run_dataset, d, controllers, criteria, pure=False): d for d in datasets
        }
        for fut in as_completed(list(futures)):
            try:
                yield fut.result()
            except Exception as exc:  # a worker died or lost the task
                yield Outcome(dataset=futures[fut], error=f"worker failed: {exc}")
