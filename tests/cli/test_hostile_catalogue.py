"""Hostile runs: output collisions, races, poor fits, edited artifacts, bad options, absurd data.

Each catalogue entry gives the command line, the exit code and the first stderr line
(a regular expression; ``{d}`` is the run's directory). Every entry runs in a fresh copy
of the fixture files, and every file there is hashed before and after the run: a
failing run may neither create nor change a file, a passing one may only add the
outputs it names.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from piezoid.cli.main import cli

REPO = Path(__file__).resolve().parents[2]

# --------------------------------------------------------------------------- fixtures


def _frf_csv(path: Path, pole: float, f: np.ndarray | None = None) -> None:
    """FRF of 3e9 / ((s + pole)(s^2 + 600 s + 6000^2)), 1 Hz - 2 kHz: not the sample stage."""
    f = np.logspace(0, 3.3, 60) if f is None else f
    s = 2j * np.pi * f
    h = 3e9 / ((s + pole) * (s**2 + 2 * 0.05 * 6000 * s + 6000**2))
    np.savetxt(path, np.c_[f, h.real, h.imag], delimiter=",", header="freq_hz,re,im", comments="")


def _log(path: Path, u: np.ndarray, y: np.ndarray, fs: float, header: str = "t,u,y") -> None:
    t = np.arange(u.size) / fs
    np.savetxt(path, np.c_[t, u, y], delimiter=",", header=header, comments="", fmt="%.10g")


@pytest.fixture(scope="module")
def base(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("hostile")
    runner = CliRunner()

    def run(*args: object) -> None:
        r = runner.invoke(cli, [str(a) for a in args])
        assert r.exit_code == 0, r.output

    run("simulate", "--stage", "stack-a", "--signal", "sine", "--freq", "2", "--duration", "1.5",
        "--fs", "2000", "-o", d / "h.csv")  # fmt: skip
    run("fit-hysteresis", d / "h.csv", "-o", d / "m.json")
    _frf_csv(d / "frf.csv", 800.0)
    run("fit-plant", d / "frf.csv", "-o", d / "p.json")
    run("design-controller", d / "p.json", "--method", "pid", "--ts", "2e-4", "-o", d / "c.json")
    rng = np.random.default_rng(11)
    fs = 1000.0
    n = 4000
    # no usable excitation: the drive varies at the noise level, the output is noise of
    # its own (coherence far below 0.5 at every frequency)
    _log(d / "noexc.csv", 75 + 1e-3 * rng.standard_normal(n), rng.standard_normal(n), fs)
    # a 3-tap FIR response sampled at 1 kHz: no low-order continuous plant explains it
    u = 75 + 20 * rng.standard_normal(n)
    _log(d / "fir.csv", u, np.convolve(u, [0.2, 0.15, 0.05], mode="same"), fs)
    from piezoid.data import read_log

    h = read_log(d / "h.csv")
    u0, y0 = h.u, h.y
    _log(d / "flipped.csv", u0, -y0, 2000.0)
    # absurd magnitudes, after unit conversion
    big_u = u0.copy()
    big_u[2] = 2e6
    _log(d / "bigu.csv", big_u, y0, 2000.0)
    _log(d / "bigy_m.csv", u0, y0 * 0 + 2000.0 + np.arange(y0.size) % 3, 2000.0, "t,u [V],y [m]")
    _log(d / "hugeu.csv", u0 * 1e300, y0, 2000.0)
    (d / "ref.csv").write_text("t,ref\n" + "".join(f"{k / 1000},{5 + k % 7}\n" for k in range(200)))
    text = (d / "h.csv").read_text()
    (d / "twice.csv").write_text(text + text)  # two logs written one after the other
    _frf_csv(d / "frf3.csv", 800.0, np.array([50.0, 400.0, 1500.0]))  # 3 points, 6 parameters
    run("design-controller", d / "p.json", "--method", "rc", "--ts", "2e-4", "-o", d / "c_rc.json")
    _edited_artifacts(d)
    _odd_json(d)
    _drive_files(d)
    return d


def _odd_json(d: Path) -> None:
    """Artifacts whose JSON is legal but not an artifact piezoid can trust."""
    text = (d / "p.json").read_text()
    doc = json.loads(text)
    (d / "j_kind_list.json").write_text(json.dumps({**doc, "piezoid": ["plant-model"]}))
    schema = re.search(r'"schema": \d+', text).group(0)  # whatever the plant's version
    assert schema in text
    (d / "j_bigint.json").write_text(text.replace(schema, schema + "0" * 5000, 1))
    (d / "j_deep.json").write_text(text.rstrip()[:-1] + ', "x": ' + "[" * 100_000 + "]" * 100_000
                                   + "}")  # fmt: skip
    (d / "j_dup.json").write_text(text.replace(schema, schema + ', "schema": 99', 1))
    rc = json.loads((d / "c_rc.json").read_text())
    _edit(d / "c_rc.json", d / "j_rc_n.json", lambda c: c["gains"].update(N=1e300))
    _edit(d / "c_rc.json", d / "j_rc_q.json", lambda c: c["gains"].update(q_order=10**9))
    assert rc["gains"]["q_order"] == 4  # the fixture is the design, not an edited copy
    _edit(d / "p.json", d / "j_delay.json", lambda c: c["tf"].update(delay_s=1e6))
    # a plant with the sample period of the log it would come from, and a PID gone mad
    _edit(d / "p.json", d / "p_dt.json", lambda c: c["provenance"].update(dt_s=2e-4))
    _edit(d / "c.json", d / "c_kp_huge.json", lambda c: c["gains"].update(kp=1e300))


def _drive_files(d: Path) -> None:
    """Drives, logs and controllers of the drives catalogue (Nyquist, kV, starts, units)."""
    t = np.arange(1000) / 5000.0
    kv = 0.075 + 0.05 * np.sin(2 * np.pi * 5 * t)  # 25-125 V, written in kV
    np.savetxt(d / "kv_ok.csv", np.c_[t, kv], delimiter=",", header="t_s,u_kV", comments="")
    kv[4] = 0.2  # 200 V: beyond stack-a's 150 V (read as volts it was 0.2 V, inside)
    np.savetxt(d / "kv.csv", np.c_[t, kv], delimiter=",", header="t_s,u_kV", comments="")
    # a zero operator column: two one-sample spikes make the thresholds reach 67.5 V,
    # which the rate search's large c3, c4 shift out of reach
    tt = np.arange(4000) / 1000.0
    u = 20.0 * np.sin(2 * np.pi * 2 * tt)
    u[1000], u[3000] = 75.0, -75.0
    _log(d / "spikes.csv", u, 0.45 * u + 2.0 * np.sin(2 * np.pi * 2 * tt - 0.3), 1000.0)
    # a stroke in metres under a plain name: read as an assumed um
    tm = np.arange(400) / 1000.0
    um = 75.0 + 50.0 * np.sin(2 * np.pi * 5 * tm)
    _log(d / "metres.csv", um, 0.4e-6 * (um - 75.0), 1000.0)
    c = d / "c.json"

    def multirate_slew(doc):
        doc["method"] = "multirate"
        doc["gains"]["N"] = 4
        doc["extra"]["max_slew_v_per_s"] = 2e4

    _edit(c, d / "c_mr_slew.json", multirate_slew)
    _edit(c, d / "c_slew.json", lambda doc: doc["extra"].update(max_slew_v_per_s=2e4))


def _edit(src: Path, dst: Path, change) -> None:
    doc = json.loads(src.read_text())
    change(doc)
    dst.write_text(json.dumps(doc))


def _edited_artifacts(d: Path) -> None:
    p, c, m = d / "p.json", d / "c.json", d / "m.json"

    def tf(num=None, den=None):
        def f(doc):
            if num is not None:
                doc["tf"]["num"] = num
            if den is not None:
                doc["tf"]["den"] = den

        return f

    _edit(p, d / "p_den_empty.json", tf(den=[]))
    _edit(p, d / "p_den_zero.json", tf(den=[0.0, 0.0, 0.0, 0.0]))
    _edit(p, d / "p_den_lead0.json", tf(den=[0.0, 1400.0, 3.648e7, 2.88e10]))
    _edit(p, d / "p_num_zero.json", tf(num=[0.0, 0.0, 0.0]))
    _edit(p, d / "p_absurd.json", tf(num=[1e200, 0.0, 1.0]))
    _edit(p, d / "p_num_text.json", tf(num=["3e9"]))

    def scale_delta(doc):
        doc["reduced"]["second_order"]["delta"] *= 2

    _edit(p, d / "p_reduced.json", scale_delta)
    _edit(c, d / "c_no_kp.json", lambda doc: doc["gains"].pop("kp"))
    _edit(c, d / "c_ts0.json", lambda doc: doc["discrete"].update(ts=0))

    def pavpf_without_wb(doc):
        doc["method"] = "pavpf"
        doc["gains"] = {"k": 1.0}

    _edit(c, d / "c_pavpf.json", pavpf_without_wb)

    def a0_zero(doc):
        blocks = doc["discrete"]["blocks"]
        name = next(iter(blocks))
        blocks[name]["a"][0] = 0.0

    _edit(c, d / "c_a0.json", a0_zero)

    def w0_negative(doc):
        doc["params"]["weights"][0] = -0.5

    _edit(m, d / "m_w0.json", w0_negative)

    def weights_text(doc):
        doc["params"]["weights"][1] = "big"

    _edit(m, d / "m_text.json", weights_text)
    _edit(m, d / "m_no_thresholds.json", lambda doc: doc["params"].pop("thresholds"))


# --------------------------------------------------------------------------- catalogue

P = r"piezoid: error: "
CATALOGUE: list[dict] = [
    # 1. output collisions: refused before any work, exit 2, with or without --overwrite
    {
        "id": "validate-o-json",
        "argv": "validate --plant p.json --controller c.json -o r.json",
        "exit": 2,
        "first": P + r"-o r\.json: the report is HTML; name an \.html file.*",
    },
    {
        "id": "validate-report-json-is-plant",
        "argv": "validate --plant p.json --controller c.json -o p.html --overwrite",
        "exit": 2,
        "first": P
        + r"output .*p\.json is the input file .*p\.json; refusing to replace an input.*",
    },
    {
        "id": "fit-hysteresis-plot-is-output",
        "argv": "fit-hysteresis h.csv -o m2.json --plot m2.json",
        "exit": 2,
        "first": P + r"output .*m2\.json is the same file as output .*m2\.json.*",
    },
    {
        "id": "fit-hysteresis-plot-is-inverse",
        "argv": "fit-hysteresis h.csv --direction both -o m2.json --plot m2.inverse.json",
        "exit": 2,
        "first": P + r"output .*m2\.inverse\.json is the same file as output .*",
    },
    {
        "id": "fit-hysteresis-output-is-log",
        "argv": "fit-hysteresis h.csv -o h.csv --overwrite",
        "exit": 2,
        "first": P + r"output .*h\.csv is the input file .*",
    },
    {
        "id": "fit-hysteresis-output-is-validate-log",
        "argv": "fit-hysteresis h.csv --validate flipped.csv -o ./sub/../flipped.csv --overwrite",
        "exit": 2,
        "first": P + r"output .*flipped\.csv is the input file .*",
    },
    {
        "id": "fit-plant-frf-out-is-output",
        "argv": "fit-plant frf.csv -o f.json --frf-out f.json",
        "exit": 2,
        "first": P + r"output .*f\.json is the same file as output .*f\.json.*",
    },
    {
        "id": "fit-plant-output-is-input",
        "argv": "fit-plant frf.csv -o frf.csv --overwrite",
        "exit": 2,
        "first": P + r"output .*frf\.csv is the input file .*",
    },
    {
        "id": "predict-output-is-model",
        "argv": "predict m.json h.csv -o m.json --overwrite",
        "exit": 2,
        "first": P + r"output .*m\.json is the input file .*",
    },
    {
        "id": "convert-onto-itself",
        "argv": "convert h.csv -o h.csv --overwrite",
        "exit": 2,
        "first": P + r"output .*h\.csv is the input file .*",
    },
    {
        "id": "info-onto-itself",
        "argv": "info m.json -o m.json --overwrite",
        "exit": 2,
        "first": P + r"output .*m\.json is the input file .*",
    },
    {
        "id": "compensate-output-is-reference",
        "argv": "compensate m.json ref.csv -o ref.csv --overwrite",
        "exit": 2,
        "first": P + r"output .*ref\.csv is the input file .*",
    },
    {
        "id": "design-output-is-plant",
        "argv": "design-controller p.json --ts 2e-4 -o p.json --overwrite",
        "exit": 2,
        "first": P + r"output .*p\.json is the input file .*",
    },
    {
        "id": "output-directory-missing",
        "argv": "convert h.csv -o nowhere/x.csv",
        "exit": 1,
        "first": P + r"nowhere/x\.csv: directory nowhere does not exist",
    },
    # 3. fits that explain nothing fail, exit 1, no artifact
    {
        "id": "fit-plant-no-excitation",
        "argv": "fit-plant noexc.csv --method broadband -o q.json",
        "exit": 1,
        "first": P + r".*noexc\.csv: no usable excitation: coherence below 0\.5 at 9\d % of "
        r"the frequencies \(median 0\.\d+\); .*nothing written \(--accept-poor-fit keeps it\)",
    },
    {
        "id": "fit-plant-explains-too-little",
        "argv": "fit-plant fir.csv --method broadband -o q.json",
        "exit": 1,
        "first": P + r".*fir\.csv: the fit explains too little: relative error 0\.\d+ > 0\.5.*",
    },
    {
        "id": "fit-hysteresis-sign-flipped",
        "argv": "fit-hysteresis flipped.csv -o q.json",
        "exit": 1,
        "first": P + r"flipped\.csv: forward pi: the fit explains too little: "
        r"training R² -?\d.* < 0\.5 .*",
    },
    {
        "id": "fit-hysteresis-1e302-volt",
        "argv": "fit-hysteresis hugeu.csv -o q.json",
        "exit": 1,
        "first": P + r"hugeu\.csv: row 2: column 'u': drive 1\.5e\+297 V is beyond physical sense "
        r"\(\|u\| > 1e\+06 V\)",
    },
    # 5. drives a stage should never get, starts that jolt, units nobody stated
    {
        "id": "excitation-freq-at-nyquist",
        "argv": "excitation --signal sine --freq 4999 -o q.csv",
        "exit": 2,
        "first": P + r"sine: --freq 4999 Hz is at or above the Nyquist frequency fs/2 = 2500 Hz "
        r"\(--fs 5000\); sampled, it would alias to another frequency\. .*",
    },
    {
        "id": "excitation-freq-1e9",
        "argv": "excitation --signal triangle --freq 1e9 -o q.csv",
        "exit": 2,
        "first": P + r"triangle: --freq 1e\+09 Hz is at or above the Nyquist frequency .*",
    },
    {
        "id": "simulate-burst-above-nyquist",
        "argv": "simulate --signal bursts --freqs 2,3000 -o q.csv",
        "exit": 2,
        "first": P + r"bursts: --freqs 3000 Hz is at or above the Nyquist frequency fs/2 = "
        r"2500 Hz .*",
    },
    {
        "id": "simulate-stepped-sine-above-nyquist-low-fs",
        "argv": "simulate --signal stepped-sine --freqs 10,600 --fs 1000 -o q.csv",
        "exit": 2,
        "first": P + r"stepped-sine: --freqs 600 Hz is at or above the Nyquist frequency "
        r"fs/2 = 500 Hz \(--fs 1000\).*",
    },
    {
        "id": "simulate-kv-drive-beyond-the-amplifier",
        "argv": "simulate --drive kv.csv -o q.csv",
        "exit": 1,
        "first": P + r"kv\.csv: row 5: column 'u_kV' is 200 V, outside the amplifier range 0 to "
        r"150 V of stage stack-a \(1 samples outside\)",
    },
    {
        "id": "export-c-float-kp-1e300",
        "argv": "export-c c_kp_huge.json --float -o ctl",
        "exit": 1,
        "first": P + r"c_kp_huge\.json: PID_KP is 1e\+300, beyond the largest float "
        r"\(3\.40282e\+38\); it does not fit single precision: export without --float",
    },
    {
        "id": "export-c-multirate-under-a-slew-limit",
        "argv": "export-c c_mr_slew.json -o ctl",
        "exit": 1,
        "first": P + r"c_mr_slew\.json: a slew limit is not implemented for multirate "
        r"controllers \(the feedforward steps between feedback samples are not slew-limited\)",
    },
    # 4. artifacts checked for meaning
    {
        "id": "plant-den-empty",
        "argv": "info p_den_empty.json",
        "exit": 1,
        "first": P + r"p_den_empty\.json: tf\.den is empty",
    },
    {
        "id": "plant-den-all-zero",
        "argv": "design-controller p_den_zero.json --ts 2e-4 -o q.json",
        "exit": 1,
        "first": P + r"p_den_zero\.json: tf\.den is all zero",
    },
    {
        "id": "plant-den-zero-leading",
        "argv": "validate --plant p_den_lead0.json --controller c.json -o q.html",
        "exit": 1,
        "first": P + r"p_den_lead0\.json: tf\.den\[0\] is 0: the leading denominator .*",
    },
    {
        "id": "plant-num-all-zero",
        "argv": "info p_num_zero.json",
        "exit": 1,
        "first": P + r"p_num_zero\.json: tf\.num is all zero: the plant has no gain",
    },
    {
        "id": "plant-absurd-coefficient",
        "argv": "info p_absurd.json",
        "exit": 1,
        "first": P + r"p_absurd\.json: tf\.num\[0\] = 1e\+200 is absurd .*",
    },
    {
        "id": "plant-coefficient-text",
        "argv": "info p_num_text.json",
        "exit": 1,
        "first": P + r"p_num_text\.json: tf\.num\[0\] must be a number, got '3e9'",
    },
    {
        "id": "plant-reduction-disagrees",
        "argv": "design-controller p_reduced.json --method pvpf --ts 2e-4 -o q.json",
        "exit": 1,
        "first": P + r"p_reduced\.json: reduced\.second_order\.delta = .* disagrees with tf .*",
    },
    {
        "id": "controller-missing-gain",
        "argv": "validate --plant p.json --controller c_no_kp.json -o q.html",
        "exit": 1,
        "first": P + r"c_no_kp\.json: a pid controller needs gains\.kp, it is missing",
    },
    {
        "id": "controller-pavpf-without-omega-b",
        "argv": "validate --plant p.json --controller c_pavpf.json -o q.html",
        "exit": 1,
        "first": P + r"c_pavpf\.json: a pavpf controller needs gains\.omega_b, it is missing",
    },
    {
        "id": "controller-a0-zero",
        "argv": "info c_a0.json",
        "exit": 1,
        "first": P + r"c_a0\.json: discrete\.blocks\.\w+\.a\[0\] is 0: the difference equation .*",
    },
    {
        "id": "controller-ts-zero",
        "argv": "info c_ts0.json",
        "exit": 1,
        "first": P + r"c_ts0\.json: discrete\.ts must be a positive sample period \[s\], got 0",
    },
    {
        "id": "hysteresis-not-invertible",
        "argv": "predict m_w0.json h.csv -o q.csv",
        "exit": 1,
        "first": P + r"m_w0\.json: not invertible: w0 = -0\.5 must be > 0",
    },
    {
        "id": "hysteresis-weight-text",
        "argv": "compensate m_text.json ref.csv -o q.csv",
        "exit": 1,
        "first": P + r"m_text\.json: PI parameters are incomplete or malformed: .*",
    },
    {
        "id": "hysteresis-missing-thresholds",
        "argv": "info m_no_thresholds.json",
        "exit": 1,
        "first": P + r"m_no_thresholds\.json: PI parameters are incomplete or malformed: .*",
    },
    # 6. option values checked before data are read, exit 2
    {
        "id": "nb-negative",
        "argv": "fit-plant fir.csv --nb -1 -o q.json",
        "exit": 2,
        "first": P + r"--nb must be >= 0, got -1",
    },
    {
        "id": "na-below-nb",
        "argv": "fit-plant fir.csv --nb 4 --na 2 -o q.json",
        "exit": 2,
        "first": P + r"--nb 4 exceeds --na 2: the fit needs a proper model \(nb <= na\)",
    },
    {
        "id": "tol-zero",
        "argv": "fit-plant fir.csv --tol 0 -o q.json",
        "exit": 2,
        "first": P + r"--tol must be > 0, got 0",
    },
    {
        "id": "tol-negative",
        "argv": "fit-plant fir.csv --tol -1e-3 -o q.json",
        "exit": 2,
        "first": P + r"--tol must be > 0, got -0\.001",
    },
    {
        "id": "vmin-above-vmax",
        "argv": "compensate m.json ref.csv --vmin 150 --vmax 0 -o q.csv",
        "exit": 2,
        "first": P + r"--vmin 150 must be below --vmax 0",
    },
    {
        "id": "vmin-equals-vmax",
        "argv": "design-controller p.json --ts 2e-4 --vmin 10 --vmax 10 -o q.json",
        "exit": 2,
        "first": P + r"--vmin 10 must be below --vmax 10",
    },
    {
        "id": "band-reversed",
        "argv": "fit-plant fir.csv --band 50:5 -o q.json",
        "exit": 2,
        "first": P + r"--band: END must exceed START, got '50:5' \(an empty range\)",
    },
    {
        "id": "band-not-a-range",
        "argv": ["fit-plant", "fir.csv", "--band", "", "-o", "q.json"],
        "exit": 2,
        "first": P + r"--band: expected START:END, got ''",
    },
    {
        "id": "band-above-nyquist",
        "argv": "fit-plant fir.csv --band 600:900 -o q.json",
        "exit": 2,
        "first": P + r"--band 600:900 Hz is empty: it starts at or above the Nyquist "
        r"frequency 500 Hz of the log",
    },
    {
        "id": "unknown-unit-option",
        "argv": ["fit-hysteresis", "h.csv", "--output-col", "y [furlong]", "-o", "q.json"],
        "exit": 2,
        "first": P + r"--output-col 'y \[furlong\]': unknown displacement unit 'furlong'; .*",
    },
    {
        "id": "operators-zero",
        "argv": "fit-hysteresis h.csv --operators 0 -o q.json",
        "exit": 2,
        "first": P + r"--operators must be > 0, got 0",
    },
    # 6b. option ranges: checked while the command line is parsed, before any file is read
    *[
        {
            "id": f"seed-negative-{argv.split()[0]}",
            "argv": argv + " --seed -1",
            "exit": 2,
            "first": P + r"--seed must be >= 0 and <= 4294967295, got -1",
        }
        for argv in (
            "simulate -o q.csv",
            "excitation -o q.csv",
            "fit-hysteresis h.csv -o q.json",
            "compare-hysteresis h.csv",
            "fit-plant frf.csv -o q.json",
            "compensate m.json ref.csv -o q.csv",
            "validate --plant p.json --controller c.json -o q.html",
        )
    ],
    {
        "id": "ts-10-seconds",
        "argv": "design-controller p.json --ts 10 -o q.json",
        "exit": 2,
        "first": P + r"--ts must be >= 1e-06 and <= 0\.02 s, got 10",
    },
    {
        "id": "ts-1e-12",
        "argv": "design-controller p.json --ts 1e-12 -o q.json",
        "exit": 2,
        "first": P + r"--ts must be >= 1e-06 and <= 0\.02 s, got 1e-12",
    },
    {
        "id": "rc-period-1e6",
        "argv": "design-controller p.json --method rc --ts 2e-4 --period 1e6 -o q.json",
        "exit": 2,
        "first": P + r"--period 1e\+06 s at Ts 0\.0002 s is N = 5e\+09 samples of "
        r"repetitive-control memory; at most 1e\+06 .*",
    },
    {
        "id": "simulate-duration-1e7",
        "argv": "simulate --duration 1e7 -o q.csv",
        "exit": 2,
        "first": P + r"--duration 1e\+07 s at 5000 Hz is 5e\+10 samples, 400 GB as float64; "
        r"piezoid holds at most 5e\+07 samples \(400 MB\) in one signal",
    },
    {
        "id": "simulate-fs-1e12",
        "argv": "simulate --fs 1e12 -o q.csv",
        "exit": 2,
        "first": P + r"--fs must be > 0 and <= 1e\+07 Hz, got 1e12",
    },
    {
        "id": "stepped-sine-100000-frequencies",
        "argv": "simulate --signal stepped-sine --n 100000 -o q.csv",
        "exit": 2,
        "first": P + r"a stepped sine over 100000 frequencies at 5000 Hz is 5\.82e\+08 samples, "
        r"4\.66 GB as float64; .*",
    },
    {
        "id": "excitation-duration-huge",
        "argv": "excitation --signal noise --duration 1e5 --fs 2000 -o q.csv",
        "exit": 2,
        "first": P + r"--duration 100000 s at 2000 Hz is 2e\+08 samples, 1\.6 GB as float64; .*",
    },
    {
        "id": "smooth-1e9",
        "argv": "fit-hysteresis h.csv --model rdpi --smooth 1e9 -o q.json",
        "exit": 2,
        "first": P + r"--smooth must be >= 0 and <= 100000 samples, got 1e9",
    },
    {
        "id": "validate-noise-negative",
        "argv": "validate --plant p.json --controller c.json --noise -1 -o q.html",
        "exit": 2,
        "first": P + r"--noise must be >= 0 um, got -1",
    },
    {
        "id": "validate-noise-nan",
        "argv": "validate --plant p.json --controller c.json --noise nan -o q.html",
        "exit": 2,
        "first": P + r"--noise must be >= 0 um, got nan",
    },
    {
        "id": "validate-settle-band-negative",
        "argv": "validate --plant p.json --controller c.json --settle-band -1 -o q.html",
        "exit": 2,
        "first": P + r"--settle-band must be > 0 um, got -1",
    },
    # 6c. few-point FRFs: a fit needs as many independent frequencies as parameters, and
    # no pole far above the highest measured one
    {
        "id": "fit-plant-3-point-frf",
        "argv": "fit-plant frf3.csv -o q.json",
        "exit": 2,
        "first": P + r"3 independent frequency points \(50-1500 Hz\) for 6 parameters "
        r"\(nb=2, na=3\): the fit would only interpolate them; .*",
    },
    {
        "id": "fit-plant-sine-1hz-3-points",
        "argv": f"fit-plant {REPO}/datasets/stack-a/sine_1hz.csv -o q.json",
        "exit": 2,
        "first": P + r"3 independent frequency points \(2-6 Hz\) for 6 parameters .*",
    },
    {
        "id": "fit-plant-minor-loops-fast-pole",
        "argv": f"fit-plant {REPO}/datasets/stack-a/minor_loops.csv -o q.json",
        "exit": 1,
        "first": P + r"fitted pole at 3\.8\de\+23 Hz, above 10 x the highest measured frequency "
        r"5\.333 Hz: the data do not determine it .*pass --allow-fast-poles\)",
    },
    {
        "id": "fit-plant-delay-auto-needs-one-more-point",
        "argv": "fit-plant frf3.csv --nb 0 --na 2 --delay auto -o q.json",
        "exit": 2,
        "first": P + r"3 independent frequency points \(50-1500 Hz\) for 4 parameters "
        r"\(nb=0, na=2 and a fitted delay\).*",
    },
    # 6d. odd JSON and artifact fields out of range: refused naming the key or field, exit 2
    {
        "id": "json-kind-is-a-list",
        "argv": "info j_kind_list.json",
        "exit": 2,
        "first": P + r"j_kind_list\.json: field 'piezoid' must be a kind string "
        r"\(hysteresis-model, plant-model, controller, report\), got list",
    },
    {
        "id": "json-5000-digit-integer",
        "argv": "design-controller j_bigint.json --ts 2e-4 -o q.json",
        "exit": 2,
        "first": P + r"j_bigint\.json: an integer of 5001 digits \(more than 30: .*",
    },
    {
        "id": "json-100000-deep",
        "argv": "info j_deep.json",
        "exit": 2,
        "first": P + r"j_deep\.json: nested deeper than 100 levels",
    },
    {
        "id": "json-duplicate-key",
        "argv": "info j_dup.json",
        "exit": 2,
        "first": P + r"j_dup\.json: duplicate key 'schema' in one object",
    },
    {
        "id": "rc-gain-n-1e300",
        "argv": "validate --plant p.json --controller j_rc_n.json -o q.html",
        "exit": 2,
        "first": P + r"j_rc_n\.json: gains\.N \(rc controller\) must be an integer 4\.\.1e\+06, "
        r"got 1e\+300",
    },
    {
        "id": "rc-q-order-1e9",
        "argv": "export-c j_rc_q.json -o q.c",
        "exit": 2,
        "first": P + r"j_rc_q\.json: gains\.q_order \(rc controller\) must be an integer 0\.\.64, "
        r"got 1000000000",
    },
    {
        "id": "plant-delay-1e6",
        "argv": "validate --plant j_delay.json --controller c.json -o q.html",
        "exit": 2,
        "first": P + r"j_delay\.json: tf\.delay_s must be a dead time of 0\.\.1 s, got 1000000\.0",
    },
    # 7. numbers beyond physical sense
    {
        "id": "drive-beyond-1e6-volt",
        "argv": "fit-hysteresis bigu.csv -o q.json",
        "exit": 1,
        "first": P + r"bigu\.csv: row 3: column 'u': drive 2e\+06 V is beyond physical sense .*",
    },
    {
        "id": "displacement-in-metres",
        "argv": "info bigy_m.csv",
        "exit": 1,
        "first": P + r"bigy_m\.csv: row 1: column 'y \[m\]': displacement 2e\+09 um is beyond "
        r"physical sense \(\|y\| > 1e\+09 um\)",
    },
    {
        "id": "info-huge-drive-no-inf",
        "argv": "info hugeu.csv",
        "exit": 1,
        "first": P + r"hugeu\.csv: row 2: column 'u': drive 1\.5e\+297 V is beyond "
        r"physical sense .*",
    },
]


# issue 23 (io): outputs that are not files, logs written one after another; the classes
# that need a real process (pipes, FIFOs, /dev/full, SIGTERM, a kill between the files of
# a set) are in test_hostile_io.py
CATALOGUE += [
    {
        "id": "convert-to-dev-null",
        "argv": "convert h.csv -o /dev/null --overwrite",
        "exit": 2,
        "first": P + r"/dev/null: is a character device, not a regular file; refusing to "
        r"replace it \(with or without --overwrite\)",
    },
    {
        "id": "info-json-to-dev-null",
        "argv": "info m.json -o /dev/null --overwrite",
        "exit": 2,
        "first": P + r"/dev/null: is a character device, not a regular file; .*",
    },
    {
        "id": "plot-to-directory",
        "argv": "fit-hysteresis h.csv -o q.json --plot sub --overwrite",
        "exit": 2,
        "first": r"Usage: .* fit-hysteresis \[OPTIONS\] LOG",  # click's own check, exit 2
    },
    {
        "id": "concatenated-log-info",
        "argv": "info twice.csv",
        "exit": 1,
        "first": P + r"twice\.csv: line 3008: the header line 't_s,u_V,y_um' again after data "
        r"rows: two logs written one after the other\? pass --concatenated to read them as one "
        r"log, or split the file",
    },
    {
        "id": "concatenated-log-fit",
        "argv": "fit-hysteresis twice.csv -o q.json",
        "exit": 1,
        "first": P + r"twice\.csv: line 3008: the header line 't_s,u_V,y_um' again .*",
    },
    {
        "id": "concatenated-log-convert",
        "argv": "convert twice.csv -o q.csv",
        "exit": 1,
        "first": P + r"twice\.csv: line 3008: the header line 't_s,u_V,y_um' again .*",
    },
]


def _hashes(d: Path) -> dict[str, str]:
    return {
        str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(d.rglob("*"))
        if p.is_file()
    }


def _argv(case: dict) -> list[str]:
    argv = case["argv"]
    return argv.split() if isinstance(argv, str) else list(argv)


@pytest.fixture
def workdir(base, tmp_path, monkeypatch) -> Path:
    d = tmp_path / "w"
    shutil.copytree(base, d)
    (d / "sub").mkdir()
    monkeypatch.chdir(d)
    return d


def test_catalogue_is_large_and_unique():
    ids = [c["id"] for c in CATALOGUE]
    assert len(ids) == len(set(ids)) and len(ids) >= 40


@pytest.mark.parametrize("case", CATALOGUE, ids=[c["id"] for c in CATALOGUE])
def test_hostile_run(case, workdir):
    before = _hashes(workdir)
    r = CliRunner().invoke(cli, _argv(case))
    lines = r.stderr.splitlines()
    assert r.exit_code == case["exit"], r.output
    assert lines, "no message on stderr"
    assert re.fullmatch(case["first"].replace("{d}", re.escape(str(workdir))), lines[0]), lines[0]
    assert "Traceback" not in r.output and "internal error" not in r.output
    assert "Warning" not in r.stderr  # no raw numpy/scipy warning class names
    # nothing written, nothing changed, not even with --overwrite
    assert _hashes(workdir) == before


# --------------------------------------------------------------------------- empty validations

#: Validations that run but mean nothing: exit 3, the report written with its reason.
VERDICTS: list[dict] = [
    {
        "id": "validate-without-controller",
        "argv": "validate --plant p_dt.json -o v.html",
        "exit": 3,
        "first": P + r"acceptance criteria failed: controller given: FAIL \(no feedback "
        r"controller: nothing closed a loop to validate; .*",
    },
    {
        "id": "validate-kp-1e300",
        "argv": "validate --plant p_dt.json --controller c_kp_huge.json -o v.html",
        "exit": 3,
        "first": P + r"acceptance criteria failed: tracking error below the reference's RMS about "
        r"its mean: FAIL \(step: best 'pid' RMSE [\d.]+ um >= [\d.]+ um; .*",
    },
    {
        "id": "validate-noise-1e9",
        "argv": "validate --plant p_dt.json --controller c.json --noise 1e9 -o v.html",
        "exit": 3,
        "first": P + r"acceptance criteria failed: (tracking error below the reference's RMS "
        r"about its mean|every loop bounded): FAIL .*",
    },
]


# --------------------------------------------------------------------------- accepted, with a word

#: Runs that succeed and must say something (or, for a bumpless start, write it): exit
#: code, first stderr line (None: nothing on stderr), the files they add and a text each
#: must contain.
ACCEPTED: list[dict] = [
    {
        "id": "rdpi-zero-operator-column",
        "argv": "fit-hysteresis spikes.csv --model rdpi -o q.json",
        "exit": 0,
        "first": r"warning: spikes\.csv: forward rdpi: 7 of 10 operators never moved on this log "
        r"\(thresholds 22\.5, 30, .*\): their weights are not identified and set to 0; .*",
        "adds": {"q.json": "operators never moved on this log"},
    },
    {
        "id": "unit-assumed-looks-like-metres",
        "argv": "info metres.csv",
        "exit": 0,
        "first": r"warning: metres\.csv: column 'y' has no unit and is read as µm \(assumed\), "
        r"but its span 4e-05 looks like metres \(40 µm if it is\); pass --output-unit m .*",
        "stdout": "[um, assumed]",
        "adds": {},
    },
    {
        "id": "kv-drive-read-in-volts",
        "argv": "simulate --drive kv_ok.csv -o q.csv",
        "exit": 0,
        "first": None,
        "adds": {"q.csv": "\n0.000000,75.0000,"},  # 0.075 kV is 75 V, not 0.075 V
    },
    {
        "id": "export-c-bumpless-reset",
        "argv": "export-c c.json -o ctl",
        "exit": 0,
        "first": None,
        "adds": {
            "ctl/piezoid_ctl.h": "void piezoid_ctl_reset(piezoid_ctl_state *s, double y_um, "
            "double u_v);",
            "ctl/piezoid_ctl.c": "s->bl_target = u_v;",
        },
    },
    {
        "id": "export-c-slew-limited-rails",
        "argv": "export-c c_slew.json -o ctl",
        "exit": 0,
        "first": None,
        "adds": {"ctl/piezoid_ctl.h": "moves by at most 20000.0 V/s", "ctl/piezoid_ctl.c": ""},
    },
]


@pytest.mark.parametrize("case", VERDICTS, ids=[c["id"] for c in VERDICTS])
def test_empty_validation_fails_with_its_reason(case, workdir):
    before = _hashes(workdir)
    r = CliRunner().invoke(cli, _argv(case))
    assert r.exit_code == case["exit"], r.output
    errors = [ln for ln in r.stderr.splitlines() if ln.startswith("piezoid: error: ")]
    assert errors and re.fullmatch(case["first"], errors[0]), r.stderr
    assert "Traceback" not in r.output and "internal error" not in r.output
    s = json.loads((workdir / "v.json").read_text())["summary"]
    assert s["pass"] is False and any("FAIL" in c for c in s["criteria"])
    # never "none (no loop was bounded)" beside "every loop bounded: yes"
    best = next(v for k, v in s["items"].items() if k.startswith("best configuration"))
    assert not (str(best).startswith("none") and s["items"]["every loop bounded"] is True)
    html = (workdir / "v.html").read_text()
    assert "acceptance: FAIL" in html
    after = _hashes(workdir)
    added = ("v.html", "v.json")  # and the manifest of the pair (.piezoid-set-<build>.json)
    assert {
        k: v for k, v in after.items() if k not in added and not k.startswith(".piezoid-set-")
    } == before


def test_coarse_grid_warns_of_the_under_resolved_resonance(workdir):
    """50 log points over 5-1500 Hz: stack-a's 207 Hz resonance gets a warning with its count."""
    r = CliRunner().invoke(cli, ["simulate", "--signal", "stepped-sine", "--grid", "log",
                                 "--band", "5:1500", "--n", "50", "--low", "60", "--high", "90",
                                 "-o", "coarse.csv"])  # fmt: skip
    assert r.exit_code == 0, r.output
    r = CliRunner().invoke(cli, ["fit-plant", "coarse.csv", "-o", "coarse.json"])
    assert r.exit_code == 0, r.output
    first = r.stderr.splitlines()[0]
    assert re.fullmatch(
        r"note: resonance at 20\d\.\d Hz \(zeta 0\.0\d+\) is under-resolved: [01] measured "
        r"points? in its half-power band .* \(at least 3 needed\); .*",
        first,
    ), first
    doc = json.loads((workdir / "coarse.json").read_text())
    assert any("under-resolved" in w for w in doc["warnings"])


