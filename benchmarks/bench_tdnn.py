"""TDNN training speed (issue 4): piezoid's LM against scipy's MINPACK LM.

20 000 samples of the multi-rate identification log (simulated here), 25 delays, 10
neurons, random 70/15/15 division. Reported: piezoid's time per epoch, and the time both
need to reach the same validation MSE (the value piezoid reaches after 30 epochs), given
the same analytic Jacobian. Goal: >= 3x faster.
"""

from __future__ import annotations

import time

import numpy as np

from piezoid.hysteresis import tdnn as T
from piezoid.signals import bursts, time_vector
from piezoid.stage import builtin_stage, simulate


def main() -> None:
    from scipy.optimize import least_squares

    t = time_vector(4.0, 5000)
    u = bursts(t, [2, 8, 30, 80], 150.0)
    y = simulate(builtin_stage("stack-a"), u, 5000).y[:, 0]
    hidden, delays = 10, 25
    xr, yr = T._scale_params(u), T._scale_params(y)
    proto = T.TDNNModel(
        np.zeros((hidden, delays + 1)), np.zeros(hidden), np.zeros(hidden), 0.0, delays, xr, yr
    )
    z = proto.features(u)
    tt = T._to_unit(y, *yr)
    rng = np.random.default_rng(0)
    w1, b1 = T._nguyen_widrow(hidden, z.shape[1], rng)
    theta0 = T._pack(w1, b1, rng.uniform(-1, 1, hidden), float(rng.uniform(-1, 1)))
    tr, va, te = T._division(u.size, "random", (0.7, 0.15, 0.15), rng)

    stamps: list[float] = []
    t0 = time.perf_counter()
    _, rec = T.train_lm(
        theta0,
        z,
        tt,
        hidden,
        train=tr,
        val=va,
        test=te,
        epochs=30,
        progress=lambda e, m, mu: stamps.append(time.perf_counter() - t0),
    )
    total = time.perf_counter() - t0
    target = rec.val_mse[-1]
    per_epoch = total / (len(rec.train_mse) - 1)
    reach_ours = stamps[int(np.argmax(np.array(rec.val_mse[1:]) <= target))]

    def resid(th):
        return tt[tr] - T.network_output(th, z[tr], hidden)

    def jac(th):
        return -T.network_jacobian(th, z[tr], hidden)

    def val_mse(th):
        e = tt[va] - T.network_output(th, z[va], hidden)
        return float(np.mean(e * e))

    reach_scipy = None
    for nfev in (10, 20, 40, 60, 90, 130, 180, 250, 350, 500):
        t1 = time.perf_counter()
        sol = least_squares(resid, theta0, jac=jac, method="lm", max_nfev=nfev)
        el = time.perf_counter() - t1
        if val_mse(sol.x) <= target:
            reach_scipy = (el, nfev)
            break
    print(f"bench_tdnn: {u.size} samples, {delays} delays, {hidden} neurons, {theta0.size} weights")
    print(
        f"  piezoid LM: {1e3 * per_epoch:.1f} ms per epoch; validation MSE {target:.3e} after "
        f"{reach_ours:.2f} s"
    )
    if reach_scipy is None:
        print("  scipy least_squares(method='lm'): did not reach it within 500 evaluations")
    else:
        el, nfev = reach_scipy
        print(
            f"  scipy least_squares(method='lm', same Jacobian): {el:.2f} s (max_nfev {nfev}); "
            f"piezoid is {el / reach_ours:.1f}x faster (goal >= 3x)"
        )


if __name__ == "__main__":
    main()
