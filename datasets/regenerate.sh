#!/usr/bin/env bash
# Regenerates every sample log in datasets/ with `piezoid simulate`.
# Each file's first comment line repeats the options that made it.
set -euo pipefail
cd "$(dirname "$0")"
sim() { out=$1; shift; piezoid simulate "$@" -o "$out" --overwrite >/dev/null; echo "$out"; }
mkdir -p stack-a ttp walking
sim stack-a/ident_two_tone.csv  --stage stack-a --signal two-tone --duration 4
sim stack-a/ident_multirate.csv --stage stack-a --signal bursts --freqs 2,8,30,80 --duration 4
sim stack-a/sine_1hz.csv        --stage stack-a --signal sine --freq 1 --duration 2
for f in 5 10 20 50 100; do
  sim "stack-a/sine_${f}hz.csv" --stage stack-a --signal sine --freq "$f" --duration 1
done
sim stack-a/minor_loops.csv     --stage stack-a --signal minor-loop --freq 1 --decay 0.75 --duration 6
sim stack-a/stepped_sine.csv    --stage stack-a --signal stepped-sine --grid log --band 5:1000 --n 40 --dense 170:250:2 --low 60 --high 90
sim stack-a/noise.csv           --stage stack-a --signal noise --band 0:1000 --low 45 --high 105 --duration 4 --seed 1
sim stack-a/steps.csv           --stage stack-a --signal steps --hold 0.2 --duration 1
sim ttp/ident_two_tone.csv      --stage ttp --signal two-tone --duration 4
sim ttp/steps.csv               --stage ttp --signal steps --hold 0.2 --duration 1
sim ttp/ident_multirate.csv     --stage ttp --signal bursts --freqs 2,8,30,80 --duration 4
sim ttp/noise.csv               --stage ttp --signal noise --band 0:1000 --low 45 --high 105 --duration 4 --seed 1
sim walking/stepped_sine.csv    --stage walking --signal stepped-sine --grid log --band 5:1000 --n 30 --fs 10000 --low -1 --high 1
sim walking/steps.csv           --stage walking --signal steps --levels 0,2,-2,0 --hold 0.05 --duration 0.2 --fs 10000
# the sample fleet: eight units of one design (stages/ from make_units.py), one an outlier;
# only what the pipeline needs: a multi-rate identification log and a noise plant log
PY="$(dirname "$(command -v piezoid)")/python"; [ -x "$PY" ] || PY=python3
"$PY" fleet/make_units.py fleet/stages
for i in 1 2 3 4 5 6 7 8; do
  u=unit-0$i
  mkdir -p "fleet/$u"
  sim "fleet/$u/ident_multirate.csv" --stage "fleet/stages/$u.json" --signal bursts --freqs 4,10,30,80 --duration 1.6 --recorded 2026-12-14T08:00:00Z
  sim "fleet/$u/noise.csv"           --stage "fleet/stages/$u.json" --signal noise --band 0:1000 --low 45 --high 105 --duration 1.5 --seed 1 --recorded 2026-12-14T08:00:00Z
done
# one stage identified at three dates, aged under its own law (history/lab-stage.json)
for when in 2026-03-02:30 2026-06-15:135 2026-12-20:323; do
  d=${when%%:*}; age=${when##*:}
  mkdir -p "history/$d"
  sim "history/$d/ident_multirate.csv" --stage history/lab-stage.json --age "$age" --signal bursts --freqs 4,10,30,80 --duration 1.6 --recorded "${d}T09:00:00Z"
  sim "history/$d/noise.csv"           --stage history/lab-stage.json --age "$age" --signal noise --band 0:1000 --low 45 --high 105 --duration 1.5 --seed 1 --recorded "${d}T09:00:00Z"
done