@pytest.mark.parametrize("case", ACCEPTED, ids=[c["id"] for c in ACCEPTED])
def test_accepted_hostile_run(case, workdir):
    before = _hashes(workdir)
    r = CliRunner().invoke(cli, _argv(case))
    assert r.exit_code == case["exit"], r.output
    lines = r.stderr.splitlines()
    if case["first"] is None:
        assert not lines, r.stderr
    else:
        assert lines and re.fullmatch(case["first"], lines[0]), lines
    assert "Traceback" not in r.output and "internal error" not in r.output
    if "stdout" in case:
        assert case["stdout"] in r.stdout, r.stdout
    after = _hashes(workdir)
    assert {k: v for k, v in after.items() if k in before} == before  # nothing changed
    # only these added, beside the manifest a multi-file output set publishes with its files
    added = {k for k in set(after) - set(before) if not Path(k).name.startswith(".piezoid-set-")}
    assert sorted(added) == sorted(case["adds"])
    for path, text in case["adds"].items():
        assert text in (workdir / path).read_text(), path


# --------------------------------------------------------------------------- accepted poor fits


@pytest.mark.parametrize(
    ("argv", "reason"),
    [
        ("fit-plant fir.csv --method broadband --accept-poor-fit -o q.json", "relative error"),
        ("fit-hysteresis flipped.csv --accept-poor-fit -o q.json", "training R²"),
    ],
)
def test_accept_poor_fit_writes_the_reason(workdir, argv, reason):
    before = _hashes(workdir)
    r = CliRunner().invoke(cli, argv.split())
    assert r.exit_code == 0, r.output
    doc = json.loads((workdir / "q.json").read_text())
    assert any(reason in w for w in doc["warnings"]), doc["warnings"]
    after = _hashes(workdir)
    assert {k: v for k, v in after.items() if k != "q.json"} == before


