"""JSON artifacts: atomic saving and checked loading.

Every fitted thing is one JSON document::

    {"piezoid": "<kind>", "schema": 1, "version": "<piezoid version>",
     "provenance": {...}, ...fields of the kind...}

The fields in :data:`FIXED_FIELDS` are a public format (documented in the README);
more may be added freely. Artifacts are data: loading never evaluates anything.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Any

from piezoid import __version__
from piezoid.errors import ArtifactError, ArtifactFieldError, OutputExistsError

__all__ = [
    "FIXED_FIELDS",
    "KINDS",
    "SCHEMA",
    "check_artifact",
    "load_artifact",
    "make_artifact",
    "no_replace",
    "save_artifact",
    "summarize_artifact",
    "write_atomic",
]

#: Newest schema version of each kind that this piezoid reads and writes.
SCHEMA: dict[str, int] = {
    "hysteresis-model": 1,
    "plant-model": 1,
    "controller": 1,
    "report": 2,
}
KINDS = tuple(SCHEMA)

#: Dotted paths every artifact of a kind must hold.
FIXED_FIELDS: dict[str, tuple[str, ...]] = {
    "hysteresis-model": (
        "model",
        "direction",
        "params",
        "metrics.train",
        "metrics.validation",
    ),
    "plant-model": (
        "tf.num",
        "tf.den",
        "frf.freq_hz",
        "frf.re",
        "frf.im",
        "reduced.third_order",
        "reduced.second_order",
        "reduced.first_order",
    ),
    "controller": ("method", "gains", "continuous", "discrete.ts"),
    "report": ("summary", "sections"),
}

_RESERVED = ("piezoid", "schema", "version")


#: Real paths that the running command planned as new files: the final move must not
#: replace a file that appeared there after the plan was made (another run, a user).
_NO_REPLACE: ContextVar[frozenset[str]] = ContextVar("piezoid_no_replace", default=frozenset())


def _real(path: str | Path) -> str:
    return os.path.realpath(os.fspath(path))


@contextmanager
def no_replace(paths: Iterable[str | Path]) -> Iterator[None]:
    """Within the block, :func:`write_atomic` creates these paths but never replaces them."""
    token = _NO_REPLACE.set(_NO_REPLACE.get() | {_real(p) for p in paths})
    try:
        yield
    finally:
        _NO_REPLACE.reset(token)


def mark_no_replace(paths: Iterable[str | Path]) -> None:
    """Add paths to the no-replace set of the current context (the CLI resets it per command)."""
    _NO_REPLACE.set(_NO_REPLACE.get() | {_real(p) for p in paths})


def reset_no_replace() -> None:
    """Forget every no-replace path of the current context."""
    _NO_REPLACE.set(frozenset())


def _publish_new(tmp: str, path: Path) -> None:
    """Give the finished temporary file the name ``path`` only if that name is still free.

    A hard link fails with ``EEXIST`` when the name exists, so a file created there after
    the command's checks is never replaced; where hard links are not supported an
    exclusive create reserves the name before the move.
    """
    try:
        os.link(tmp, path)
    except FileExistsError:
        raise OutputExistsError(
            f"{path}: now exists (created while this command ran); not replaced, "
            "pass --overwrite to replace it"
        ) from None
    except OSError:
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
        except FileExistsError:
            raise OutputExistsError(
                f"{path}: now exists (created while this command ran); not replaced, "
                "pass --overwrite to replace it"
            ) from None
        os.close(fd)
        os.replace(tmp, path)
        return
    os.unlink(tmp)


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one.

    The data goes to a temporary file in the same directory, is flushed to disk and
    then moved over the target with :func:`os.replace`. For a path planned as new
    (:func:`no_replace`) the move refuses to replace a file that appeared meanwhile.

    Raises
    ------
    ArtifactError
        The directory is missing or not writable.
    OutputExistsError
        A planned-new path was created by someone else while the command ran.
    """
    path = Path(path)
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise ArtifactError(f"{path}: directory {directory} does not exist")
    payload = data.encode("utf-8") if isinstance(data, str) else data
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise ArtifactError(
            f"{path}: cannot write in {directory} ({exc.strerror or exc})"
        ) from None
    exclusive = _real(path) in _NO_REPLACE.get()
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        if exclusive:
            _publish_new(tmp, path)
        else:
            os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        if isinstance(exc, OSError) and not isinstance(exc, FileExistsError):
            raise ArtifactError(f"{path}: cannot write ({exc.strerror or exc})") from None
        raise


