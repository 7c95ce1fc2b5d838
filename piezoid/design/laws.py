"""Controller artifacts as per-sample discrete laws, for closed-loop simulation.

A ``controller`` document (the artifact, or the body a design is about to become)
becomes ``law(r, rdot, rddot, y, u_ff) -> u``: PAVPF and PVPF run their stored
difference equations, PID (and multirate) its back-calculation law, RC the PID with the
repetitive block added, SMC and backstepping their own nonlinear laws. The output is
saturated to the amplifier range.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from piezoid.errors import ParameterError

__all__ = ["controller_law"]


class _Filter:
    """``a y = b e`` in powers of z^-1, one sample per call."""

    def __init__(self, b: list[float], a: list[float]) -> None:
        self.b = np.asarray(b, float)
        self.a = np.asarray(a, float)
        self.e = np.zeros(self.b.size)
        self.y = np.zeros(max(self.a.size - 1, 0))

    def __call__(self, e: float) -> float:
        self.e[1:] = self.e[:-1]
        self.e[0] = e
        out = float(self.b @ self.e - (self.a[1:] @ self.y if self.y.size else 0.0))
        if self.y.size:
            self.y[1:] = self.y[:-1]
            self.y[0] = out
        return out


class _Repetitive:
    """``kR Gf z^(-N+m1+m2) / (1 - Gf z^(-N+m1))`` on the error, with a ring buffer."""

    def __init__(self, g: dict[str, float]) -> None:
        self.n, self.m1, self.kr, self.alpha = int(g["N"]), int(g["m1"]), g["kR"], g["alpha"]
        self.delay = self.n - self.m1
        self.buf = np.zeros(self.delay)
        self.k = 0
        self.q = 0.0

    def __call__(self, e: float) -> float:
        old = self.buf[self.k % self.delay]  # (q + e) from N - m1 samples ago
        self.q = self.alpha * self.q + (1 - self.alpha) * old
        self.buf[self.k % self.delay] = self.q + e
        self.k += 1
        return self.kr * self.q


def controller_law(
    doc: dict[str, Any], ts: float, v_range: tuple[float, float]
) -> Callable[..., float]:
    """A per-sample law ``law(r, rdot, rddot, y, u_ff) -> u`` (saturated) from an artifact."""
    method = doc["method"]
    g = doc["gains"]
    lo, hi = v_range
    if method in ("pavpf", "pvpf"):
        blocks = doc["discrete"]["blocks"]
        names = list(doc["continuous"])
        cd, ct = _Filter(**blocks[names[0]]), _Filter(**blocks[names[1]])

        def law_pv(r: float, rdot: float, rddot: float, y: float, u_ff: float) -> float:
            return min(max(u_ff + ct(r - y) + cd(y), lo), hi)

        return law_pv
    if method in ("pid", "multirate", "rc"):
        from piezoid.design.pid import PIDLaw

        gains = doc["extra"]["pid_gains"] if method == "rc" else g
        pid = PIDLaw(gains, ts, v_range, 0.0)
        rc = _Repetitive(g) if method == "rc" else None
        # type-1 (walking) designs: the sensor low-pass H on y and a copy of it on r (a
        # followed reference gives no error), velocity and acceleration feedforward
        # kf ṙ + ka r̈, and the RC in series with the PID, u = C (e + G_RC e), as the RC
        # bound assumes
        h_blk = doc.get("discrete", {}).get("blocks", {}).get("H")
        sensor = _Filter(**h_blk) if h_blk is not None else None
        matched = _Filter(**h_blk) if h_blk is not None else None
        kf, ka = float(gains.get("kf", 0.0)), float(gains.get("ka", 0.0))
        rc_in_series = doc.get("extra", {}).get("plant_type") == 1

        def law_pid(r: float, rdot: float, rddot: float, y: float, u_ff: float) -> float:
            if sensor is not None:
                y, r = sensor(y), matched(r)
            extra = rc(r - y) if rc is not None else 0.0
            u_ff = u_ff + kf * rdot + ka * rddot
            if rc_in_series:
                return pid(r + extra, y, u_ff)
            return pid(r, y, u_ff + extra)

        return law_pid
    if method == "smc":
        from piezoid.design.smc import SMCLaw

        smc = SMCLaw(g, doc["extra"]["first_order"], ts, v_range)
        return lambda r, rdot, rddot, y, u_ff: smc(r, rdot, y)
    if method == "backstepping":
        from piezoid.design.backstepping import BacksteppingLaw

        bs = BacksteppingLaw(g, doc["extra"]["second_order"], ts, v_range)
        return lambda r, rdot, rddot, y, u_ff: bs(r, rdot, rddot, y)
    raise ParameterError(f"a {method} controller is not a feedback law; it cannot close the loop")
