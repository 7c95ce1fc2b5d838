"""Publishing a command's output files as one set: all of the new ones, or none.

A command (the CLI runs each one inside :func:`output_set`) does not write its files
in place. :func:`piezoid.artifacts.write_atomic` *stages* each file in a staging folder
beside the first output (``.piezoid-stage-<token>``, on the same file system, so the
final moves are renames). When the command ends normally the set is *committed*:

1. every staged file is hashed; a set of several files gets a build id (16 hex digits
   of the SHA-256 of the staged contents: the same inputs give the same id and the
   same bytes) written into the members that carry one (JSON artifacts, the C header
   and source, the HTML report: see :data:`SLOT`);
2. a journal listing every staged file, its target and its hash is written into the
   staging folder: **the commit point**;
3. every staged file is renamed onto its target;
4. a set of several files gets its manifest, ``.piezoid-set-<build id>.json`` beside
   the first output (kind ``output-set``: build id, members and their SHA-256);
5. the staging folder is removed.

A run killed before the commit point leaves the targets as they were; one killed after
it has its journal, and the next piezoid run that plans outputs in that directory or
reads a set from it (:func:`recover`) finishes the moves, after checking each staged
file against the journal's hash. So every piezoid command sees the old set or the new
one. (Between the kill and that next run the files on disk may be half-moved; the
members then name different build ids, which the readers of a set refuse, and a C
header and source of different builds do not compile.)

Leftovers are recognised by a marker, never by their name alone: a staging folder
holds a ``.piezoid-stage`` file naming its token, and a single-file temporary is
``.<name>.piezoid-<random><check>.tmp`` where ``<check>`` is a hash of the name and the
random part. The writer holds an advisory lock (``flock``) on its marker for as long as
it runs, so a cleaner removes only what a dead writer left behind.

An interruption (SIGINT or SIGTERM, see :func:`interruptions`) or an unexpected error
removes the staging folder: nothing is published. A
:class:`~piezoid.errors.PiezoidError` whose ``keeps_outputs`` is true (a validation
that ran and failed its criteria, channels that failed while the others succeeded)
publishes what was staged.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import secrets
import signal
import stat
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from piezoid.errors import ArtifactError, OutputExistsError

try:  # POSIX advisory locks; elsewhere every leftover is assumed live (never removed)
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "SLOT",
    "Interrupted",
    "OutputSet",
    "active_set",
    "check_regular_target",
    "check_set",
    "in_set",
    "interruptions",
    "marked_tmp_name",
    "output_set",
    "recover",
    "recover_once",
    "staged_path",
    "will_exist",
]

#: Placeholder of the build id in a staged member (as many bytes as the id itself).
SLOT = "pzBuildIdPending"
#: Placeholder of a JSON artifact's whole ``build`` record (``"build": RECORD`` last):
#: filled in for a set of several files, removed (with its key) for a single file.
RECORD = '"pzBuildRecord:pending"'

_ID_LEN = len(SLOT)
STAGE_PREFIX = ".piezoid-stage-"
MANIFEST_PREFIX = ".piezoid-set-"
_MARKER = ".piezoid-stage"
_JOURNAL = "journal.json"
_TMP_RE = re.compile(r"^\.(?P<name>.+)\.piezoid-(?P<rand>[0-9a-f]{12})(?P<check>[0-9a-f]{4})\.tmp$")
_STAGE_RE = re.compile(r"^\.piezoid-stage-(?P<rand>[0-9a-f]{16})(?P<check>[0-9a-f]{4})$")

#: Environment variable of the crash tests: ``N`` kills the process (SIGKILL) just
#: before the N-th step of a publication (a staged write, the commit point, a move, the
#: manifest, the clean-up), counting from 1; ``N:TERM`` sends it SIGTERM there instead;
#: ``list`` prints each step on stderr.
KILL_ENV = "PIEZOID_TEST_KILL_AT"


def _check(*parts: str) -> str:
    return hashlib.sha256(":".join(("piezoid", *parts)).encode()).hexdigest()[:4]


def marked_tmp_name(name: str) -> str:
    """``.<name>.piezoid-<random><check>.tmp``: a temporary file a cleaner can recognise."""
    rand = secrets.token_hex(6)
    return f".{name}.piezoid-{rand}{_check(name, rand)}.tmp"


def _is_marked_tmp(fname: str) -> bool:
    m = _TMP_RE.match(fname)
    return bool(m) and _check(m.group("name"), m.group("rand")) == m.group("check")


def _is_stage_dir(fname: str) -> bool:
    m = _STAGE_RE.match(fname)
    return bool(m) and _check("stage", m.group("rand")) == m.group("check")


# ---------------------------------------------------------------- test hook

_steps = {"n": 0}


def _step(what: str) -> None:
    """One step of a publication; the crash tests kill the process before step N."""
    spec = os.environ.get(KILL_ENV)
    if not spec:
        return
    _steps["n"] += 1
    at, _, how = spec.partition(":")
    if spec == "list":
        os.write(2, f"piezoid-step {_steps['n']}: {what}\n".encode())
    elif at.isdigit() and int(at) == _steps["n"]:
        os.kill(os.getpid(), signal.SIGTERM if how == "TERM" else signal.SIGKILL)


# ---------------------------------------------------------------- locks


def _try_lock(path: Path) -> int | None:
    """An fd holding an exclusive lock on ``path``, or None when another process holds it."""
    if fcntl is None:  # pragma: no cover
        return None
    try:
        fd = os.open(path, os.O_RDWR)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def _fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def _write_file(path: Path, payload: bytes) -> None:
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    with os.fdopen(fd, "wb") as fh:
        fh.write(payload)
        fh.flush()
        os.fsync(fh.fileno())


# ---------------------------------------------------------------- targets


def check_regular_target(path: str | Path) -> str | None:
    """Why ``path`` may not be replaced by a file (None when it may).

    A regular file (or a symbolic link to one) may be replaced; a device node, a FIFO, a
    socket or a directory may not (``--overwrite`` replaces files, nothing else).
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None  # absent, or a dangling link: a new file
    except OSError as exc:
        return f"cannot be examined ({exc.strerror})"
    mode = st.st_mode
    if stat.S_ISREG(mode):
        return None
    if stat.S_ISDIR(mode):
        return "is a directory, expected a file name"
    kind = (
        "a character device"
        if stat.S_ISCHR(mode)
        else "a block device"
        if stat.S_ISBLK(mode)
        else "a FIFO (named pipe)"
        if stat.S_ISFIFO(mode)
        else "a socket"
        if stat.S_ISSOCK(mode)
        else "not a regular file"
    )
    return f"is {kind}, not a regular file; refusing to replace it (with or without --overwrite)"


