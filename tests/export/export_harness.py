"""Helpers of the C-export tests: artifacts with our own numbers, a driver, the compiler.

The driver reads commands on stdin, one per line, and prints one number per ``C`` or
``F`` line with 17 significant digits:

    R a y u    reset axis a at the measured position y [um] and the present drive u [V]
    C a r y    piezoid_ctl_step of axis a with reference r and measurement y [um]
    F a r      piezoid_ff_step of axis a (multirate) with reference r [um]
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from piezoid.artifacts import make_artifact
from piezoid.export import CExport

CFLAGS = ["-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror"]


def compiler() -> str:
    """The system C compiler, or skip the test with the reason."""
    for name in ("cc", "gcc", "clang"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no system C compiler (cc, gcc or clang) on PATH: the C export is not compiled")
    raise AssertionError  # unreachable


def hysteresis_doc(model: str, direction: str, params: dict[str, Any], dt: float) -> dict:
    """A hysteresis-model artifact around given parameters, identified at period ``dt`` [s]."""
    body = {
        "model": model,
        "direction": direction,
        "params": params,
        "metrics": {"train": {}, "validation": []},
    }
    return make_artifact("hysteresis-model", body, provenance={"dt_s": dt, "channels": [""]})


def hysteresis_models(dt: float) -> dict[str, dict]:
    """One invertible model of every kind, with numbers unlike the stack-a fits."""
    from piezoid.hysteresis.creep import CreepBank
    from piezoid.hysteresis.mpi import MPIModel
    from piezoid.hysteresis.pi import PIModel
    from piezoid.hysteresis.rdpi import RDPIModel
    from piezoid.hysteresis.tdnn import TDNNModel

    pi = PIModel(
        thresholds=7.5 * np.arange(10),
        weights=np.array([0.22, 0.12, 0.05, 0.06, 0.03, 0.04, 0.02, 0.03, 0.01, 0.015]),
        initial_state=np.zeros(10),
        output_offset=0.3,
    )
    play = PIModel(
        thresholds=6.0 * np.arange(12),
        weights=np.array([0.2, 0.1, 0.06, 0.04, 0.05, 0.02, 0.03, 0.02, 0.01, 0.01, 0.0, 0.02]),
        initial_state=np.zeros(12),
        output_offset=-0.4,
    )
    mpi = MPIModel(
        play, 6.0 * np.arange(8), np.array([1.0, 0.8, 0.75, 0.7, 0.72, 0.66, 0.6, 0.5]), -0.05
    )
    rdpi = RDPIModel(
        c0=-1.5,
        c1=-2e-5,
        c2=3.0,
        d=np.array([-0.9, -0.2, -0.1, -0.08, -0.05, -0.02, 0.0, -0.01, 0.0, -0.04]),
        c3=1.1e-4,
        c4=7e-5,
        thresholds=3.6 * np.arange(10),
        initial_state=np.zeros(10),
        direction="inverse",
        # creep lags of the reference, with the inverse's sign (they take the drift out)
        creep=CreepBank(np.array([0.005, 0.05]), np.array([-0.08, -0.15])),
        # µm/s: above the reference's sines (~2400 µm/s), below its steps and the fast
        # ripple of its ramp (~5700 µm/s), so the clamp acts
        max_rate=3000.0,
    )
    # PI and modified PI with creep (forward lags of the drive, nonnegative weights)
    creep = CreepBank(np.array([0.004, 0.04]), np.array([0.01, 0.025]))
    pi_creep = PIModel(
        pi.thresholds, pi.weights, pi.initial_state, 1.2, pi.output_offset, creep=creep
    )
    play_creep = PIModel(
        play.thresholds, play.weights, play.initial_state, 0.0, play.output_offset, creep=creep
    )
    mpi_creep = MPIModel(play_creep, mpi.dz_thresholds, mpi.dz_slopes, mpi.output_min)
    rng = np.random.default_rng(7)
    delays, mem, hidden = 4, 3, 6
    tdnn = TDNNModel(
        w1=rng.normal(0, 0.6, (hidden, delays + 1 + mem)),
        b1=rng.normal(0, 0.3, hidden),
        w2=rng.normal(0, 0.5, hidden),
        b2=0.1,
        delays=delays,
        x_range=(-0.5, 80.0),
        y_range=(0.0, 150.0),
        memory_thresholds=np.array([0.0, 0.3, 0.6]),
    )
    return {
        # as fit-hysteresis stores a PI model: with its analytic inverse for reference
        "pi": hysteresis_doc(
            "pi", "forward", {**pi.to_params(), "inverse": pi.inverse().to_params()}, dt
        ),
        "mpi": hysteresis_doc("mpi", "forward", mpi.to_params(), dt),
        "pi_creep": hysteresis_doc("pi", "forward", pi_creep.to_params(), dt),
        "mpi_creep": hysteresis_doc("mpi", "forward", mpi_creep.to_params(), dt),
        "rdpi": hysteresis_doc("rdpi", "inverse", rdpi.to_params(), dt),
        "tdnn": hysteresis_doc("tdnn", "inverse", tdnn.to_params(), dt),
    }


def reference_and_measurement(n: int, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """A reference [um] with sines, steps beyond the stroke, negative values and ramps, and a
    measurement that lags it with noise and offsets (the errors change sign often)."""
    rng = np.random.default_rng(seed)
    k = np.arange(n)
    r = 35.0 + 30.0 * np.sin(2 * np.pi * k / 400.0)
    r[n // 4 : n // 4 + n // 10] = 95.0  # above the stroke: saturates high
    r[n // 2 : n // 2 + n // 10] = -12.0  # negative: saturates low, sign change
    seg = slice(3 * n // 4, n)
    r[seg] = np.linspace(-5.0, 70.0, n - 3 * n // 4) + 8.0 * np.sin(k[seg] / 7.0)
    y = np.roll(r, 3) * 0.97 + rng.normal(0.0, 0.4, n)
    y[n // 3 : n // 3 + 50] += 25.0  # a disturbance
    y[:3] = 0.0
    return r, y


def build(exports: list[CExport], directory: Path, name: str) -> Path:
    """Write the exports and a driver for them into ``directory``; compile; the executable."""
    cc = compiler()
    directory.mkdir(parents=True, exist_ok=True)
    for e in exports:
        (directory / e.header_name).write_text(e.header)
        (directory / e.source_name).write_text(e.source)
    real = "float" if "float " + exports[0].prefix + "_ctl_step" in exports[0].header else "double"
    inc = "".join(f'#include "{e.header_name}"\n' for e in exports)
    states = "".join(f"    static {e.prefix}_ctl_state s{i};\n" for i, e in enumerate(exports))
    cases = []
    for i, e in enumerate(exports):
        pre = e.prefix
        ff = (
            f"            else if (op == 'F')\n"
            f'                printf("%.17g\\n", (double){pre}_ff_step(&s{i}, ({real})r));\n'
            if e.multirate
            else ""
        )
        cases.append(
            f"        case {i}:\n"
            f"            if (op == 'R') {e.prefix}_ctl_reset(&s{i}, ({real})r, ({real})y);\n"
            f"            else if (op == 'C')\n"
            f'                printf("%.17g\\n",\n'
            f"                       (double){pre}_ctl_step(&s{i}, ({real})r, ({real})y));\n"
            f"{ff}"
            f"            break;\n"
        )
    driver = (
        "#include <stdio.h>\n"
        + inc
        + "int main(void)\n{\n    char line[256];\n"
        + states
        + "    while (fgets(line, sizeof line, stdin)) {\n"
        "        char op = 0;\n        int a = -1;\n        double r = 0, y = 0;\n"
        '        if (sscanf(line, " %c %d %lf %lf", &op, &a, &r, &y) < 2) return 2;\n'
        "        switch (a) {\n" + "".join(cases) + "        default: return 3;\n        }\n"
        "    }\n    return 0;\n}\n"
    )
    (directory / "driver.c").write_text(driver)
    exe = directory / name
    srcs = [str(directory / e.source_name) for e in exports]
    proc = subprocess.run(
        [cc, *CFLAGS, "-O1", "-o", str(exe), str(directory / "driver.c"), *srcs, "-lm"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    return exe


def run(exe: Path, commands: str) -> np.ndarray:
    """Feed the driver its commands; the numbers it printed."""
    proc = subprocess.run(
        [str(exe)], input=commands, capture_output=True, text=True, check=False, timeout=60
    )
    assert proc.returncode == 0, proc.stderr
    return np.array(proc.stdout.split(), dtype=float)
