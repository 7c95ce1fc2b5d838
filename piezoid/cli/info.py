"""``piezoid info``: what a log or an artifact holds."""

from __future__ import annotations

from pathlib import Path

import click

from piezoid.cli.options import (
    check_outputs,
    echo_json,
    json_option,
    log_options,
    read_log_from_options,
)


def _is_frf(path: str) -> bool:
    from piezoid.plant.frfio import is_frf_file

    return is_frf_file(path)


def _is_drive(path: str) -> bool:
    from piezoid.excitation.drivefile import is_drive_file

    return is_drive_file(path)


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
    if Path(path).suffix.lower() == ".json":
        from piezoid.artifacts import load_artifact, summarize_artifact

        summary = summarize_artifact(load_artifact(path))
        lines = [
            f"{path}: {summary['kind']} artifact, schema {summary['schema']}, "
            f"piezoid {summary['version']}",
            f"  fields: {', '.join(summary['fields'])}",
        ]
    elif _is_frf(path):
        from piezoid.plant.frfio import frf_summary, read_frf

        summary = {"file": Path(path).name, "kind": "frf", **frf_summary(read_frf(path))}
        lines = [
            f"{path}: frequency response, {summary['points']} points, "
            f"{summary['f_min_hz']:.6g}-{summary['f_max_hz']:.6g} Hz",
            f"  peak magnitude {summary['peak_magnitude']:.6g} "
            f"({summary['peak_magnitude_db']:.4g} dB) at {summary['peak_freq_hz']:.6g} Hz",
        ]
    elif _is_drive(path):
        from piezoid.excitation.drivefile import drive_summary, read_drive

        summary = {"file": Path(path).name, **drive_summary(read_drive(path))}
        chans = ", ".join(summary["channels"]) or "(single)"
        lo, hi = summary["range_v"]
        lines = [
            f"{path}: drive file (piezoid excitation), {summary['n']} samples at "
            f"{summary['fs_hz']:.6g} Hz ({summary['duration_s']:.6g} s), channels {chans}",
            f"  u {lo:.6g} to {hi:.6g} V, max |du/dt| {summary['max_slew_v_per_s']:.6g} V/s"
            + (", stepped sine" if summary["stepped_sine"] else ""),
            "  no measured output: run it on the stage, then fit the log it records",
        ]
    else:
        from piezoid.data import summarize_log

        summary = summarize_log(read_log_from_options(path, opts))
        chans = [c for c in summary["channels"] if c] or ["(single)"]
        lines = [
            f"{path}: {summary['n']} samples at {summary['fs_hz']:.6g} Hz "
            f"({summary['duration_s']:.6g} s), channels {', '.join(chans)}"
            + (", resampled" if summary["resampled"] else ""),
        ]
        for name, s in summary["signals"].items():
            lines.append(
                f"  {name:<16} {s['role']:<7} [{s['unit']}]  min {s['min']:>10.4g}  "
                f"max {s['max']:>10.4g}  mean {s['mean']:>10.4g}  rms(ac) {s['rms_ac']:>9.4g}"
            )
        if summary["stepped_sine_segments"]:
            lines.append(f"  stepped sine: {summary['stepped_sine_segments']} frequencies")
    if output is not None:
        import json

        from piezoid.artifacts import write_atomic

        write_atomic(output, json.dumps(summary, indent=2, allow_nan=False) + "\n")
    if as_json:
        echo_json(summary)
    else:
        click.echo("\n".join(lines))