# ---------------------------------------------------------------- the set


@dataclass
class _Entry:
    target: str
    staged: str
    #: The path as the command named it (for messages).
    shown: str = ""


@dataclass
class OutputSet:
    """The files one command publishes together (see the module docstring)."""

    #: Outputs the command planned (absolute paths), in order.
    planned: list[str] = field(default_factory=list)
    #: Planned-new outputs: published without replacing a file that appeared meanwhile.
    fresh: set[str] = field(default_factory=set)
    #: Members declared by a multi-file ``save`` (API use without a plan).
    declared: list[str] = field(default_factory=list)
    token: str = ""
    staging: Path | None = None
    owner: int = 0
    _lock: int | None = None
    _entries: dict[str, _Entry] = field(default_factory=dict)
    #: Called once the set is published (``piezoid --db`` records the files as written).
    after_publish: list[Any] = field(default_factory=list)

    def __post_init__(self) -> None:
        rand = secrets.token_hex(8)
        self.token = f"{rand}{_check('stage', rand)}"
        self.owner = os.getpid()

    # ------------------------------------------------------------ planning

    def plan(self, paths: Iterable[str | Path], fresh: Iterable[str | Path] = ()) -> None:
        """Record outputs a command will write (before any work)."""
        for p in paths:
            a = os.path.abspath(os.fspath(p))
            if a not in self.planned:
                self.planned.append(a)
        self.fresh |= {os.path.abspath(os.fspath(p)) for p in fresh}

    def members(self) -> list[str]:
        """The set's members as planned or declared (absolute paths)."""
        return self.planned or self.declared

    @property
    def several(self) -> bool:
        """True when the set has more than one member (it then gets a build id)."""
        return len(self.members()) > 1

    # ------------------------------------------------------------ staging

    def _staging_dir(self, target: str) -> Path:
        if self.staging is None:
            first = (self.members() or [target])[0]
            self.staging = Path(os.path.dirname(first)) / f"{STAGE_PREFIX}{self.token}"
        marker = self.staging / _MARKER
        if not self.staging.is_dir():
            self.staging.mkdir()
            doc = {"piezoid": "staging", "token": self.token, "pid": os.getpid()}
            _write_file(marker, (json.dumps(doc) + "\n").encode())
        if fcntl is not None and os.getpid() == self.owner and self._lock is None:
            self._lock = os.open(marker, os.O_RDWR)  # held while this process runs
            fcntl.flock(self._lock, fcntl.LOCK_EX)
        return self.staging

    @staticmethod
    def _key(target: str) -> str:
        return hashlib.sha256(target.encode()).hexdigest()[:16]

    def write(self, path: str | Path, payload: bytes) -> None:
        """Stage ``payload`` for ``path`` (replacing what was staged for it)."""
        target = os.path.abspath(os.fspath(path))
        staging = self._staging_dir(target)
        key = self._key(target)
        staged = staging / f"{key}.{os.path.basename(target)}"
        try:
            same_fs = os.stat(os.path.dirname(target)).st_dev == os.stat(staging).st_dev
        except OSError:
            same_fs = True
        if not same_fs:  # the move must be a rename: stage beside the target instead
            staged = Path(os.path.dirname(target)) / marked_tmp_name(os.path.basename(target))
        _step(f"stage {os.path.basename(target)}")
        for old in (staged, staging / f"{key}.entry"):
            if old.exists():
                old.unlink()
        _write_file(staged, payload)
        _write_file(
            staging / f"{key}.entry",
            (
                json.dumps({"target": target, "staged": str(staged), "shown": os.fspath(path)})
                + "\n"
            ).encode(),
        )
        self._entries[target] = _Entry(target, str(staged), os.fspath(path))

    def staged(self, path: str | Path) -> str | None:
        """Where ``path``'s new content is staged (also when a worker process staged it)."""
        target = os.path.abspath(os.fspath(path))
        if target in self._entries:
            return self._entries[target].staged
        if self.staging is None:
            first = (self.members() or [target])[0]
            staging = Path(os.path.dirname(first)) / f"{STAGE_PREFIX}{self.token}"
        else:
            staging = self.staging
        entry = staging / f"{self._key(target)}.entry"
        if entry.is_file():
            return str(json.loads(entry.read_text())["staged"])
        return None

    def prepare(self) -> None:
        """Create and lock the staging folder now (before worker processes are forked)."""
        members = self.members()
        if members and os.path.isdir(os.path.dirname(members[0])):
            self._staging_dir(members[0])

    def adopt(self, entries: list[tuple[str, str, str]]) -> None:
        """Files a forked worker process staged for this set: (target, staged, shown)."""
        for target, staged, shown in entries:
            self._entries[target] = _Entry(target, staged, shown)
            if self.staging is None and os.path.basename(os.path.dirname(staged)).startswith(
                STAGE_PREFIX
            ):
                self.staging = Path(os.path.dirname(staged))
        if self.staging is not None:
            self._staging_dir(str(self.staging))  # the parent holds the lock from now on

    def entries(self) -> list[tuple[str, str, str]]:
        """What this process staged: (target, staged, shown)."""
        return [(e.target, e.staged, e.shown) for e in self._entries.values()]

    def _gather(self) -> list[_Entry]:
        """Every staged file, also those staged by forked worker processes."""
        found: dict[str, _Entry] = dict(self._entries)
        if self.staging is not None and self.staging.is_dir():
            for p in sorted(self.staging.glob("*.entry")):
                doc = json.loads(p.read_text())
                found[doc["target"]] = _Entry(doc["target"], doc["staged"], doc.get("shown", ""))
        order = {t: k for k, t in enumerate(self.members())}
        return sorted(found.values(), key=lambda e: (order.get(e.target, len(order)), e.target))

    # ------------------------------------------------------------ commit / abort

    def commit(self) -> str | None:
        """Publish every staged file (steps 1-5 of the module docstring); the build id."""
        try:  # anything that stops the run before the commit point: nothing published
            entries = self._gather()
            if not entries:
                self._remove_staging()
                return None
            for e in entries:
                if e.target in self.fresh and os.path.lexists(e.target):
                    raise OutputExistsError(
                        f"{e.shown or e.target}: now exists (created while this command ran); not "
                        "replaced, pass --overwrite to replace it"
                    )
                why = check_regular_target(e.target)
                if why:
                    raise OutputExistsError(f"{e.shown or e.target}: {why}")
            blobs = [Path(e.staged).read_bytes() for e in entries]
            several = len(entries) > 1 or self.several
            build = None
            if several:  # the same contents under the same names give the same id
                h = hashlib.sha256()
                for name, b in sorted(
                    (os.path.basename(e.target), b) for e, b in zip(entries, blobs, strict=True)
                ):
                    h.update(name.encode() + b"\0" + hashlib.sha256(b).digest())
                build = h.hexdigest()[:_ID_LEN]
            for k, (e, b) in enumerate(zip(entries, blobs, strict=True)):
                new = _fill(b, build, entries, e)
                if new is not b:
                    blobs[k] = new
                    with open(e.staged, "wb") as fh:
                        fh.write(new)
                        fh.flush()
                        os.fsync(fh.fileno())
            files = [
                {
                    "target": e.target,
                    "staged": e.staged,
                    "sha256": hashlib.sha256(b).hexdigest(),
                    "new": e.target in self.fresh,
                    "shown": e.shown,
                }
                for e, b in zip(entries, blobs, strict=True)
            ]
            manifest = None
            if several:
                manifest = os.path.join(
                    os.path.dirname(entries[0].target), f"{MANIFEST_PREFIX}{build}.json"
                )
            journal = {
                "piezoid": "output-set-journal",
                "schema": 1,
                "build": build,
                "files": files,
                "manifest": manifest,
            }
            staging = self._staging_dir(entries[0].target)
            _step("commit point (journal)")
        except BaseException:
            self.abort()
            raise
        try:
            with _signals_held():  # from the commit point on, the moves are not interrupted
                tmp = staging / f"{_JOURNAL}.part"
                try:
                    _write_file(tmp, (json.dumps(journal, indent=1) + "\n").encode())
                    os.replace(tmp, staging / _JOURNAL)  # the commit point
                except OSError:
                    self.abort()
                    raise
                _fsync_dir(staging)
                taken = _roll_forward(staging, journal)
        except OSError as exc:
            raise ArtifactError(
                f"{entries[0].target}: publishing the outputs failed ({exc.strerror or exc}); "
                "the next piezoid run in this directory finishes it"
            ) from None
        finally:
            self._release()
        if taken:
            raise OutputExistsError(
                f"{taken[0]}: now exists (created while this command ran); not replaced, "
                "pass --overwrite to replace it"
            )
        return build

    def abort(self) -> None:
        """Remove every staged file and the staging folder: nothing is published."""
        for e in self._gather():
            if not e.staged.startswith(str(self.staging)):
                try:
                    os.unlink(e.staged)
                except FileNotFoundError:
                    pass
        self._remove_staging()

    def _remove_staging(self) -> None:
        if self.staging is not None and self.staging.is_dir():
            _rmtree_staging(self.staging)
        self._release()

    def _release(self) -> None:
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None