def test_good_fits_have_no_poor_fit_warning(base):
    # the fixture's 955 Hz resonance (zeta 0.05) falls between its 60 log-spaced points:
    # that is said (it is under-resolved), but it is no poor-fit warning
    warnings = json.loads((base / "p.json").read_text())["warnings"]
    assert [w for w in warnings if "under-resolved" not in w] == []
    assert len(warnings) == 1 and "1 measured point in its half-power band" in warnings[0]
    assert json.loads((base / "m.json").read_text())["warnings"] == []


# --------------------------------------------------------------------------- races, directories


def test_file_appearing_during_the_run_is_not_replaced(workdir, monkeypatch):
    """Two runs to one new path: the one that finishes second exits 1, the first file stays."""
    import piezoid.cli.outputs as outputs

    real_plan = outputs.plan_outputs

    def plan_then_race(*args, **kwargs):
        planned = real_plan(*args, **kwargs)
        (workdir / "race.csv").write_text("the other run's result\n")  # after the check
        return planned

    monkeypatch.setattr(outputs, "plan_outputs", plan_then_race)
    r = CliRunner().invoke(cli, ["convert", "h.csv", "-o", "race.csv"])
    assert r.exit_code == 1, r.output
    assert re.fullmatch(
        r"piezoid: error: race\.csv: now exists \(created while this command ran\); not "
        r"replaced, pass --overwrite to replace it",
        r.stderr.splitlines()[0],
    )
    assert (workdir / "race.csv").read_text() == "the other run's result\n"
    assert not [p for p in workdir.iterdir() if p.name.endswith(".tmp")]