def _get_path(doc: Mapping[str, Any], dotted: str) -> tuple[bool, Any]:
    node: Any = doc
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            return False, None
        node = node[part]
    return True, node


def _check_finite(node: Any, where: str, source: str) -> None:
    if isinstance(node, float):
        if not math.isfinite(node):
            raise ArtifactError(f"{source}: non-finite number {node!r} at {where or 'top level'}")
    elif isinstance(node, Mapping):
        for k, v in node.items():
            _check_finite(v, f"{where}.{k}" if where else str(k), source)
    elif isinstance(node, (list, tuple)):
        for i, v in enumerate(node):
            _check_finite(v, f"{where}[{i}]", source)


def _plain(node: Any) -> Any:
    """Convert numpy scalars and arrays (and tuples) to JSON-ready Python objects."""
    if isinstance(node, Mapping):
        return {str(k): _plain(v) for k, v in node.items()}
    if isinstance(node, (list, tuple)):
        return [_plain(v) for v in node]
    if hasattr(node, "tolist") and callable(node.tolist):  # numpy array or scalar
        return _plain(node.tolist())
    if isinstance(node, bool) or node is None or isinstance(node, (int, str)):
        return node
    if isinstance(node, float):
        return node
    raise ArtifactError(f"cannot store a {type(node).__name__} in an artifact")


def make_artifact(
    kind: str, body: Mapping[str, Any], *, provenance: Mapping[str, Any] | None = None
) -> dict[str, Any]:
    """Build an artifact document and check it.

    Parameters
    ----------
    kind : str
        One of :data:`KINDS`.
    body : mapping
        The kind's fields (at least :data:`FIXED_FIELDS` of the kind).
    provenance : mapping, optional
        Where the artifact came from (input files, their sha256, columns, sample period,
        seed). No time stamps, so the same inputs give the same bytes.

    Returns
    -------
    dict
        The document, ready for :func:`save_artifact`.
    """
    if kind not in SCHEMA:
        raise ArtifactError(f"unknown artifact kind {kind!r}; kinds are {', '.join(KINDS)}")
    clash = [k for k in _RESERVED if k in body]
    if clash:
        raise ArtifactError(f"artifact body may not set {clash[0]!r}")
    doc: dict[str, Any] = {"piezoid": kind, "schema": SCHEMA[kind], "version": __version__}
    doc["provenance"] = _plain(dict(provenance or {}))
    doc.update(_plain(dict(body)))
    _validate(doc, kind, source=f"<{kind} artifact>")
    return doc


