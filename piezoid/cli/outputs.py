"""One place that plans the files a command will write, before it does any work.

Every command names all of its outputs (``-o``, derived names such as
``NAME.inverse.json``, the report's ``.json`` beside its ``.html``, per-channel
``NAME.<channel>.json``, ``--plot``, ``--frf-out``) and all of its input files, and calls
:func:`plan_outputs`. The plan refuses, with or without ``--overwrite``:

* two outputs that are the same file (compared by resolved real path, so ``./a.json``,
  ``a.json`` and a symbolic link to it are one file), exit 2;
* an output that is one of the inputs, exit 2;

* an output that exists and is not a regular file (a device node such as
  ``/dev/null``, a FIFO, a socket, a directory), exit 2: ``--overwrite`` replaces files,
  nothing else;

and, as before any work starts:

* an existing output without ``--overwrite`` (exit 1);
* an output whose directory is missing (unless the command creates it), is not a
  directory, or is not writable (exit 1).

Outputs planned as new are then written so that the final move never replaces a file
that appeared after the check (see :func:`piezoid.artifacts.write_atomic`).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextvars import ContextVar
from pathlib import Path

from piezoid.errors import NotRegularError, OutputConflictError, OutputExistsError
from piezoid.publish import check_regular_target

__all__ = ["plan_outputs", "same_file"]

Outputs = Mapping[str, "str | Path | None"] | Sequence["str | Path | None"]

#: Told every checked plan (labelled outputs, inputs): the ``--db`` recorder
#: (:mod:`piezoid.cli.record`) learns from it what a command reads and writes.
PLAN_LISTENER: ContextVar[Callable[[list[tuple[str, str]], list[str]], None] | None] = ContextVar(
    "piezoid_plan_listener", default=None
)


def same_file(a: str | Path, b: str | Path) -> bool:
    """True when two paths name one file: same resolved real path, or same inode."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist yet
        return False


def _labelled(outputs: Outputs) -> list[tuple[str, str]]:
    if isinstance(outputs, Mapping):
        items = list(outputs.items())
    else:
        items = [(str(p), p) for p in outputs]
    return [(label, os.fspath(p)) for label, p in items if p is not None and os.fspath(p) != ""]


def _describe(label: str, path: str) -> str:
    return path if label == path else f"{path} ({label})"


def _nearest_existing(directory: Path) -> Path:
    d = directory
    while not d.exists() and d != d.parent:
        d = d.parent
    return d


def plan_outputs(
    outputs: Outputs,
    *,
    inputs: Iterable[str | Path | None] = (),
    overwrite: bool = False,
    create_dirs: bool = False,
) -> list[str]:
    """Check every output path of a command before it starts; return them in order.

    Parameters
    ----------
    outputs : mapping of label to path, or sequence of paths
        Every file the command will write; ``None`` entries (options not given) are
        skipped. A label (e.g. ``"--plot"``) makes the messages name the option.
    inputs : iterable of path
        Every file the command reads (logs, artifacts, references).
    overwrite : bool
        ``--overwrite``: existing outputs may be replaced. Collisions are refused anyway.
    create_dirs : bool
        The command creates missing output directories (``pipeline``); then the nearest
        existing ancestor must be writable.

    Returns
    -------
    list of str
        The output paths, in the order given.

    Raises
    ------
    OutputConflictError
        Two outputs are one file, or an output is an input (exit 2).
    OutputExistsError
        An output exists without ``overwrite``, or its directory is unusable (exit 1).
    """
    from piezoid.artifacts import mark_no_replace

    planned = _labelled(outputs)
    ins = [os.fspath(p) for p in inputs if p is not None and os.fspath(p) != ""]
    for i, (la, pa) in enumerate(planned):
        for lb, pb in planned[:i]:
            if same_file(pa, pb):
                raise OutputConflictError(
                    f"output {_describe(la, pa)} is the same file as output {_describe(lb, pb)}; "
                    "give them different names"
                )
        for q in ins:
            if same_file(pa, q):
                raise OutputConflictError(
                    f"output {_describe(la, pa)} is the input file {q}; "
                    "refusing to replace an input (with or without --overwrite)"
                )
    fresh: list[str] = []
    for label, p in planned:
        why = check_regular_target(p)
        if why:
            raise NotRegularError(f"{_describe(label, p)}: {why}")
    for _label, p in planned:
        path = Path(p)
        if path.exists() or path.is_symlink():
            if not overwrite:
                raise OutputExistsError(f"{p}: exists; pass --overwrite to replace it")
        else:
            fresh.append(p)
        parent = path.parent if str(path.parent) else Path(".")
        if parent.exists() and not parent.is_dir():
            raise OutputExistsError(f"{p}: {parent} is not a directory")
        if not parent.exists():
            if not create_dirs:
                raise OutputExistsError(f"{p}: directory {parent} does not exist")
            parent = _nearest_existing(parent)
            if not parent.is_dir():
                raise OutputExistsError(f"{p}: {parent} is not a directory")
        if not os.access(parent, os.W_OK | os.X_OK):
            raise OutputExistsError(f"{p}: directory {parent} is not writable")
    if not overwrite:
        mark_no_replace(fresh)
    _recover_and_register([p for _, p in planned], [] if overwrite else fresh)
    listener = PLAN_LISTENER.get()
    if listener is not None:
        listener(planned, ins)
    return [p for _, p in planned]


def _recover_and_register(paths: list[str], fresh: list[str]) -> None:
    """Finish or clean what interrupted runs left beside the outputs; join the output set."""
    import warnings

    from piezoid.publish import active_set, recover

    seen: set[str] = set()
    for p in paths:
        parent = os.path.dirname(os.path.abspath(p))
        if parent in seen:
            continue
        seen.add(parent)
        for line in recover(parent):
            warnings.warn(line, stacklevel=2)
    pub = active_set()
    if pub is not None:
        pub.plan(paths, fresh)