def _fill(blob: bytes, build: str | None, entries: list[_Entry], e: _Entry) -> bytes:
    """A staged member with its build id and record filled in (or the record removed)."""
    record = RECORD.encode()
    out = blob
    if record in out:
        if build is None:  # a single file: exactly the bytes it had before sets existed
            out = out.replace(b",\n  " + b'"build": ' + record, b"")
        else:
            d = os.path.dirname(e.target)
            names = [os.path.basename(x.target) for x in entries if os.path.dirname(x.target) == d]
            rec = json.dumps({"id": build, "files": names})
            out = out.replace(record, rec.encode())
    if build is not None and SLOT.encode() in out:
        out = out.replace(SLOT.encode(), build.encode())
    return out


def _rmtree_staging(d: Path) -> None:
    """Remove a staging folder: only the files piezoid puts there (no recursion)."""
    for p in d.iterdir():
        try:
            p.unlink()
        except FileNotFoundError:
            pass
    try:
        d.rmdir()
    except FileNotFoundError:
        pass


def _sha(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        while chunk := fh.read(1 << 20):
            h.update(chunk)
    return h.hexdigest()


def _roll_forward(staging: Path, journal: dict[str, Any]) -> list[str]:
    """Steps 3-5: move each staged file onto its target, write the manifest, clean up.

    Returns the planned-new targets that another process created meanwhile (left as
    they are).
    """
    taken = []
    for f in journal["files"]:
        staged, target = f["staged"], f["target"]
        if not os.path.exists(staged):
            continue  # moved before an interruption
        _step(f"move {os.path.basename(target)}")
        if f.get("new"):
            try:
                os.link(staged, target)
            except FileExistsError:
                taken.append(f.get("shown") or target)  # appeared meanwhile: not replaced
            except OSError:
                if not os.path.lexists(target):
                    os.replace(staged, target)
                    continue
            os.unlink(staged)
        else:
            os.replace(staged, target)
    dirs = {os.path.dirname(f["target"]) for f in journal["files"]}
    for d in dirs:
        _fsync_dir(Path(d))
    manifest = journal.get("manifest")
    if manifest:
        _step("manifest")
        _write_manifest(manifest, journal)
    _step("remove the staging folder")
    _rmtree_staging(staging)
    return taken


def _write_manifest(path: str, journal: dict[str, Any]) -> None:
    d = os.path.dirname(path)
    names = {}
    for f in journal["files"]:
        rel = os.path.relpath(f["target"], d)
        names[rel] = f["sha256"]
    doc = {
        "piezoid": "output-set",
        "schema": 1,
        "build": journal["build"],
        "files": names,
    }
    tmp = Path(d) / marked_tmp_name(os.path.basename(path))
    _write_file(tmp, (json.dumps(doc, indent=2) + "\n").encode())
    os.replace(tmp, path)
    # older manifests of this directory no longer describe the files this set replaced
    for p in Path(d).glob(f"{MANIFEST_PREFIX}*.json"):
        if str(p) == path:
            continue
        try:
            old = json.loads(p.read_text())
            kept = {k: v for k, v in old.get("files", {}).items() if k not in names}
        except (OSError, ValueError, AttributeError):
            continue
        if not kept:
            p.unlink(missing_ok=True)
        elif kept != old.get("files"):
            old["files"] = kept
            tmp = Path(d) / marked_tmp_name(p.name)
            _write_file(tmp, (json.dumps(old, indent=2) + "\n").encode())
            os.replace(tmp, p)


# ---------------------------------------------------------------- recovery


def recover(directory: str | Path) -> list[str]:
    """Finish or undo what interrupted piezoid runs left in ``directory``.

    A staging folder whose writer is gone is rolled forward when it holds a journal (each
    staged file is checked against the journal's SHA-256 first) and removed otherwise;
    a marked temporary file whose writer is gone is removed. Returns what was done, one
    line each. Files without piezoid's marker are never touched; a directory that
    cannot be listed or changed is left as it is.
    """
    d = Path(directory) if str(directory) else Path(".")
    done: list[str] = []
    try:
        names = os.listdir(d)
    except OSError:
        return done
    for name in names:
        p = d / name
        if _is_stage_dir(name) and p.is_dir() and not p.is_symlink():
            done += _recover_stage(p)
        elif _is_marked_tmp(name) and p.is_file() and not p.is_symlink():
            fd = _try_lock(p)
            if fd is None:
                continue
            try:
                p.unlink()
                done.append(f"removed the temporary file {p} of an interrupted run")
            except OSError:
                pass
            finally:
                os.close(fd)
    return done


def _recover_stage(p: Path) -> list[str]:
    marker = p / _MARKER
    try:
        doc = json.loads(marker.read_text())
    except (OSError, ValueError):
        return []
    if not isinstance(doc, dict) or doc.get("piezoid") != "staging":
        return []
    if doc.get("token") != p.name[len(STAGE_PREFIX) :]:
        return []
    fd = _try_lock(marker)
    if fd is None:
        return []  # its writer is still running
    try:
        journal_path = p / _JOURNAL
        journal = None
        if journal_path.is_file():
            try:
                journal = json.loads(journal_path.read_text())
            except ValueError:
                journal = None
        if journal is not None:
            for f in journal["files"]:
                if os.path.exists(f["staged"]) and _sha(f["staged"]) != f["sha256"]:
                    raise OSError(f"{f['staged']}: does not match its journal")
            _roll_forward(p, journal)
            return [f"finished publishing the outputs of an interrupted run ({p.name})"]
        for entry in p.glob("*.entry"):
            try:
                staged = json.loads(entry.read_text())["staged"]
            except (OSError, ValueError, KeyError):
                continue
            if not staged.startswith(str(p)) and _is_marked_tmp(os.path.basename(staged)):
                Path(staged).unlink(missing_ok=True)
        _rmtree_staging(p)
        return [f"removed the unfinished outputs of an interrupted run ({p.name})"]
    except OSError:
        return []
    finally:
        os.close(fd)


# ---------------------------------------------------------------- context

_ACTIVE: ContextVar[OutputSet | None] = ContextVar("piezoid_output_set", default=None)


def active_set() -> OutputSet | None:
    """The output set being staged in this context, if any."""
    return _ACTIVE.get()


def staged_path(path: str | Path) -> str:
    """Where to read ``path`` from: its staged new content in a running set, else itself."""
    s = _ACTIVE.get()
    if s is not None:
        staged = s.staged(path)
        if staged is not None:
            return staged
    return os.fspath(path)


def will_exist(path: str | Path) -> bool:
    """True when ``path`` exists or is staged in the running set."""
    s = _ACTIVE.get()
    return (s is not None and s.staged(path) is not None) or os.path.exists(path)


@contextmanager
def outside_set() -> Iterator[None]:
    """Write files directly inside the block, even within a running set (scratch work whose
    files are read back, as ``piezoid batch`` does in a temporary folder)."""
    token = _ACTIVE.set(None)
    try:
        yield
    finally:
        _ACTIVE.reset(token)


def in_set() -> bool:
    """True when files written now are staged in an output set."""
    return _ACTIVE.get() is not None


@contextmanager
def output_set(members: Iterable[str | Path] = ()) -> Iterator[OutputSet]:
    """Stage every file written inside the block and publish them together at its end.

    Inside a running set this joins it (``members`` are added to its declared members).
    On an exception the staged files are removed, except for a
    :class:`~piezoid.errors.PiezoidError` whose ``keeps_outputs`` is true.
    """
    outer = _ACTIVE.get()
    if outer is not None:
        outer.declared += [os.path.abspath(os.fspath(m)) for m in members]
        yield outer
        return
    s = OutputSet(declared=[os.path.abspath(os.fspath(m)) for m in members])
    token = _ACTIVE.set(s)
    try:
        yield s
    except BaseException as exc:
        if getattr(exc, "keeps_outputs", False) and os.getpid() == s.owner:
            s.commit()
            _ACTIVE.reset(token)
            token = None
            for fn in s.after_publish:
                fn()
        elif os.getpid() == s.owner:
            s.abort()
        raise
    else:
        if os.getpid() == s.owner:
            s.commit()
            _ACTIVE.reset(token)
            token = None
            for fn in s.after_publish:
                fn()
    finally:
        if token is not None:
            _ACTIVE.reset(token)


# ---------------------------------------------------------------- signals


@contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT and SIGTERM wait until the moves after the commit point are done."""
    import threading

    if threading.current_thread() is not threading.main_thread() or not hasattr(
        signal, "pthread_sigmask"
    ):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived: unwinds like Ctrl-C so the staged files are removed."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


@contextmanager
def interruptions() -> Iterator[None]:
    """Within the block SIGTERM (what ``timeout`` and CI send) is handled like SIGINT."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, _frame: Any) -> None:
        raise Interrupted(signum)

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


# ---------------------------------------------------------------- readers


def check_set(docs: Iterable[tuple[str | Path, Any]]) -> None:
    """Refuse artifacts read together that are members of one set but of different builds.

    Each member of a multi-file set records ``build.id`` and the names of its
    siblings (``build.files``). Two files read together where one lists the other (in
    the same directory) must carry the same id; a file without a ``build`` record
    (written by hand, or by an older piezoid) is a set of its own and always loads.

    Raises
    ------
    ArtifactError
        Naming the file that does not belong.
    """
    items = []
    for path, doc in docs:
        rec = doc.get("build") if isinstance(doc, dict) else None
        ok = isinstance(rec, dict) and isinstance(rec.get("id"), str)
        files = rec.get("files") if ok else None
        items.append(
            (
                Path(path),
                rec["id"] if ok else None,
                set(files) if isinstance(files, list) else set(),
            )
        )
    for pa, ida, files in items:
        if ida is None:
            continue
        da = os.path.realpath(pa.parent)
        for pb, idb, _ in items:
            if pb == pa or pb.name not in files or os.path.realpath(pb.parent) != da:
                continue
            if idb != ida:
                what = f"build {idb}" if idb else "no build id"
                raise ArtifactError(
                    f"{pb}: not from the run that wrote {pa.name} (that run, build {ida}, "
                    f"also wrote {pb.name}; this file has {what}): a mixed set, e.g. "
                    "from an interrupted or partly failed run; write them again together"
                )


_RECOVERED: set[str] = set()


def recover_once(path: str | Path) -> None:
    """:func:`recover` the directory of an input, once per process (readers call this)."""
    d = os.path.dirname(os.path.abspath(os.fspath(path)))
    if d in _RECOVERED:
        return
    _RECOVERED.add(d)
    recover(d)
