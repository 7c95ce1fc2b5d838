"""The ``piezoid`` command group.

Commands are imported only when they run (or when ``--help`` lists them), and a
command module imports its numeric dependencies inside the command function, so
``piezoid --help`` stays fast.
"""

from __future__ import annotations

import importlib
import sys
import traceback
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import click

from piezoid import __version__
from piezoid.errors import PiezoidError

#: command name -> (module under piezoid.cli, function name), in workflow order (the order
#: ``piezoid --help`` lists them)
COMMANDS: dict[str, tuple[str, str]] = {
    "simulate": ("simulate", "simulate_cmd"),
    "excitation": ("excitation", "excitation_cmd"),
    "info": ("info", "info_cmd"),
    "convert": ("convert", "convert_cmd"),
    "fit-hysteresis": ("fit_hysteresis", "fit_hysteresis_cmd"),
    "compare-hysteresis": ("compare_hysteresis", "compare_hysteresis_cmd"),
    "predict": ("predict", "predict_cmd"),
    "compensate": ("compensate", "compensate_cmd"),
    "fit-plant": ("fit_plant", "fit_plant_cmd"),
    "design-controller": ("design_controller", "design_controller_cmd"),
    "validate": ("validate", "validate_cmd"),
    "pipeline": ("pipeline", "pipeline_cmd"),
    "batch": ("batch", "batch_cmd"),
    "history": ("history", "history_cmd"),
    "check": ("check", "check_cmd"),
    "fleet": ("fleet", "fleet_cmd"),
    "export-c": ("export_c", "export_c_cmd"),
}


class CommandFailed(click.ClickException):
    """A library error shown as one line, with the error's own exit code."""

    def __init__(self, message: str, exit_code: int, keeps_outputs: bool = False) -> None:
        super().__init__(message)
        self.exit_code = exit_code
        #: Publish the outputs staged before the error (see :mod:`piezoid.publish`).
        self.keeps_outputs = keeps_outputs

    def show(self, file: Any = None) -> None:
        click.echo(f"piezoid: error: {self.format_message()}", err=True)


class LazyGroup(click.Group):
    """A group that imports a command's module only when the command is needed."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        if cmd_name not in COMMANDS:
            return None
        from piezoid.cli.examples import epilog

        module, attr = COMMANDS[cmd_name]
        cmd = getattr(importlib.import_module(f"piezoid.cli.{module}"), attr)
        cmd.epilog = cmd.epilog or epilog(cmd_name)
        return cmd

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """Every command with its whole first sentence (click would cut it at 45 characters)."""
        rows = []
        for name in self.list_commands(ctx):
            cmd = self.get_command(ctx, name)
            if cmd is not None and not cmd.hidden:
                rows.append((name, cmd.get_short_help_str(limit=10_000)))
        if rows:
            with formatter.section("Commands (in the order of a workflow)"):
                formatter.write_dl(rows)

    def invoke(self, ctx: click.Context) -> Any:
        from piezoid.artifacts import reset_no_replace
        from piezoid.publish import Interrupted, interruptions

        reset_no_replace()
        failed = True
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                with interruptions(), _published(ctx):
                    result = self._invoke_reporting(ctx)
                    _flush_stdout()
                failed = False
                return result
            except _StdoutClosed:
                failed = False
                _quiet_stdout()
                raise click.exceptions.Exit(EXIT_PIPE) from None
            except KeyboardInterrupt as exc:
                name = exc.args[0] if isinstance(exc, Interrupted) else "SIGINT"
                raise CommandFailed(
                    f"interrupted ({name}); outputs not yet published were removed",
                    EXIT_INTERRUPTED,
                ) from None
            finally:
                reset_no_replace()
                _report_warnings(ctx, caught, failed)

    def _invoke_reporting(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except (click.ClickException, click.exceptions.Exit, click.Abort):
            raise
        except PiezoidError as exc:
            if ctx.obj and ctx.obj.get("verbose", 0) > 0:
                traceback.print_exc(file=sys.stderr)
            raise CommandFailed(str(exc), exc.exit_code, exc.keeps_outputs) from exc
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:  # a bug: keep the line short, -v shows where
            if isinstance(exc, OSError) and _is_stdout_error(exc):
                _stdout_failed(exc)
            if ctx.obj and ctx.obj.get("verbose", 0) > 0:
                traceback.print_exc(file=sys.stderr)
                raise CommandFailed(f"internal error: {type(exc).__name__}: {exc}", 1) from exc
            raise CommandFailed(
                f"internal error: {type(exc).__name__}: {exc} (run with -v for the traceback)", 1
            ) from exc


@contextmanager
def _published(ctx: click.Context) -> Iterator[None]:
    """The command's outputs as one set; an error publishing them is reported as one line."""
    from piezoid.publish import output_set

    try:
        with output_set():
            yield
    except PiezoidError as exc:  # raised by the publication itself
        if ctx.obj and ctx.obj.get("verbose", 0) > 0:
            traceback.print_exc(file=sys.stderr)
        raise CommandFailed(str(exc), exc.exit_code) from exc


