"""Sample-by-sample evaluation of hysteresis models, for closed-loop simulation.

In a feedback loop the next input depends on the output, so a model cannot be run on a
whole sequence at once. :func:`stepper` returns a callable ``step(x) -> y`` that keeps the
model's state (play states, previous input, delay line) between calls and gives the
same numbers as the model's vectorised ``predict``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from piezoid.errors import ParameterError
from piezoid.hysteresis.creep import lag_poles

__all__ = ["pi_creep_inverse_stepper", "stepper"]


def _creep_step(bank, dt: float) -> Callable[[float], float]:
    """Creep output ``Σ c_j z_j(k)``, lags at rest at the first input, one sample delay."""
    a = lag_poles(bank.time_constants, dt)
    c = np.asarray(bank.weights, dtype=float)
    z: list[np.ndarray] = []
    prev: list[float] = []

    def step(x: float) -> float:
        if not z:
            z.append(np.full(a.size, x))
        else:
            z[0] = a * z[0] + (1.0 - a) * prev[0]
        prev[:] = [x]
        return float(c @ z[0])

    def pack() -> list[float]:
        zz = z[0] if z else np.zeros(a.size)
        return [a.size, float(bool(z)), prev[0] if prev else 0.0, *a, *c, *zz]

    step.pack = pack  # type: ignore[attr-defined]
    return step


def _pi_step(m, dt: float) -> Callable[[float], float]:
    state = np.array(m.initial_state, dtype=float)
    r, w = m.thresholds, m.weights
    creep = None if m.creep is None else _creep_step(m.creep, dt)

    def step(x: float) -> float:
        nonlocal state
        xi = x - m.input_offset
        state = np.minimum(np.maximum(state, xi - r), xi + r)
        out = float(state @ w + m.output_offset)
        return out if creep is None else out + creep(x)

    def pack() -> list[float]:
        head = [1.0, r.size, m.input_offset, m.output_offset, float(creep is not None)]
        return [*head, *r, *w, *state, *([] if creep is None else creep.pack())]

    step.pack = pack  # type: ignore[attr-defined]
    return step


def pi_creep_inverse_stepper(m, dt: float) -> Callable[[float], float]:
    """Per-sample exact inverse ``step(y) -> x`` of a PI model with creep.

    The same steps as :func:`piezoid.hysteresis.pi.pi_creep_inverse`: at the first sample
    the lags are at rest at ``x(0)``, so ``x(0)`` is the analytic inverse of a PI with
    linear weight ``w_0 + Σ c_j``; afterwards the lag states follow from the inputs
    already found and ``x(k)`` inverts the PI part alone on ``y(k) - b - c·z(k)``.
    ``m`` is a :class:`piezoid.hysteresis.pi.PIModel` with a creep bank; x in the unit
    of its input, y in the unit of its output.
    """
    from piezoid.hysteresis.pi import pi_inverse_params

    w, r, y0 = m.weights, m.thresholds, m.initial_state
    c = np.asarray(m.creep.weights, dtype=float)
    a = lag_poles(m.creep.time_constants, dt)
    w_first = w.copy()
    w_first[0] += float(c.sum())
    wi0, ri0, si0 = pi_inverse_params(w_first, r, y0)
    st: dict[str, np.ndarray] = {}

    def step(y: float) -> float:
        if not st:
            v0 = y - m.output_offset - float(c.sum()) * m.input_offset
            s = np.minimum(np.maximum(si0, v0 - ri0), v0 + ri0)
            x = float(s @ wi0) + m.input_offset
            p0 = np.minimum(np.maximum(y0, x - m.input_offset - r), x - m.input_offset + r)
            wi, ri, s = pi_inverse_params(w, r, p0)
            st.update(wi=wi, ri=ri, s=s, z=np.full(a.size, x), x=np.array(x))
            return x
        st["z"] = a * st["z"] + (1.0 - a) * float(st["x"])
        v = y - m.output_offset - float(c @ st["z"])
        st["s"] = np.minimum(np.maximum(st["s"], v - st["ri"]), v + st["ri"])
        x = float(st["s"] @ st["wi"]) + m.input_offset
        st["x"] = np.array(x)
        return x

    return step


def stepper(model: object, dt: float) -> Callable[[float], float]:
    """A stateful ``step(x) -> y`` for a PI, modified PI, RDPI or TDNN model."""
    from piezoid.hysteresis.mpi import MPIModel, _dz_apply
    from piezoid.hysteresis.pi import PIModel
    from piezoid.hysteresis.rdpi import RDPIModel
    from piezoid.hysteresis.tdnn import TDNNModel, _from_unit, _to_unit

    if isinstance(model, PIModel):
        return _pi_step(model, dt)
    if isinstance(model, MPIModel):
        h = _pi_step(model.hysteresis, dt)
        ws, d = model._s_forward()

        def step_mpi(x: float) -> float:
            v = np.array([h(x)])
            return float(model.output_min + _dz_apply(v, ws, d)[0])

        knots = [float(np.sum(ws * np.maximum(dk - d, 0.0))) for dk in d]
        head = [2.0, d.size, model.output_min, ws[0], float(np.sum(ws))]
        step_mpi.pack = lambda: [*head, *d, *knots, *h.pack()]  # type: ignore[attr-defined]
        return step_mpi
    if isinstance(model, RDPIModel):
        state = np.array(model.initial_state, dtype=float)
        prev: list[float] = []
        r = model.thresholds
        creep = None if model.creep is None else _creep_step(model.creep, dt)

        def step_rdpi(x: float) -> float:
            nonlocal state
            rate = abs(x - prev[0]) / dt if prev else 0.0
            if model.max_rate is not None:  # as predict: the rate range it was identified on
                rate = min(rate, model.max_rate)
            prev[:] = [x]
            lo = x - model.c3 * rate - r
            hi = x + model.c4 * rate + r
            state = np.minimum(np.maximum(state, lo), hi)
            out = float(model.c1 * x**3 + model.c2 * x + state @ model.d + model.c0)
            return out if creep is None else out + creep(x)

        def pack_rdpi() -> list[float]:
            m = model
            mr = 0.0 if m.max_rate is None else m.max_rate
            head = [3.0, r.size, m.c0, m.c1, m.c2, m.c3, m.c4, dt, float(m.max_rate is not None)]
            head += [mr, float(bool(prev)), prev[0] if prev else 0.0, float(creep is not None)]
            tail = [] if creep is None else creep.pack()
            return [*head, *r, *m.d, *state, *tail]

        step_rdpi.pack = pack_rdpi  # type: ignore[attr-defined]
        return step_rdpi
    if isinstance(model, TDNNModel):
        buf: list[float] = []
        mem_state: list[np.ndarray] = []
        thr = model.memory_thresholds

        def step_tdnn(x: float) -> float:
            xs = float(_to_unit(np.array([x]), *model.x_range)[0])
            if not buf:
                buf.extend([xs] * (model.delays + 1))
                mem_state.append(np.full(thr.size, xs))
            buf.insert(0, xs)
            del buf[model.delays + 1 :]
            z = np.array(buf)
            if thr.size:
                mem_state[0] = np.minimum(np.maximum(mem_state[0], xs - thr), xs + thr)
                z = np.concatenate([z, mem_state[0]])
            hdn = np.tanh(model.w1 @ z + model.b1)
            return float(_from_unit(np.array([hdn @ model.w2 + model.b2]), *model.y_range)[0])

        def pack_tdnn() -> list[float]:
            m = model
            nd, nh = m.delays, m.w1.shape[0]
            head = [4.0, nd, nh, thr.size, *m.x_range, *m.y_range, m.b2, float(bool(buf))]
            bb = buf if buf else [0.0] * (nd + 1)
            mem = mem_state[0] if mem_state else np.zeros(thr.size)
            return [*head, *m.w1.ravel(), *m.b1, *m.w2, *thr, *bb, *mem]

        step_tdnn.pack = pack_tdnn  # type: ignore[attr-defined]
        return step_tdnn
    raise ParameterError(f"no sample-by-sample form for {type(model).__name__}")
