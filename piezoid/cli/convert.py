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
    from piezoid.plant.frfio import is_frf_file

    if is_frf_file(path):
        from piezoid.plant.frfio import read_frf, write_frf

        frf = read_frf(path)
        write_frf(output, frf, comments=[f"converted by piezoid from {path}"])
        click.echo(f"wrote {output}: FRF, {frf.freq_hz.size} points")
        return
    from piezoid.data import canonical_columns, write_log

    log = read_log_from_options(path, opts)
    cols, fmt = canonical_columns(log)
    note = "resampled onto a uniform grid; " if log.resampled else ""
    write_log(
        output,
        cols,
        fmt,
        comments=[f"converted by piezoid from {log.source}; {note}sha256 {log.sha256}"],
    )
    click.echo(f"wrote {output}: {log.n} samples at {log.fs:.6g} Hz")
