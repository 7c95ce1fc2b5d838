"""Every command's help teaches: options described with default and unit, real examples."""

from __future__ import annotations

import shlex
from pathlib import Path

import click
import pytest
from click.testing import CliRunner
from conftest import REPO

from piezoid.cli.examples import EXAMPLES
from piezoid.cli.main import COMMANDS, cli

NUMERIC = (click.types.FloatParamType, click.types.IntParamType)


def _command(name: str) -> click.Command:
    cmd = cli.get_command(click.Context(cli), name)
    assert cmd is not None
    return cmd


def _help(*args: str) -> str:
    r = CliRunner().invoke(cli, [*args, "--help"], terminal_width=100)
    assert r.exit_code == 0, r.output
    return r.output


def test_top_level_help_lists_every_command_in_workflow_order_untruncated():
    text = _help()
    commands = text.split("Commands")[1]
    assert "..." not in commands and "…" not in commands  # click cuts short help with "..."
    listed = [
        line.split()[0]
        for line in commands.splitlines()
        if line[:3].strip() and line.startswith("  ") and not line.startswith("   ")
    ]
    assert listed[: len(COMMANDS)] == list(COMMANDS)
    assert "piezoid pipeline datasets/stack-a" in text


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_option_has_help_default_and_unit(name):
    cmd = _command(name)
    text = _help(name)
    for p in cmd.params:
        if not isinstance(p, click.Option) or p.hidden or p.name == "help":
            continue
        flag = "/".join(p.opts)
        assert p.help and p.help.strip(), f"{name} {flag}: no help text"
        default = p.default
        if not p.is_flag and not p.count and default is not None and not callable(default):
            if "Sentinel" not in repr(default):  # click's UNSET: no default
                assert p.show_default is not False, f"{name} {flag}: default hidden"
        if isinstance(p.type, click.types.FloatParamType) or isinstance(p.type, click.FloatRange):
            # a real number has a unit, [-] when it is a ratio
            assert "[" in p.help, f"{name} {flag}: no unit in {p.help!r}"
    assert "[default: " in text or not any(
        isinstance(p, click.Option) and p.show_default for p in cmd.params
    )


@pytest.mark.parametrize("name", list(COMMANDS))
def test_every_command_help_ends_with_examples(name):
    text = _help(name)
    tail = text.rstrip().split("\n\n")[-1]
    assert "Example" in tail, f"{name}: help does not end with an Examples section"
    assert EXAMPLES[name], name


@pytest.mark.parametrize(("name", "line"), [(n, x) for n, lines in EXAMPLES.items() for x in lines])
def test_examples_parse_with_the_commands_own_options(name, line, tmp_path, monkeypatch):
    """Each example is a valid invocation: its options exist and its dataset files exist."""
    words = shlex.split(line.split("  #")[0].split(" > ")[0])
    assert words[:2] == ["piezoid", name]
    for w in words:
        if w.startswith("datasets/"):
            assert (REPO / w).exists(), f"{name} example names a missing file: {w}"
    # inputs made by an earlier step (plant.json, rdpi.json ...) exist here as empty files
    monkeypatch.chdir(tmp_path)
    for w in words[2:]:
        if w.endswith((".json", ".csv")) and not w.startswith("datasets/"):
            Path(w).write_text("")
    (tmp_path / "datasets").symlink_to(REPO / "datasets")
    cmd = _command(name)
    with cmd.make_context(name, words[2:], parent=click.Context(cli), resilient_parsing=False):
        pass


def test_pipeline_help_names_the_dataset_files_and_plan_json():
    text = _help("pipeline")
    for f in ("ident_multirate.csv", "stepped_sine.csv", "noise.csv", "plan.json"):
        assert f in text, f


def test_validate_help_lists_every_reference_it_runs():
    from piezoid.validate.report import references

    text = _help("validate")
    for key in references(2e-4, 10.0, 50.0, step_accel=1e6):
        assert key in text, key


def test_frf_carries_choices_are_the_design_modules():
    """--frf-carries lists its choices literally (fast --help); they are CARRIES."""
    from piezoid.cli.design_controller import design_controller_cmd
    from piezoid.design.measured import CARRIES

    opt = next(p for p in design_controller_cmd.params if p.name == "frf_carries")
    assert tuple(opt.type.choices) == CARRIES
