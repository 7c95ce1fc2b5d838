"""Plant identification speed (issue 5).

* ``fit_tf`` on the two 200-point reference cases (goals: <= 50 ms for case 1, nb=2 na=3;
  <= 200 ms for case 2, nb=1 na=6), with the iteration count where it stops. The cases
  come from tests/data/frf-cases when present, else are rebuilt the same way
  (1 % complex noise, fixed seed). Baseline in the same run: scipy's
  ``least_squares(method="lm")`` from the same equation-error start.
* The dead time (issue 18): ``fit_tf(..., delay="auto")`` against ``fit_tf`` without delay
  on the same cases in the same run (goal: the delay adds at most 2x).
* Lock-in FRF of a 1 M-sample stepped-sine log (goal <= 1 s); baseline: one pass of
  ``np.fft.rfft`` over the same samples.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from piezoid.data import Log
from piezoid.plant.frf import frf_lockin
from piezoid.plant.invfreqs import fit_tf, freqresp
from piezoid.signals import log_grid, stepped_sine

SHARED = Path(__file__).resolve().parents[1] / "tests" / "data" / "frf-cases"
CASES = {
    "case1": ([682.2, 2.43e5, 1.785e9], [1, 1371, 1.722e6, 2.225e9], (1.0, 2000.0), (2, 3)),
    "case2": (
        [1.144e17, 1.559e21],
        [1, 4460, 5.279e7, 1.431e11, 5.181e14, 8.615e17, 0],
        (0.5, 1000.0),
        (1, 6),
    ),
}


def _case(name: str) -> tuple[np.ndarray, np.ndarray, str]:
    path = SHARED / f"{name}_noisy1pct.csv"
    if path.exists():
        d = np.loadtxt(path, delimiter=",", skiprows=1)
        return d[:, 0], d[:, 1] + 1j * d[:, 2], "tests/data"
    num, den, (f0, f1), _ = CASES[name]
    w = 2 * np.pi * np.geomspace(f0, f1, 200)
    rng = np.random.default_rng(1)
    noise = (rng.standard_normal(200) + 1j * rng.standard_normal(200)) / np.sqrt(2)
    return w, freqresp(num, den, w) * (1 + 0.01 * noise), "rebuilt"


def _best(f, repeats: int = 7) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def _scipy_lm(w: np.ndarray, h: np.ndarray, nb: int, na: int) -> tuple[float, float]:
    from scipy.optimize import least_squares

    start = fit_tf(w, h, nb, na, max_iter=0)
    w0 = start.omega0
    s = 1j * w / w0
    # same scaled parameters as piezoid: ascending b, a (monic A)
    b0 = start.num[::-1] / w0 ** (na - np.arange(nb + 1))
    a0 = start.den[::-1][:-1] / w0 ** (na - np.arange(na))

    def resid(th: np.ndarray) -> np.ndarray:
        b, a = th[: nb + 1], np.concatenate([th[nb + 1 :], [1.0]])
        e = h - np.polyval(b[::-1], s) / np.polyval(a[::-1], s)
        return np.concatenate([e.real, e.imag])

    t0 = time.perf_counter()
    sol = least_squares(resid, np.concatenate([b0, a0]), method="lm", xtol=1e-12, ftol=1e-12)
    return time.perf_counter() - t0, float(2 * sol.cost)


def main() -> None:
    print("bench_plant: fit_tf on the 200-point reference cases (best of 7)")
    for name, goal in (("case1", 0.05), ("case2", 0.2)):
        w, h, src = _case(name)
        nb, na = CASES[name][3]
        fit = fit_tf(w, h, nb, na)
        dt = _best(lambda w=w, h=h, nb=nb, na=na: fit_tf(w, h, nb, na))
        lm, v_lm = _scipy_lm(w, h, nb, na)
        print(
            f"  {name} ({src}) nb={nb} na={na}: {1e3 * dt:7.2f} ms, {fit.iterations} iterations "
            f"({fit.stop_reason}), V = {fit.cost:.8g}; goal <= {1e3 * goal:.0f} ms"
        )
        print(
            f"    baseline: scipy least_squares(lm) from the same equation-error start "
            f"{1e3 * lm:7.2f} ms, V = {v_lm:.8g} ({v_lm / fit.cost:.6f}x piezoid's)"
        )
        auto = fit_tf(w, h, nb, na, delay="auto")
        dt_auto = _best(lambda w=w, h=h, nb=nb, na=na: fit_tf(w, h, nb, na, delay="auto"))
        print(
            f"    delay=auto: {1e3 * dt_auto:7.2f} ms ({dt_auto / dt:.2f}x the fit without "
            f"delay; goal <= 2x), tau = {1e6 * auto.delay_s:.3g} us, V = {auto.cost:.8g}"
        )
    fs = 5000.0
    ss = stepped_sine(
        log_grid(2, 1000, 60), fs, 1.0, 0.0, cycles=40, settle_cycles=4, min_segment_s=0.5
    )
    reps = int(np.ceil(1_000_000 / ss.u.size))
    u = np.tile(ss.u, reps)[:1_000_000]
    freq = np.tile(ss.frequency_hz, reps)[:1_000_000]
    # make every repetition its own frequency set so segments stay distinct
    freq = freq * (1 + 1e-6 * np.repeat(np.arange(reps), ss.u.size)[:1_000_000])
    t = np.arange(u.size) / fs
    y = np.convolve(u, [0.5, 0.3, 0.2], mode="same")
    log = Log(t, u, y, 1 / fs, {}, {}, ("",), "bench", "", freq)
    dt = _best(lambda: frf_lockin(log), repeats=3)
    fft = _best(lambda: np.fft.rfft(u), repeats=3)
    n_seg = frf_lockin(log).freq_hz.size
    print(
        f"bench_plant: lock-in FRF of {u.size} samples ({n_seg} segments): {dt:.3f} s "
        f"(goal <= 1 s; one rfft of the samples {1e3 * fft:.1f} ms, ratio {dt / fft:.0f}x)"
    )


if __name__ == "__main__":
    main()