def save_artifact(path: str | Path, doc: Mapping[str, Any]) -> None:
    """Write an artifact document (from :func:`make_artifact`) atomically as JSON."""
    kind = doc.get("piezoid")
    if not isinstance(kind, str) or kind not in SCHEMA:
        raise ArtifactError(f"{path}: not an artifact document (kind {kind!r})")
    _validate(doc, kind, source=str(path))
    text = json.dumps(doc, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    write_atomic(path, text)


def _reject_constant(name: str) -> float:
    raise ArtifactError(f"non-finite number {name}")


def _parse_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise ArtifactError(f"non-finite number {text} (overflows a float)")
    return value


#: Longest integer literal [digits] an artifact may hold (a 64-bit integer has 20).
MAX_INT_DIGITS = 30
#: Deepest nesting of objects and lists an artifact may hold (piezoid writes fewer than 10).
MAX_DEPTH = 100


def _parse_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > MAX_INT_DIGITS:
        raise ArtifactFieldError(
            f"an integer of {digits} digits (more than {MAX_INT_DIGITS}: no artifact field "
            "holds one)"
        )
    return int(text)


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """An object's members; a key given twice is refused (JSON readers differ on which wins)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise ArtifactFieldError(f"duplicate key {key!r} in one object")
        out[key] = value
    return out


def _check_depth(doc: Any) -> None:
    """Refuse objects and lists nested deeper than :data:`MAX_DEPTH` (iteratively)."""
    stack = [(doc, 1)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ArtifactFieldError(f"nested deeper than {MAX_DEPTH} levels")
        children = node.values() if isinstance(node, dict) else node
        stack.extend((c, depth + 1) for c in children if isinstance(c, (dict, list)))


def load_artifact(
    path: str | Path, kind: str | tuple[str, ...] | None = None, *, check: bool = True
) -> dict[str, Any]:
    """Read an artifact and check its kind, schema and fixed fields.

    Parameters
    ----------
    path : str or Path
        The JSON file.
    kind : str or tuple of str, optional
        The kind(s) expected; any known kind when omitted.
    check : bool
        Also check the contents' meaning (default); False checks the structure only.

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    ArtifactError
        One line naming the file: missing file, truncated or invalid JSON, non-finite
        numbers, wrong kind, unknown or newer schema, missing fields, and contents
        without meaning (:mod:`piezoid.checks`: a plant without gain or with a zero
        leading denominator, reductions that disagree with ``tf``, a controller
        without the gains its method needs, a non-invertible hysteresis model).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise ArtifactError(f"{path}: no such file") from None
    except UnicodeDecodeError:
        raise ArtifactError(f"{path}: not a JSON artifact (not UTF-8 text)") from None
    except OSError as exc:
        raise ArtifactError(f"{path}: cannot read ({exc.strerror})") from None
    try:
        doc = json.loads(
            text,
            parse_constant=_reject_constant,
            parse_float=_parse_float,
            parse_int=_parse_int,
            object_pairs_hook=_unique_keys,
        )
        _check_depth(doc)
    except ArtifactError as exc:
        raise type(exc)(f"{path}: {exc}") from None
    except RecursionError:
        raise ArtifactFieldError(f"{path}: nested deeper than {MAX_DEPTH} levels") from None
    except json.JSONDecodeError as exc:
        what = "truncated JSON" if exc.pos >= len(text.rstrip()) else "invalid JSON"
        raise ArtifactError(
            f"{path}: {what} at line {exc.lineno} column {exc.colno}: {exc.msg}"
        ) from None
    if not isinstance(doc, dict) or "piezoid" not in doc:
        raise ArtifactError(f"{path}: not a piezoid artifact (no 'piezoid' kind field)")
    found = doc["piezoid"]
    wanted = (kind,) if isinstance(kind, str) else (kind or KINDS)
    if not isinstance(found, str):
        raise ArtifactFieldError(
            f"{path}: field 'piezoid' must be a kind string ({', '.join(KINDS)}), "
            f"got {type(found).__name__}"
        )
    if found not in SCHEMA:
        raise ArtifactError(f"{path}: unknown artifact kind {found!r}")
    if found not in wanted:
        raise ArtifactError(f"{path}: is a {found} artifact, expected {' or '.join(wanted)}")
    _validate(doc, found, source=str(path))
    if check:
        check_artifact(doc, found, str(path))
    return doc


def check_artifact(doc: Mapping[str, Any], kind: str, source: str) -> None:
    """Check what an artifact's numbers mean (see :mod:`piezoid.checks`)."""
    from piezoid.checks import check_artifact as _check

    _check(doc, kind, source)


def _validate(doc: Mapping[str, Any], kind: str, *, source: str) -> None:
    schema = doc.get("schema")
    if isinstance(schema, bool) or not isinstance(schema, int):
        raise ArtifactError(f"{source}: schema must be an integer, got {schema!r}")
    if schema > SCHEMA[kind]:
        raise ArtifactError(
            f"{source}: {kind} schema {schema} is newer than this piezoid reads "
            f"(up to {SCHEMA[kind]}); upgrade piezoid"
        )
    if schema < 1:
        raise ArtifactError(f"{source}: unknown {kind} schema {schema}")
    if not isinstance(doc.get("version"), str):
        raise ArtifactError(f"{source}: missing field 'version'")
    for dotted in FIXED_FIELDS[kind]:
        ok, _ = _get_path(doc, dotted)
        if not ok:
            raise ArtifactError(f"{source}: {kind} artifact is missing field {dotted!r}")
    _check_finite(doc, "", source)


def summarize_artifact(doc: Mapping[str, Any]) -> dict[str, Any]:
    """Kind, schema, version, provenance and the fixed fields' presence of an artifact."""
    kind = str(doc["piezoid"])
    return {
        "kind": kind,
        "schema": doc["schema"],
        "version": doc["version"],
        "provenance": doc.get("provenance", {}),
        "fields": sorted(k for k in doc if k not in (*_RESERVED, "provenance")),
        **{k: doc[k] for k in ("model", "direction", "method") if k in doc},
    }
