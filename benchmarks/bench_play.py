"""Play-operator kernels against a per-sample numpy loop (issues 3 and 12) and C (issue 24).

100 k samples x 10 thresholds; goals: ``play`` >= 20x on a smooth input and >= 10x on
the same input with sensor noise; ``rate_play`` (segments where the bounds allow, the
blocked scan elsewhere) likewise. Baseline in the same run: ``loop_clamp``, the plain
loop, on the same bounds. Each kernel and its loop run alternately and the best of
several repeats is kept, timed as CPU time of this process: the machine may be shared,
and its other jobs disturb wall time far more than CPU time.

Issue 24: ``play`` (its default, the compiled loop of :mod:`piezoid.kernels`) against the
same loop written in C and compiled by ``cc -O2``, on 100 k x 10 and 1 M x 25, smooth and
noisy; goal >= 1x (C's time / piezoid's). The C program times itself (CPU time, best of
the same number of repeats, output allocated each time as ``play`` does); skipped when
no C compiler is found. The first ``play`` call of the process (compile or cache load)
is not counted: ``bench_loop.py`` reports the cold figures.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import time

import numpy as np

from piezoid.hysteresis.operators import loop_clamp, play, rate_play

N, M, REPEATS = 100_000, 10, 7
#: sample period [s] and rate coefficients [s] of the rate-dependent play
DT, C3, C4 = 1 / 5000.0, 2e-4, 2e-4
CLOCK = time.process_time
#: The C loop piezoid's compiled play is compared with.
C_SOURCE = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
static double now(void) {
    struct timespec t; clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
int main(int argc, char **argv) {
    long n = atol(argv[2]), k; int m = atoi(argv[3]), reps = atoi(argv[4]), i, rep;
    double *x = malloc(n * sizeof *x), *r = malloc(m * sizeof *r), *y = malloc(m * sizeof *y);
    double best = 1e30, check = 0.0;
    FILE *f = fopen(argv[1], "rb");
    if (f == NULL || fread(x, sizeof *x, n, f) != (size_t)n) return 1;
    fclose(f);
    for (i = 0; i < m; i++) r[i] = i * (70.0 / (m - 1)); /* as numpy.linspace(0, 70, m) */
    r[m - 1] = 70.0;
    for (rep = 0; rep < reps; rep++) {
        double t0 = now(), *out = malloc(n * m * sizeof *out);
        for (i = 0; i < m; i++) y[i] = 0.0;
        for (k = 0; k < n; k++) {
            for (i = 0; i < m; i++) {
                double v = y[i], lo = x[k] - r[i], hi = x[k] + r[i];
                v = v < lo ? lo : v;
                v = v > hi ? hi : v;
                y[i] = v;
                out[k * m + i] = v;
            }
        }
        double dt = now() - t0;
        if (dt < best) best = dt;
        check += out[n * m - 1];
        free(out);
    }
    printf("%.9f %.17g\n", best, check);
    return 0;
}
"""


def _pair(base, fast) -> tuple[float, float]:
    """Best times of the loop and the kernel, run alternately."""
    tb = tf = np.inf
    for _ in range(REPEATS):
        t0 = CLOCK()
        base()
        tb = min(tb, CLOCK() - t0)
        t0 = CLOCK()
        fast()
        tf = min(tf, CLOCK() - t0)
    return tb, tf


def main() -> None:
    t = np.arange(N) / 5000.0
    smooth = 75 + 70 * np.sin(2 * np.pi * 3 * t)
    noisy = smooth + 0.05 * np.random.default_rng(0).standard_normal(N)
    r = np.linspace(0, 70, M)
    print(
        f"bench_play: {N} samples x {M} thresholds, CPU time, best of {REPEATS} "
        "alternate repeats with the loop"
    )
    for name, x in (("smooth", smooth), ("noisy", noisy)):
        lo, hi = x[:, None] - r, x[:, None] + r
        for method in ("auto", "segments", "scan"):
            base, dt = _pair(
                lambda lo=lo, hi=hi: loop_clamp(lo, hi, np.zeros(M)),
                lambda x=x, m=method: play(x, r, method=m),
            )
            print(
                f"  {name:<6} {method:<9} {1e3 * dt:7.2f} ms   loop {1e3 * base:7.1f} ms   "
                f"speed-up {base / dt:5.1f}x"
            )
        rate = np.abs(np.diff(x, prepend=x[0])) / DT
        lo = (x - C3 * rate)[:, None] - r
        hi = (x + C4 * rate)[:, None] + r
        base, dt = _pair(
            lambda lo=lo, hi=hi: loop_clamp(lo, hi, np.zeros(M)),
            lambda x=x: rate_play(x, r, C3, C4, DT),
        )
        print(
            f"  {name:<6} rate_play {1e3 * dt:7.2f} ms   loop {1e3 * base:7.1f} ms   "
            f"speed-up {base / dt:5.1f}x"
        )
    print("  goals: auto >= 20x on smooth, >= 10x on noisy (play and rate_play)")
    _against_c()


def _against_c() -> None:
    cc = shutil.which(os.environ.get("CC", "cc"))
    if cc is None:
        print("  play against C: skipped (no C compiler)")
        return
    from piezoid import _jit

    if not _jit.enabled():
        print("  play against C: skipped (compiled kernels off: PIEZOID_JIT=0 or no numba)")
        return
    with tempfile.TemporaryDirectory() as d:
        src, exe = os.path.join(d, "play.c"), os.path.join(d, "play")
        with open(src, "w", encoding="utf-8") as fh:
            fh.write(C_SOURCE)
        subprocess.run([cc, "-O2", "-std=c99", "-o", exe, src], check=True)
        play(np.zeros(10), np.zeros(2))  # compile or load the kernel outside the timing
        print("  play (compiled) against the same loop in C (cc -O2), CPU time:")
        for n, m in ((100_000, 10), (1_000_000, 25)):
            t = np.arange(n) / 5000.0
            smooth = 75 + 70 * np.sin(2 * np.pi * 3 * t)
            noisy = smooth + 0.05 * np.random.default_rng(0).standard_normal(n)
            r = np.linspace(0, 70, m)
            for name, x in (("smooth", smooth), ("noisy", noisy)):
                path = os.path.join(d, "x.bin")
                x.astype(np.float64).tofile(path)
                c_run = subprocess.run(
                    [exe, path, str(n), str(m), str(REPEATS)], capture_output=True, text=True
                )
                c_time, c_check = (float(v) for v in c_run.stdout.split())
                best = np.inf
                for _ in range(REPEATS):
                    t0 = CLOCK()
                    out, _ = play(x, r)
                    best = min(best, CLOCK() - t0)
                assert sum([out[-1, -1]] * REPEATS) == c_check  # the same numbers as C
                print(
                    f"    {n:>9} x {m:<3} {name:<6} piezoid {1e3 * best:7.2f} ms   C "
                    f"{1e3 * c_time:7.2f} ms   {c_time / best:4.2f}x (goal >= 1x)"
                )


if __name__ == "__main__":
    main()