#: Exit code when the reader of stdout went away (``| head -1``): what a shell reports
#: for a Unix tool ended by SIGPIPE (128 + 13). Nothing is printed.
EXIT_PIPE = 141
#: Exit code after SIGINT or SIGTERM (128 + SIGINT), the same for both.
EXIT_INTERRUPTED = 130


class _StdoutClosed(Exception):
    """stdout's reader went away (EPIPE): the command ends quietly."""

    keeps_outputs = True  # the command's files were complete before it printed


def _is_stdout_error(exc: OSError) -> bool:
    """Whether an OSError came from writing stdout (EPIPE or a full device behind it)."""
    import errno

    if isinstance(exc, BrokenPipeError):
        return True
    # piezoid's own file writes raise ArtifactError naming the file; a bare OSError of
    # a full or failing device without a file name comes from writing stdout
    full = (errno.ENOSPC, errno.EIO, errno.EDQUOT, errno.EFBIG)
    return exc.errno in full and getattr(exc, "filename", None) is None


def _stdout_failed(exc: OSError) -> Any:
    if isinstance(exc, BrokenPipeError):
        raise _StdoutClosed() from None
    _quiet_stdout()
    raise CommandFailed(
        f"stdout: cannot write the results ({exc.strerror or exc})", 1, keeps_outputs=True
    ) from None


def _flush_stdout() -> None:
    """Flush stdout inside the command, so a closed pipe or a full disk is reported."""
    try:
        sys.stdout.flush()
    except OSError as exc:
        _stdout_failed(exc)


def _quiet_stdout() -> None:
    """Point stdout at /dev/null so the interpreter's last flush does not fail again."""
    import os

    try:
        fd = sys.stdout.fileno()
    except (OSError, ValueError, AttributeError):
        return  # not a real file (tests)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, fd)
    os.close(devnull)


_SILENT = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


def _report_warnings(
    ctx: click.Context, caught: list[warnings.WarningMessage], failed: bool
) -> None:
    """NumPy/SciPy/library warnings as piezoid warnings: one line per distinct message.

    After a failure the error line says what matters; the numerical warnings behind it
    are shown only with -v. With -q they are not shown.
    """
    verbose = (ctx.obj or {}).get("verbose", 0)
    if verbose < 0 or (failed and verbose < 1):
        return
    counts: dict[str, int] = {}
    for w in caught:
        if issubclass(w.category, _SILENT):
            continue
        text = str(w.message).splitlines()[0] if str(w.message) else w.category.__name__
        numerical = issubclass(w.category, RuntimeWarning)
        msg = f"numerical problem: {text}" if numerical else text
        counts[msg] = counts.get(msg, 0) + 1
    for msg, n in counts.items():
        more = f" ({n} times)" if n > 1 else ""
        tail = "; results computed through it may be inaccurate" if "numerical" in msg else ""
        click.echo(f"piezoid: warning: {msg}{more}{tail}", err=True)


@click.group(
    cls=LazyGroup,
    context_settings={"help_option_names": ["-h", "--help"], "show_default": True},
    epilog="\b\nStart here (from the repository root):\n"
    "  piezoid pipeline datasets/stack-a -o out    # logs in, report out/report.html\n"
    "  piezoid COMMAND --help                      # options, defaults, units, examples",
)
@click.version_option(__version__, "--version", prog_name="piezoid")
@click.option(
    "-v",
    "--verbose",
    count=True,
    show_default=False,
    help="More detail on stderr; -v shows tracebacks.",
)
@click.option(
    "-q", "--quiet", count=True, show_default=False, help="Less detail on stderr, no progress."
)
@click.pass_context
def cli(ctx: click.Context, verbose: int, quiet: int) -> None:
    """Hysteresis models, plant fits and controllers for piezo actuators, from CSV logs.

    Results go to stdout (--json for one JSON document), messages and progress to
    stderr (progress when stderr is a terminal; --progress/--no-progress on the long
    commands, -q turns it off). Exit codes: 0 ok, 1 data/fit/I-O error, 2 usage
    error, 3 acceptance criteria failed, 130 interrupted (SIGINT or SIGTERM; nothing
    half-written is left), 141 stdout closed by its reader (| head), quietly, as a Unix
    tool ends on SIGPIPE.
    """
    ctx.ensure_object(dict)
    ctx.obj["verbose"] = verbose - quiet


def main() -> None:
    """Console-script entry point (BLAS threads sized first: see piezoid._blas)."""
    from piezoid._blas import configure_threads

    configure_threads()
    cli(prog_name="piezoid")
