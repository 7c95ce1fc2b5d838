"""A virtual piezo stage that produces realistic logs for examples and tests.

Each actuator is a chain, evaluated at the log's sample period T::

    command u_c [V] -> amplifier (clip to [v_min, v_max]) -> u [V]
      -> rate-dependent, asymmetric Bouc-Wen hysteresis -> x [µm]
      -> creep (parallel first-order lags)               -> w [µm]
      -> linear dynamics G(s), discretised by ZOH         -> y_true [µm]
      -> sensor: white noise + quantisation               -> y [µm]

The hysteresis is deliberately of a different class from the models piezoid fits
(PI, modified PI, rate-dependent PI, TDNN), so fits are judged on a fair footing:

    x = d (u + q u²) - h
    h(k+1) = h(k) + (1 + κ u) (α_r d Δu - β |Δu| h(k) - γ Δu |h(k)|)
    α_r = α (1 + ρ tanh(|u'| / v0))

integrated in ``substeps`` linear sub-steps per sample. ``q`` bends the loop's
centre line and κ makes it wider at one end than the other (an asymmetric loop, as
measured stacks show); ρ widens it as the rate |u'| [V/s] grows. The default linear dynamics are
Zhu et al. 2024's G11 (Eq. 14); the ``ttp`` stage has G11, G22 and G33 on its three actuators.

A stage of ``kind = "walking"`` is a walking (inchworm) piezo drive, whose input voltage
sets the stepping rate and so the velocity: no hysteresis or creep block, the plant has
one pole at s = 0, the drive range is bipolar and ``reverse_gain`` scales the velocity
of backward steps (walking drives rarely run equally fast both ways). The built-in
``walking`` stage carries Li et al.'s Eq. 11 (Mech. Syst. Signal Process. 2019, 128,
141-152) on a ±10 V drive.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from piezoid.errors import ParameterError

__all__ = [
    "ActuatorSpec",
    "Ageing",
    "BoucWen",
    "Creep",
    "SimResult",
    "StageSpec",
    "StageStepper",
    "aged_stage",
    "builtin_stage",
    "check_sample_rate",
    "load_stage",
    "simulate",
    "stage_from_dict",
]

#: Li et al. 2019, Eq. 11: the walking piezo stage, V -> µm, with its integrator.
EQ11 = ((1.144e17, 1.559e21), (1.0, 4460.0, 5.279e7, 1.431e11, 5.181e14, 8.615e17, 0.0))
#: Stage kinds: a stack actuator (hysteresis, creep, type-0 plant), a walking drive (type 1).
STAGE_KINDS = ("stack", "walking")
BUILTIN_STAGES = ("stack-a", "ttp", "walking")

#: Zhu et al. 2024 Eq. 14: the identified plants of the three actuators (V -> sensor units).
G11 = ((682.2, 2.43e5, 1.785e9), (1.0, 1371.0, 1.722e6, 2.225e9))
G22 = ((789.3, 3.599e5, 1.495e9), (1.0, 1398.0, 1.581e6, 1.953e9))
G33 = ((827.4, 2.15e5, 1.622e9), (1.0, 1364.0, 1.537e6, 1.988e9))


@dataclass(frozen=True)
class BoucWen:
    """Rate-dependent asymmetric Bouc-Wen hysteresis (see the module docstring).

    Attributes
    ----------
    d_um_per_v : float
        Piezo gain d [µm/V].
    alpha, beta, gamma : float
        Bouc-Wen shape parameters; α dimensionless, β and γ in 1/V.
    asymmetry_per_v : float
        Quadratic coefficient q [1/V]: ``x = d (u + q u²) - h``.
    width_slope_per_v : float
        κ [1/V]: the hysteresis increments are scaled by ``1 + κ u``.
    rate_gain : float
        ρ, the relative growth of α at high rates.
    rate_ref_v_per_s : float
        v0 [V/s], the rate at which α has grown by ρ·tanh(1).
    """

    d_um_per_v: float = 0.62
    alpha: float = 0.26
    beta: float = 0.018
    gamma: float = 0.004
    asymmetry_per_v: float = 5e-4
    width_slope_per_v: float = 4e-3
    rate_gain: float = 0.25
    rate_ref_v_per_s: float = 8000.0


@dataclass(frozen=True)
class Creep:
    """Creep as parallel first-order lags: ``w = x + Σ k_i z_i``, ``τ_i z_i' + z_i = x``.

    Attributes
    ----------
    gains : tuple of float
        k_i, dimensionless (0.01 adds 1 % of a step after a few τ_i).
    taus_s : tuple of float
        τ_i [s].
    """

    gains: tuple[float, ...] = (0.012, 0.012, 0.015)
    taus_s: tuple[float, ...] = (0.05, 0.5, 5.0)


@dataclass(frozen=True)
class ActuatorSpec:
    """One actuator channel of a stage.

    Attributes
    ----------
    name : str
        Channel name (``PEA1`` ...), used in column names.
    hysteresis : BoucWen
    creep : Creep
    num, den : tuple of float
        Linear dynamics G(s), descending powers of s (s in rad/s).
    reverse_gain : float
        Walking stages only: velocity of backward (negative-voltage) steps relative to
        forward ones (1 = symmetric).
    """

    name: str = "PEA1"
    hysteresis: BoucWen = field(default_factory=BoucWen)
    creep: Creep = field(default_factory=Creep)
    num: tuple[float, ...] = G11[0]
    den: tuple[float, ...] = G11[1]
    reverse_gain: float = 1.0


@dataclass(frozen=True)
class Ageing:
    """How a stack stage ages (:func:`aged_stage`): changes per decade of time.

    Piezoceramics age logarithmically: a property changes by about the same amount in
    each decade of time since poling (Jaffe, Cook and Jaffe 1971, *Piezoelectric
    Ceramics*, Academic Press, ch. 5). piezoid applies that law, counted from ``t0_days``,
    to three things a re-identification sees: the stroke (the piezo gain d falls as the
    stack depolarises), the resonances (every pole and zero of G(s) moves by one factor,
    as a stiffness loss or an added load would move them; the DC gain is kept) and the
    creep (the creep gains grow). The defaults are assumptions of piezoid's, of the size
    datasheets quote for soft PZT, not measurements.

    Attributes
    ----------
    stroke_loss_per_decade : float
        Relative loss of d per decade (0.02: 2 %).
    resonance_shift_per_decade : float
        Relative change of every natural frequency per decade (-0.015: 1.5 % lower).
    creep_growth_per_decade : float
        Relative growth of every creep gain per decade.
    t0_days : float
        Age [days] at which the stage was identified new (the first decade's start).
    """

    stroke_loss_per_decade: float = 0.02
    resonance_shift_per_decade: float = -0.015
    creep_growth_per_decade: float = 0.15
    t0_days: float = 1.0


@dataclass(frozen=True)
class StageSpec:
    """A virtual stage: amplifier, sensor, geometry and one or more actuators.

    Attributes
    ----------
    name : str
    actuators : tuple of ActuatorSpec
    v_min, v_max : float
        Amplifier output range [V]; commands outside are clipped.
    noise_rms_um : float
        Sensor white noise, RMS [µm].
    quantum_um : float
        Sensor resolution [µm] (Zhu et al. 2024: 7 nm).
    l_mm, h_mm : float
        Tip-tilt-piston geometry [mm] (Zhu et al. 2024: 89, 77).
    substeps : int
        Hysteresis integration sub-steps per sample.
    kind : {"stack", "walking"}
        ``walking``: a type-1 drive without hysteresis or creep (module docstring).
    ageing : Ageing
        How the stage ages (:func:`aged_stage`, ``piezoid simulate --age DAYS``).
    """

    name: str = "stack-a"
    actuators: tuple[ActuatorSpec, ...] = (ActuatorSpec(),)
    v_min: float = 0.0
    v_max: float = 150.0
    noise_rms_um: float = 0.015
    quantum_um: float = 0.007
    l_mm: float = 89.0
    h_mm: float = 77.0
    substeps: int = 4
    kind: str = "stack"
    ageing: Ageing = field(default_factory=Ageing)

    def to_dict(self) -> dict[str, Any]:
        """The stage as a JSON-ready dictionary (the format :func:`stage_from_dict` reads)."""
        d = asdict(self)
        if self.ageing == Ageing():
            del d["ageing"]
        d["actuators"] = [asdict(a) for a in self.actuators]
        if self.kind == "walking":
            for a in d["actuators"]:
                del a["hysteresis"], a["creep"]
        else:
            del d["kind"]
            for a in d["actuators"]:
                del a["reverse_gain"]
        return json.loads(json.dumps(d))


def walking_stage() -> StageSpec:
    """The built-in walking stage: Eq. 11 of Li et al. 2019 on a ±10 V drive.

    The drive range, the 3 % slower backward steps and the sensor (6 nm RMS noise,
    1 nm quantum; the paper quotes a 25 nm resolution) are assumptions of piezoid's,
    not values from the paper.
    """
    act = ActuatorSpec(name="WPA", num=EQ11[0], den=EQ11[1], reverse_gain=0.97)
    return StageSpec(
        name="walking",
        actuators=(act,),
        v_min=-10.0,
        v_max=10.0,
        noise_rms_um=0.006,
        quantum_um=0.001,
        kind="walking",
    )


def builtin_stage(name: str) -> StageSpec:
    """The built-in stages ``stack-a`` (one actuator), ``ttp`` (three) and ``walking``.

    ``ttp`` carries Zhu et al. 2024's G11, G22 and G33 on PEA1-3, with hysteresis
    parameters a few percent apart as real actuators of one batch are.
    """
    if name == "stack-a":
        return StageSpec()
    if name == "ttp":
        acts = (
            ActuatorSpec("PEA1", BoucWen(), Creep(), *G11),
            ActuatorSpec(
                "PEA2",
                BoucWen(
                    d_um_per_v=0.60,
                    alpha=0.28,
                    beta=0.019,
                    asymmetry_per_v=6e-4,
                    width_slope_per_v=5e-3,
                ),
                Creep(gains=(0.013, 0.011, 0.014)),
                *G22,
            ),
            ActuatorSpec(
                "PEA3",
                BoucWen(
                    d_um_per_v=0.64,
                    alpha=0.24,
                    gamma=0.005,
                    asymmetry_per_v=4e-4,
                    width_slope_per_v=3e-3,
                ),
                Creep(gains=(0.011, 0.013, 0.016)),
                *G33,
            ),
        )
        return StageSpec(name="ttp", actuators=acts)
    if name == "walking":
        return walking_stage()
    raise ParameterError(
        f"unknown built-in stage {name!r}; built-in stages are {', '.join(BUILTIN_STAGES)}"
    )


def _take(d: Mapping[str, Any], cls: type, where: str) -> dict[str, Any]:
    known = set(cls.__dataclass_fields__)
    unknown = sorted(set(d) - known)
    if unknown:
        raise ParameterError(f"{where}: unknown key {unknown[0]!r}; known keys: {sorted(known)}")
    return dict(d)


def _floats(v: Any, where: str) -> tuple[float, ...]:
    if not isinstance(v, (list, tuple)) or not all(
        isinstance(x, (int, float)) and not isinstance(x, bool) for x in v
    ):
        raise ParameterError(f"{where} must be a list of numbers")
    return tuple(float(x) for x in v)


def stage_from_dict(d: Mapping[str, Any], *, source: str = "stage") -> StageSpec:
    """Build and check a stage from a dictionary (parsed JSON or TOML).

    Missing keys take the ``stack-a`` defaults; unknown keys are errors.
    """
    if not isinstance(d, Mapping):
        raise ParameterError(f"{source}: a stage description must be an object")
    top = _take(d, StageSpec, source)
    kind = top.get("kind", "stack")
    if kind not in STAGE_KINDS:
        raise ParameterError(
            f"{source}: kind must be one of {', '.join(STAGE_KINDS)}, got {kind!r}"
        )
    acts_in = top.pop("actuators", None)
    if acts_in is None:
        acts_in = [{}]
    if not isinstance(acts_in, list) or not acts_in:
        raise ParameterError(f"{source}: 'actuators' must be a non-empty list")
    acts = []
    for i, a in enumerate(acts_in):
        where = f"{source}: actuators[{i}]"
        if not isinstance(a, Mapping):
            raise ParameterError(f"{where} must be an object")
        a = _take(a, ActuatorSpec, where)
        if kind == "walking":
            for key in ("hysteresis", "creep"):
                if key in a:
                    raise ParameterError(
                        f"{where}: a walking stage has no {key} block (its plant carries the "
                        "integrator); remove the key"
                    )
        elif "reverse_gain" in a:
            raise ParameterError(f"{where}: reverse_gain applies to walking stages only")
        hy = BoucWen(**_take(a.pop("hysteresis", {}), BoucWen, f"{where}.hysteresis"))
        cr_d = _take(a.pop("creep", {}), Creep, f"{where}.creep")
        cr = Creep(
            **{k: _floats(v, f"{where}.creep.{k}") for k, v in cr_d.items()},
        )
        if "num" in a:
            a["num"] = _floats(a["num"], f"{where}.num")
        if "den" in a:
            a["den"] = _floats(a["den"], f"{where}.den")
        acts.append(ActuatorSpec(hysteresis=hy, creep=cr, **a))
    if "ageing" in top:
        if not isinstance(top["ageing"], Mapping):
            raise ParameterError(f"{source}: 'ageing' must be an object")
        ag = _take(top["ageing"], Ageing, f"{source}: ageing")
        for k, v in ag.items():
            if not isinstance(v, (int, float)) or isinstance(v, bool):
                raise ParameterError(f"{source}: ageing.{k} must be a number, got {v!r}")
        top["ageing"] = Ageing(**{k: float(v) for k, v in ag.items()})
    spec = StageSpec(actuators=tuple(acts), **top)
    _check_stage(spec, source)
    return spec


def _check_stage(spec: StageSpec, source: str) -> None:
    if not spec.v_max > spec.v_min:
        raise ParameterError(f"{source}: v_max must exceed v_min, got {spec.v_min}:{spec.v_max}")
    if spec.noise_rms_um < 0 or spec.quantum_um < 0:
        raise ParameterError(f"{source}: noise_rms_um and quantum_um must be >= 0")
    if spec.ageing.t0_days <= 0:
        raise ParameterError(f"{source}: ageing.t0_days must be positive")
    if spec.substeps < 1:
        raise ParameterError(f"{source}: substeps must be >= 1, got {spec.substeps}")
    names = [a.name for a in spec.actuators]
    if len(set(names)) != len(names):
        raise ParameterError(f"{source}: actuator names must differ, got {names}")
    for a in spec.actuators:
        where = f"{source}: actuator {a.name}"
        if len(a.den) < 1 or a.den[0] == 0 or len(a.num) > len(a.den):
            raise ParameterError(f"{where}: plant must be proper with a nonzero leading den")
        if spec.kind == "walking":
            _check_walking(a, spec, where)
        elif not np.all(np.real(np.roots(a.den)) < 0):
            raise ParameterError(f"{where}: plant denominator has poles with Re >= 0")
        if len(a.creep.gains) != len(a.creep.taus_s) or any(t <= 0 for t in a.creep.taus_s):
            raise ParameterError(f"{where}: creep needs one positive tau per gain")
        h = a.hysteresis
        if h.d_um_per_v <= 0 or h.rate_ref_v_per_s <= 0:
            raise ParameterError(f"{where}: d_um_per_v and rate_ref_v_per_s must be positive")
        if 1.0 + h.width_slope_per_v * min(spec.v_min, spec.v_max) <= 0 or (
            1.0 + h.width_slope_per_v * spec.v_max <= 0
        ):
            raise ParameterError(f"{where}: 1 + width_slope_per_v * u must stay positive")


def _check_walking(a: ActuatorSpec, spec: StageSpec, where: str) -> None:
    """A walking drive: exactly one integrator, every other pole stable, a bipolar range."""
    den = np.asarray(a.den, dtype=np.float64)
    if den[-1] != 0:
        raise ParameterError(
            f"{where}: a walking stage's plant needs a pole at s = 0 (den ending in 0), "
            f"got constant term {den[-1]:g}"
        )
    rest = np.trim_zeros(den, "b")
    if rest.size != den.size - 1:
        raise ParameterError(f"{where}: a walking stage's plant has one integrator, not more")
    other = np.roots(rest) if rest.size > 1 else np.array([])
    if np.any(np.real(other) >= 0):
        p = other[np.argmax(np.real(other))]
        raise ParameterError(
            f"{where}: an integrator with a right-half-plane pole at {p.real:.4g}{p.imag:+.4g}j "
            "rad/s is refused (the stage would run away)"
        )
    if a.num[-1] == 0:
        raise ParameterError(f"{where}: the plant's numerator cancels its integrator")
    if not spec.v_min < 0 < spec.v_max:
        raise ParameterError(
            f"{where}: a walking drive moves both ways: v_min < 0 < v_max, got "
            f"{spec.v_min}:{spec.v_max}"
        )
    if not (np.isfinite(a.reverse_gain) and a.reverse_gain > 0):
        raise ParameterError(f"{where}: reverse_gain must be positive, got {a.reverse_gain}")


def aged_stage(stage: StageSpec, days: float) -> StageSpec:
    """The stage after ``days`` of ageing under its :class:`Ageing` law.

    With ``n = log10(1 + days / t0_days)`` decades: d scales by
    ``1 - stroke_loss_per_decade * n``; G(s) becomes G(s / a) with
    ``a = 1 + resonance_shift_per_decade * n`` (every pole and zero times a, the DC gain
    kept); every creep gain scales by ``1 + creep_growth_per_decade * n``. A walking
    stage has no ageing law here.

    Raises
    ------
    ParameterError
        A negative age, a walking stage, or an age at which the stroke or a frequency
        would vanish.
    """
    from dataclasses import replace

    if not (np.isfinite(days) and days >= 0):
        raise ParameterError(f"age must be >= 0 days, got {days}")
    if days == 0:
        return stage
    if stage.kind == "walking":
        raise ParameterError("a walking stage has no ageing law; --age applies to stack stages")
    ag = stage.ageing
    n = float(np.log10(1.0 + days / ag.t0_days))
    k_d = 1.0 - ag.stroke_loss_per_decade * n
    a = 1.0 + ag.resonance_shift_per_decade * n
    k_c = 1.0 + ag.creep_growth_per_decade * n
    if k_d <= 0 or a <= 0 or k_c < 0:
        raise ParameterError(
            f"stage {stage.name} aged {days:g} days: stroke factor {k_d:.3g}, frequency factor "
            f"{a:.3g}; the ageing law does not reach that far"
        )
    acts = []
    for act in stage.actuators:
        deg = len(act.den) - 1
        den = tuple(c * a**k for k, c in enumerate(act.den))
        m = len(act.num) - 1
        num = tuple(c * a ** (deg - (m - j)) for j, c in enumerate(act.num))
        acts.append(
            replace(
                act,
                hysteresis=replace(act.hysteresis, d_um_per_v=act.hysteresis.d_um_per_v * k_d),
                creep=replace(act.creep, gains=tuple(g * k_c for g in act.creep.gains)),
                num=num,
                den=den,
            )
        )
    return replace(stage, actuators=tuple(acts))


def load_stage(spec: str | Path) -> StageSpec:
    """A built-in stage by name, or a stage description file (``.json``; ``.toml`` on 3.11+)."""
    text = str(spec)
    if text in BUILTIN_STAGES:
        return builtin_stage(text)
    path = Path(text)
    if not path.is_file():
        raise ParameterError(
            f"{path}: no such stage file (built-in stages are {', '.join(BUILTIN_STAGES)})"
        )
    if path.suffix.lower() == ".toml":
        if sys.version_info < (3, 11):
            raise ParameterError(f"{path}: TOML stage files need Python 3.11 or newer; use JSON")
        import tomllib

        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except tomllib.TOMLDecodeError as exc:
            raise ParameterError(f"{path}: invalid TOML: {exc}") from None
    else:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ParameterError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    return stage_from_dict(data, source=path.name)


@dataclass(frozen=True)
class SimResult:
    """A simulated log.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time [s].
    u : ndarray, shape (n, channels)
        Applied (clipped) voltage [V].
    y : ndarray, shape (n, channels)
        Measured displacement [µm], with sensor noise and quantisation.
    y_true : ndarray, shape (n, channels)
        Displacement before the sensor [µm].
    channels : tuple of str
    n_clipped : tuple of int
        Samples clipped by the amplifier, per channel.
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    y_true: np.ndarray
    channels: tuple[str, ...]
    n_clipped: tuple[int, ...]


def _bw_substeps(h: float, s: float, adk: float, c: float, p: BoucWen, m: int) -> float:
    """Advance the Bouc-Wen state h by m linear sub-steps of size s [V]."""
    b, g, a_s = p.beta, p.gamma, abs(s)
    for _ in range(m):
        h += c * (adk * s - b * a_s * h - g * s * abs(h))
    return h


def _bouc_wen(u: np.ndarray, dt: float, p: BoucWen, substeps: int) -> np.ndarray:
    """Displacement x [µm] of the hysteresis block for a voltage sequence u [V]."""
    d, a0 = p.d_um_per_v, p.alpha
    rho, v0 = p.rate_gain, p.rate_ref_v_per_s
    du = np.diff(u, prepend=u[0])
    rate = np.abs(du) / dt
    # per-sample factors precomputed as arrays; the sub-step loop is all that stays scalar
    scale = 1.0 + p.width_slope_per_v * (u - 0.5 * du)
    ad = (a0 * d) * (1.0 + rho * np.tanh(rate / v0))
    step = du / substeps
    h_out = np.empty_like(u)
    h = 0.0
    for k, (s, adk, c) in enumerate(zip(step.tolist(), ad.tolist(), scale.tolist(), strict=True)):
        if s != 0.0:
            h = _bw_substeps(h, s, adk, c, p, substeps)
        h_out[k] = h
    return d * (u + p.asymmetry_per_v * u * u) - h_out


def _creep(x: np.ndarray, dt: float, c: Creep) -> np.ndarray:
    from scipy.signal import lfilter

    w = x.copy()
    for k_i, tau in zip(c.gains, c.taus_s, strict=True):
        a = np.exp(-dt / tau)
        # ZOH-exact first-order lag, at rest at x[0]
        z, _ = lfilter([0.0, 1.0 - a], [1.0, -a], x, zi=[x[0]])
        w += k_i * z
    return w


def _plant(w: np.ndarray, dt: float, num: Sequence[float], den: Sequence[float]) -> np.ndarray:
    from scipy.signal import cont2discrete, lfilter, lfilter_zi

    bz, az, _ = cont2discrete((np.asarray(num), np.asarray(den)), dt, method="zoh")
    bz = np.atleast_1d(np.squeeze(bz))
    zi = lfilter_zi(bz, az) * w[0]  # start at rest at the first level
    y, _ = lfilter(bz, az, w, zi=zi)
    return y


def _walking_drive(u: np.ndarray | float, act: ActuatorSpec) -> np.ndarray | float:
    """The drive as the stepping mechanism sees it: backward steps scaled by reverse_gain."""
    return np.where(u < 0, act.reverse_gain * u, u) if act.reverse_gain != 1.0 else u


def _walking(u: np.ndarray, dt: float, act: ActuatorSpec) -> np.ndarray:
    """Position [µm] of a walking drive, at rest at 0 µm before the first sample."""
    from scipy.signal import cont2discrete, lfilter

    bz, az, _ = cont2discrete((np.asarray(act.num), np.asarray(act.den)), dt, method="zoh")
    return lfilter(np.atleast_1d(np.squeeze(bz)), az, _walking_drive(u, act))


def check_sample_rate(stage: StageSpec, fs_hz: float) -> None:
    """Refuse a sample rate at which the stage's fastest mode would alias.

    The rate must exceed twice the largest natural frequency |p| / 2π of the plant
    poles of every actuator [Hz]; below it a log shows the resonance folded to another
    frequency, which no fit can undo.

    Raises
    ------
    ParameterError
        Naming the rate, the mode and the least rate the stage supports.
    """
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise ParameterError(f"sample rate must be positive, got {fs_hz}")
    for a in stage.actuators:
        f_mode = float(np.abs(np.roots(a.den)).max(initial=0.0)) / (2 * np.pi)
        if fs_hz <= 2.0 * f_mode:
            raise ParameterError(
                f"sample rate {fs_hz:g} Hz is not supported by stage {stage.name}: its "
                f"actuator {a.name} has a mode at {f_mode:.4g} Hz, so fs must exceed "
                f"{2 * f_mode:.4g} Hz"
            )


def simulate(
    stage: StageSpec,
    u_command: np.ndarray,
    fs_hz: float,
    *,
    seed: int = 0,
) -> SimResult:
    """Run a command voltage through the virtual stage.

    Parameters
    ----------
    stage : StageSpec
    u_command : ndarray, shape (n,) or (n, channels)
        Commanded voltage [V]; one column is applied to every actuator.
    fs_hz : float
        Sample rate [Hz].
    seed : int
        Seed of the sensor noise (channel k uses ``seed`` and ``k``).

    Returns
    -------
    SimResult
    """
    if not (np.isfinite(fs_hz) and fs_hz > 0):
        raise ParameterError(f"fs must be positive, got {fs_hz}")
    uc = np.asarray(u_command, dtype=np.float64)
    n_act = len(stage.actuators)
    if uc.ndim == 1:
        uc = np.repeat(uc[:, None], n_act, axis=1)
    if uc.ndim != 2 or uc.shape[1] != n_act:
        raise ParameterError(f"command has {uc.shape[1]} columns but the stage has {n_act}")
    if not np.all(np.isfinite(uc)):
        raise ParameterError("command voltage contains NaN or inf")
    dt = 1.0 / fs_hz
    u = np.clip(uc, stage.v_min, stage.v_max)
    clipped = tuple(int(np.count_nonzero(u[:, k] != uc[:, k])) for k in range(n_act))
    y_true = np.empty_like(u)
    y = np.empty_like(u)
    for k, act in enumerate(stage.actuators):
        if stage.kind == "walking":
            y_true[:, k] = _walking(u[:, k], dt, act)
        else:
            x = _bouc_wen(u[:, k], dt, act.hysteresis, stage.substeps)
            w = _creep(x, dt, act.creep)
            y_true[:, k] = _plant(w, dt, act.num, act.den)
        rng = np.random.default_rng([seed, k])
        noisy = y_true[:, k] + stage.noise_rms_um * rng.standard_normal(u.shape[0])
        y[:, k] = (
            np.round(noisy / stage.quantum_um) * stage.quantum_um if stage.quantum_um else noisy
        )
    t = np.arange(u.shape[0], dtype=np.float64) * dt
    return SimResult(
        t=t,
        u=u,
        y=y,
        y_true=y_true,
        channels=tuple(a.name for a in stage.actuators),
        n_clipped=clipped,
    )


def log_columns(
    result: SimResult, frequency_hz: np.ndarray | None = None
) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Columns and print formats of a simulated log, as piezoid writes them.

    Single-actuator stages give ``t_s, u_V, y_um``; multi-actuator stages give
    ``u_<name>_V`` and ``y_<name>_um`` per actuator. Time is printed to 1 µs, voltage
    to 0.1 mV and displacement to 0.1 nm, so the files are reproducible byte for byte.
    """
    cols: dict[str, np.ndarray] = {"t_s": result.t}
    fmt: dict[str, str] = {"t_s": "%.6f"}
    single = len(result.channels) == 1
    for k, ch in enumerate(result.channels):
        name = "u_V" if single else f"u_{ch}_V"
        cols[name], fmt[name] = result.u[:, k], "%.4f"
    for k, ch in enumerate(result.channels):
        name = "y_um" if single else f"y_{ch}_um"
        cols[name], fmt[name] = result.y[:, k], "%.4f"
    if frequency_hz is not None:
        cols["frequency_hz"], fmt["frequency_hz"] = frequency_hz, "%.6g"
    return cols, fmt


class StageStepper:
    """One actuator of a stage advanced one sample at a time (noise-free), for closed loops.

    A walking stage starts at rest at 0 µm whatever ``u0``.

    ``output()`` is the displacement now [µm] (the dynamics are strictly proper, so it
    does not depend on the input about to be applied); ``advance(u)`` applies the
    commanded voltage of this sample (clipped to the amplifier range). Same equations as
    :func:`simulate`, starting at rest under ``u0``; the creep lags are updated without
    :func:`simulate`'s one-sample delay, a difference below 0.01 µm.
    """

    def __init__(
        self, stage: StageSpec, fs_hz: float, channel: int = 0, u0: float | None = None
    ) -> None:
        from scipy.signal import cont2discrete, tf2ss

        self.stage, self.act = stage, stage.actuators[channel]
        self.dt = 1.0 / fs_hz
        a_c, b_c, c_c, d_c = tf2ss(np.asarray(self.act.num, float), np.asarray(self.act.den, float))
        ad, bd, cd, _, _ = cont2discrete((a_c, b_c, c_c, d_c), self.dt, method="zoh")
        self.ad, self.bd, self.cd = ad, bd[:, 0], cd[0]
        self.u = stage.v_min if u0 is None else min(max(u0, stage.v_min), stage.v_max)
        if stage.kind == "walking":
            # at rest at 0 µm: a walking drive has no static position for a voltage
            self.x = np.zeros(ad.shape[0])
            return
        self.lags = [np.exp(-self.dt / tau) for tau in self.act.creep.taus_s]
        self.h = 0.0
        xh = self._static(self.u)
        self.z = [xh] * len(self.lags)
        w0 = xh * (1.0 + sum(self.act.creep.gains))
        self.x = np.linalg.solve(np.eye(ad.shape[0]) - ad, self.bd * w0)

    def _static(self, u: float) -> float:
        p = self.act.hysteresis
        return p.d_um_per_v * (u + p.asymmetry_per_v * u * u) - self.h

    def output(self) -> float:
        """Displacement at the current sample [µm]."""
        return float(self.cd @ self.x)

    def advance(self, u_cmd: float) -> None:
        """Apply this sample's commanded voltage [V]."""
        p, st = self.act.hysteresis, self.stage
        u = min(max(u_cmd, st.v_min), st.v_max)
        if st.kind == "walking":
            self.u = u
            self.x = self.ad @ self.x + self.bd * float(_walking_drive(u, self.act))
            return
        du = u - self.u
        if du != 0.0:
            adk = (p.alpha * p.d_um_per_v) * (
                1.0 + p.rate_gain * np.tanh(abs(du) / self.dt / p.rate_ref_v_per_s)
            )
            c = 1.0 + p.width_slope_per_v * (u - 0.5 * du)
            self.h = _bw_substeps(self.h, du / st.substeps, adk, c, p, st.substeps)
        self.u = u
        xh = self._static(u)
        w = xh
        for i, (k_i, a) in enumerate(zip(self.act.creep.gains, self.lags, strict=True)):
            self.z[i] = a * self.z[i] + (1 - a) * xh
            w += k_i * self.z[i]
        self.x = self.ad @ self.x + self.bd * w

    def pack(self) -> np.ndarray:
        """Parameters and state in the layout of :mod:`piezoid.kernels` (plant 1 or 2)."""
        st, n = self.stage, self.ad.shape[0]
        mats = [*self.ad.ravel(), *self.bd, *self.cd]
        if st.kind == "walking":
            return np.array([2.0, n, st.v_min, st.v_max, self.act.reverse_gain, *mats, *self.x])
        p = self.act.hysteresis
        head = [1.0, n, len(self.lags), st.substeps, p.d_um_per_v, p.alpha, p.beta, p.gamma]
        head += [p.asymmetry_per_v, p.width_slope_per_v, p.rate_gain, p.rate_ref_v_per_s]
        head += [st.v_min, st.v_max, self.dt]
        creep = [*self.act.creep.gains, *self.lags]
        return np.array([*head, *mats, *creep, *self.x, self.u, self.h, *self.z], dtype=float)

    def unpack(self, v: np.ndarray) -> None:
        """Take the state back from a packed array the compiled loop has advanced."""
        n = self.ad.shape[0]
        if self.stage.kind == "walking":
            self.x = np.array(v[5 + n * n + 2 * n :][:n])
            return
        m = len(self.lags)
        px = 15 + n * n + 2 * n + 2 * m
        self.x = np.array(v[px : px + n])
        self.u, self.h = float(v[px + n]), float(v[px + n + 1])
        self.z = [float(z) for z in v[px + n + 2 : px + n + 2 + m]]