def test_overwrite_replaces_a_file_appearing_during_the_run(workdir, monkeypatch):
    import piezoid.cli.outputs as outputs

    real_plan = outputs.plan_outputs

    def plan_then_race(*args, **kwargs):
        planned = real_plan(*args, **kwargs)
        (workdir / "race.csv").write_text("other\n")
        return planned

    monkeypatch.setattr(outputs, "plan_outputs", plan_then_race)
    r = CliRunner().invoke(cli, ["convert", "h.csv", "-o", "race.csv", "--overwrite"])
    assert r.exit_code == 0, r.output
    assert (workdir / "race.csv").read_text().startswith("#")


def test_concurrent_processes_one_wins(workdir):
    """Two real processes racing for one new name: never both succeed silently."""
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    cmd = [sys.executable, "-m", "piezoid", "convert", "h.csv", "-o", "both.csv"]
    procs = [
        subprocess.Popen(cmd, cwd=workdir, env=env, stderr=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    errs = [p.communicate(timeout=120)[1] for p in procs]
    results = [(p.returncode, err) for p, err in zip(procs, errs, strict=True)]
    codes = sorted(c for c, _ in results)
    assert codes[0] == 0 and codes[1] == 1, results
    loser = next(err for c, err in results if c == 1)
    assert "both.csv: exists" in loser or "both.csv: now exists" in loser


def test_unwritable_directory_is_found_before_the_work(workdir, monkeypatch):
    ro = workdir / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    if os.geteuid() == 0:  # root writes anywhere: make the access check say what a user sees
        real_access = os.access
        monkeypatch.setattr(
            "piezoid.cli.outputs.os.access",
            lambda p, mode: False if Path(p) == Path("ro") else real_access(p, mode),
        )
    called = []
    monkeypatch.setattr(
        "piezoid.hysteresis.fitting.fit_log", lambda *a, **k: called.append(1) or 1 / 0
    )
    r = CliRunner().invoke(cli, ["fit-hysteresis", "h.csv", "-o", "ro/m.json"])
    ro.chmod(0o755)
    assert r.exit_code == 1, r.output
    assert r.stderr.splitlines()[0] == "piezoid: error: ro/m.json: directory ro is not writable"
    assert not called


def test_band_checked_before_the_frf_estimate(workdir, monkeypatch):
    called = []
    monkeypatch.setattr(
        "piezoid.plant.identify.frf_from_log", lambda *a, **k: called.append(1) or 1 / 0
    )
    r = CliRunner().invoke(cli, ["fit-plant", "fir.csv", "--band", "600:", "-o", "q.json"])
    assert r.exit_code == 2 and not called, r.output


def test_pipeline_creates_no_directory_for_bad_inputs(tmp_path):
    empty = tmp_path / "dataset"
    empty.mkdir()
    out = tmp_path / "out" / "deeper"
    for dataset in (empty, tmp_path / "missing"):
        r = CliRunner().invoke(cli, ["pipeline", str(dataset), "-o", str(out)])
        assert r.exit_code == 1, r.output
        assert r.stderr.startswith("piezoid: error: ")
        assert not (tmp_path / "out").exists()


# --------------------------------------------------------------------------- validation verdict


def test_unbounded_loop_fails_validation(workdir, monkeypatch):
    import piezoid.validate.report as report

    real = report.run_validation

    def one_loop_diverges(*args, **kwargs):
        val = real(*args, **kwargs)
        for runs in val.runs.values():
            for m in runs.values():
                m["bounded"] = False
        return val

    monkeypatch.setattr(report, "run_validation", one_loop_diverges)
    r = CliRunner().invoke(cli, ["validate", "--plant", "p.json", "--controller", "c.json",
                                 "-o", "r.html"])  # fmt: skip
    assert r.exit_code == 3, r.output
    assert r.stderr.splitlines()[-1].startswith(
        "piezoid: error: acceptance criteria failed: every loop bounded: FAIL (unbounded: "
    )
    s = json.loads((workdir / "r.json").read_text())["summary"]
    assert s["pass"] is False
    assert s["items"]["best configuration (triangle 5 Hz)"] == "none (no loop was bounded)"
    assert "no acceptance criteria given" not in s["criteria"]


def test_bounded_validation_without_criteria_passes():
    from piezoid.checks import unbounded_verdict

    runs = {"step": {"pid": {"bounded": True}}, "sine": {"pid": {"bounded": True}}}
    assert unbounded_verdict(True, ["no acceptance criteria given"], runs) == (
        True,
        ["no acceptance criteria given"],
    )
    runs["sine"]["ff"] = {"bounded": False}
    ok, lines = unbounded_verdict(True, ["rmse: pass"], runs)
    assert not ok and lines == ["rmse: pass", "every loop bounded: FAIL (unbounded: ff)"]


# --------------------------------------------------------------------------- warnings


def test_numpy_warnings_become_piezoid_warnings(workdir, monkeypatch):
    import piezoid.data as data

    real = data.summarize_log

    def noisy(log):
        np.log(np.zeros(3))  # divide by zero -> RuntimeWarning
        return real(log)

    monkeypatch.setattr(data, "summarize_log", noisy)
    r = CliRunner().invoke(cli, ["info", "h.csv"])
    assert r.exit_code == 0, r.output
    assert r.stderr.splitlines() == [
        "piezoid: warning: numerical problem: divide by zero encountered in log; "
        "results computed through it may be inaccurate"
    ]
    assert "RuntimeWarning" not in r.output


# --------------------------------------------------------------------------- hand-edited artifacts

_CONSUMERS = {
    "m.json": (["compensate", "X.json", "ref.csv", "-o", "out.csv"], ("params", "fit", "units")),
    "p.json": (
        ["design-controller", "X.json", "--method", "pid", "--ts", "2e-4", "-o", "out.json"],
        ("provenance", "tf", "reduced"),
    ),
    "c.json": (
        ["validate", "--plant", "p.json", "--controller", "X.json", "-o", "out.html"],
        ("gains", "discrete", "extra"),
    ),
}


@pytest.mark.parametrize("source", sorted(_CONSUMERS))
def test_hand_edited_artifacts_never_give_an_internal_error(workdir, source):
    """A field deleted or replaced by a string, null or a list: a one-line error, never a bug."""
    argv, fields = _CONSUMERS[source]
    base_doc = json.loads((workdir / source).read_text())
    for field in fields:
        for value in (KeyError, "x", None, []):
            doc = json.loads(json.dumps(base_doc))
            if value is KeyError:
                doc.pop(field)
            else:
                doc[field] = value
            (workdir / "X.json").write_text(json.dumps(doc))
            r = CliRunner().invoke(cli, argv)
            what = f"{source} {field}={value!r}"
            assert "internal error" not in r.output and "Traceback" not in r.output, what
            if r.exit_code == 0:  # an optional field (e.g. a controller's extra) may go
                assert value is KeyError, (what, r.output)
                for out in workdir.glob("out.*"):
                    out.unlink()
                continue
            assert r.exit_code == 1, (what, r.output)
            assert r.stderr.startswith("piezoid: error: X.json: "), (what, r.stderr)
            assert not list(workdir.glob("out.*")), what
