"""Inverse-model feedforward: from a desired displacement to a drive voltage."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from piezoid.errors import ParameterError

__all__ = ["Feedforward", "feedforward"]


@dataclass(frozen=True)
class Feedforward:
    """A feedforward drive.

    Attributes
    ----------
    u : ndarray
        Drive voltage after clamping to the amplifier range [V].
    reference : ndarray
        The reference actually used, after clamping to the model's range [µm].
    n_reference_clamped : int
        Reference samples outside the displacement range the model was identified on.
    n_drive_clamped : int
        Drive samples clamped to the amplifier range.
    """

    u: np.ndarray
    reference: np.ndarray
    n_reference_clamped: int
    n_drive_clamped: int


def feedforward(
    inverse_model: object,
    reference: np.ndarray,
    dt: float,
    *,
    v_range: tuple[float, float] = (0.0, 150.0),
    model_range: tuple[float, float] | None = None,
) -> Feedforward:
    """Run a reference through an inverse hysteresis model (``predict(x, dt)``).

    Parameters
    ----------
    inverse_model : object with ``predict(x, dt)``
        Displacement [µm] to voltage [V].
    reference : ndarray, shape (n,)
        Desired displacement [µm].
    dt : float
        Sample period [s].
    v_range : (float, float)
        Amplifier range [V]; the drive is clamped into it.
    model_range : (float, float), optional
        Displacement range the model was identified on [µm]; the reference is clamped
        into it (an inverse model extrapolates badly).
    """
    lo, hi = v_range
    if not hi > lo:
        raise ParameterError(f"amplifier range must have vmax > vmin, got {lo}:{hi}")
    r = np.asarray(reference, dtype=np.float64).ravel()
    n_ref = 0
    if model_range is not None:
        clipped = np.clip(r, model_range[0], model_range[1])
        n_ref = int(np.count_nonzero(clipped != r))
        r = clipped
    u_raw = inverse_model.predict(r, dt)  # type: ignore[attr-defined]
    u = np.clip(u_raw, lo, hi)
    return Feedforward(
        u=u,
        reference=r,
        n_reference_clamped=n_ref,
        n_drive_clamped=int(np.count_nonzero(u != u_raw)),
    )
