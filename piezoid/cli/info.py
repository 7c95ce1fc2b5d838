"""``piezoid info``: what a log or an artifact holds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import click

from piezoid.cli.options import (
    check_outputs,
    echo_json,
    json_option,
    log_options,
    read_log_from_options,
)


@click.command("info")
@click.argument("path", type=click.Path(dir_okay=False))
@log_options
@json_option
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Also write the JSON here.")
@click.option("--overwrite", is_flag=True, help="Replace the output file if it exists.")
def info_cmd(path: str, as_json: bool, output: str | None, overwrite: bool, **opts: object) -> None:
    """Summarise a log (CSV, instrument export or .mat), an FRF or an artifact (JSON).

    For a drive file written by ``piezoid excitation``: samples, rate, voltage range
    and largest slew. For a log: samples, sample rate, duration, channels and the range of every
    signal. For an FRF (freq_hz|w_rad_s, re, im; or a .mat with a frequency vector and
    a response): points, band, peak magnitude and its frequency. For an artifact: kind,
    schema, version and provenance.
    """
    check_outputs(output, overwrite=overwrite, inputs=[path])
    from piezoid import api

    summary = api.info(path, read=lambda p: read_log_from_options(p, opts))
    if output is not None:
        import json

        from piezoid.artifacts import write_atomic

        write_atomic(output, json.dumps(summary, indent=2, allow_nan=False) + "\n")
    if as_json:
        echo_json(summary)
    else:
        click.echo("\n".join(_lines(path, summary)))


def _lines(path: str, summary: dict[str, Any]) -> list[str]:
    """The printed summary of what :func:`piezoid.api.info` found."""
    if Path(path).suffix.lower() == ".json":
        return [
            f"{path}: {summary['kind']} artifact, schema {summary['schema']}, "
            f"piezoid {summary['version']}",
            f"  fields: {', '.join(summary['fields'])}",
        ]
    if summary.get("kind") == "frf":
        return [
            f"{path}: frequency response, {summary['points']} points, "
            f"{summary['f_min_hz']:.6g}-{summary['f_max_hz']:.6g} Hz",
            f"  peak magnitude {summary['peak_magnitude']:.6g} "
            f"({summary['peak_magnitude_db']:.4g} dB) at {summary['peak_freq_hz']:.6g} Hz",
        ]
    if summary.get("kind") == "drive":
        chans = ", ".join(summary["channels"]) or "(single)"
        lo, hi = summary["range_v"]
        return [
            f"{path}: drive file (piezoid excitation), {summary['n']} samples at "
            f"{summary['fs_hz']:.6g} Hz ({summary['duration_s']:.6g} s), channels {chans}",
            f"  u {lo:.6g} to {hi:.6g} V, max |du/dt| {summary['max_slew_v_per_s']:.6g} V/s"
            + (", stepped sine" if summary["stepped_sine"] else ""),
            "  no measured output: run it on the stage, then fit the log it records",
        ]
    chans = [c for c in summary["channels"] if c] or ["(single)"]
    lines = [
        f"{path}: {summary['n']} samples at {summary['fs_hz']:.6g} Hz "
        f"({summary['duration_s']:.6g} s), channels {', '.join(chans)}"
        + (", resampled" if summary["resampled"] else ""),
    ]
    for name, s in summary["signals"].items():
        unit = f"{s['unit']}, assumed" if s.get("unit_assumed") else s["unit"]
        lines.append(
            f"  {name:<16} {s['role']:<7} [{unit}]  min {s['min']:>10.4g}  "
            f"max {s['max']:>10.4g}  mean {s['mean']:>10.4g}  rms(ac) {s['rms_ac']:>9.4g}"
        )
    if summary["stepped_sine_segments"]:
        lines.append(f"  stepped sine: {summary['stepped_sine_segments']} frequencies")
    return lines
