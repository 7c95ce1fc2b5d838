"""Worked examples shown at the end of each command's help (on datasets/).

Run from the repository's root; each line is a complete command. tests/cli/test_help.py
parses every one with the command's own options, so an example cannot go stale.
"""

from __future__ import annotations

#: command -> example command lines.
EXAMPLES: dict[str, tuple[str, ...]] = {
    "simulate": (
        "piezoid simulate --stage stack-a --signal sine --freq 10 --duration 2 -o sine_10hz.csv",
        "piezoid simulate --stage stack-a --signal stepped-sine --grid li2019 -o stepped.csv",
    ),
    "excitation": (
        "piezoid excitation --plan identification -o bench_plan",
        "piezoid excitation --signal triangle --freq 5 --duration 2 -o triangle_5hz.csv",
    ),
    "info": (
        "piezoid info datasets/stack-a/sine_10hz.csv",
        "piezoid info datasets/stack-a/stepped_sine.csv --json",
    ),
    "convert": ("piezoid convert datasets/stack-a/steps.csv -o steps_tuy.csv",),
    "fit-hysteresis": (
        "piezoid fit-hysteresis datasets/stack-a/ident_multirate.csv --model rdpi "
        "--direction both -o rdpi.json --validate datasets/stack-a/sine_100hz.csv",
        "piezoid fit-hysteresis datasets/stack-a/ident_two_tone.csv --model pi --bootstrap 200 "
        "-o pi.json",
    ),
    "compare-hysteresis": (
        "piezoid compare-hysteresis datasets/stack-a/ident_multirate.csv --models pi,mpi,rdpi "
        "--validate datasets/stack-a/sine_50hz.csv",
    ),
    "predict": (
        "piezoid predict rdpi.json datasets/stack-a/sine_10hz.csv -o predicted.csv",
        "piezoid predict rdpi.json datasets/stack-a/sine_10hz.csv "
        "--history datasets/stack-a/sine_5hz.csv -o predicted.csv",
    ),
    "compensate": (
        "piezoid compensate rdpi.inverse.json my_reference.csv -o drive.csv --stage stack-a",
    ),
    "fit-plant": (
        "piezoid fit-plant datasets/stack-a/stepped_sine.csv --nb 2 --na 3 -o plant.json "
        "--plot bode.png",
        "piezoid fit-plant datasets/stack-a/noise.csv --bootstrap 100 -o plant_noise.json",
    ),
    "design-controller": (
        "piezoid design-controller plant.json --method pavpf -o ctl.json",
        "piezoid design-controller plant.json --method all -o ctl.json  # ctl.<method>.json",
    ),
    "validate": (
        "piezoid validate --plant plant.json --controller ctl.pavpf.json --hysteresis rdpi.json "
        "--hysteresis rdpi.inverse.json --stage stack-a -o report.html",
        "piezoid validate --plant plant.json --controller ctl.pid.json --max-rmse 0.2 "
        "-o report.html  # exit 3 if the RMSE exceeds 0.2 um",
    ),
    "pipeline": (
        "piezoid pipeline datasets/stack-a -o out",
        "piezoid pipeline datasets/stack-a -o out --overwrite --json > run.json",
    ),
    "batch": (
        "piezoid batch datasets/fleet/unit-01 datasets/fleet/unit-02 -o line --jobs 2 "
        "--controllers pavpf,pid",
        "piezoid batch datasets/fleet/unit-01 -o line --scheduler tcp://127.0.0.1:8786",
    ),
    "history": (
        "piezoid history --db lab/calib.db --stage lab-stage --command fit-plant",
        "piezoid history --db lab/calib.db --stage lab-stage --plot h.png --html h.html",
    ),
    "check": (
        "piezoid check --db lab/calib.db --stage lab-stage",
        "piezoid check --db lab/calib.db --stage lab-stage --min-gain-margin 8 --json",
    ),
    "fleet": (
        "piezoid fleet --db line/piezoid.db",
        "piezoid fleet --db line/piezoid.db -k 5 --html fleet.html",
    ),
    "export-c": ("piezoid export-c ctl.pid.json --hysteresis rdpi.inverse.json -o firmware",),
}


def epilog(command: str) -> str | None:
    """The help's closing "Examples" section of ``command`` (None if it has none)."""
    lines = EXAMPLES.get(command)
    if not lines:
        return None
    return "\b\nExamples (from the repository root):\n" + "\n".join(f"  {x}" for x in lines)
