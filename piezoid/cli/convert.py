"""``piezoid convert``: a checked log rewritten under piezoid's own column names."""

from __future__ import annotations

import click

from piezoid.cli.options import check_outputs, log_options, output_option, read_log_from_options


@click.command("convert")
@click.argument("path", type=click.Path(dir_okay=False))
@log_options
@output_option()
def convert_cmd(path: str, output: str, overwrite: bool, **opts: object) -> None:
    """Read a log with any supported layout and write it as t_s, u_*, y_* CSV.

    Instrument exports and MATLAB .mat logs are read as everywhere else; an FRF (CSV
    or .mat) is written as freq_hz, re, im, mag_db, phase_deg.

    Useful to normalise delimiters and column names, to add a time column to a
    log sampled at --fs, or (with --allow-jitter) to resample onto a uniform grid.
    """
    check_outputs(output, overwrite=overwrite, inputs=[path])
    from piezoid import api

    made = api.convert(path, read=lambda p: read_log_from_options(p, opts))
    made.save(output)
    s = made.summary
    if s["kind"] == "frf":
        click.echo(f"wrote {output}: FRF, {s['points']} points")
    else:
        click.echo(f"wrote {output}: {s['n']} samples at {s['fs_hz']:.6g} Hz")
