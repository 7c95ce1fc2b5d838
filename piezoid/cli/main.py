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

    def __init__(self, message: str, exit_code: int) -> None:
        super().__init__(message)
        self.exit_code = exit_code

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

        reset_no_replace()
        failed = True
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                result = self._invoke_reporting(ctx)
                failed = False
                return result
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
            raise CommandFailed(str(exc), exc.exit_code) from exc
        except (KeyboardInterrupt, SystemExit):
            raise
        except Exception as exc:  # a bug: keep the line short, -v shows where
            if ctx.obj and ctx.obj.get("verbose", 0) > 0:
                traceback.print_exc(file=sys.stderr)
                raise CommandFailed(f"internal error: {type(exc).__name__}: {exc}", 1) from exc
            raise CommandFailed(
                f"internal error: {type(exc).__name__}: {exc} (run with -v for the traceback)", 1
            ) from exc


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
    error, 3 acceptance criteria failed.
    """
    ctx.ensure_object(dict)
    ctx.obj["verbose"] = verbose - quiet


def main() -> None:
    """Console-script entry point."""
    cli(prog_name="piezoid")
