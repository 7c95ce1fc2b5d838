"""What a controller design predicts, as a typed view of a controller artifact's section."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ["Prediction"]


@dataclass(frozen=True)
class Prediction:
    """The ``predicted`` section of a controller artifact.

    Attributes
    ----------
    model : dict
        Figures predicted on the design model (the reduced plant the gains were matched
        to), e.g. ``closed_loop_poles`` (rad/s); empty when the method predicts none.
    full : dict
        Figures predicted on the full identified plant, e.g. ``bandwidth_hz`` [Hz],
        ``gain_margin_db`` [dB], ``phase_margin_deg`` [deg]; empty when not computed.
        Its ``sampled`` entry: the sampled loop with the plant's dead time.
    measured : dict
        The loop on the plant's measured points (:mod:`piezoid.design.measured`):
        ``gain_margin_db``, ``phase_margin_deg``, ``sensitivity_peak_db``,
        ``encirclements``, ``stable``, ``notes``; empty when the plant carries none.
    """

    model: dict[str, Any] = field(default_factory=dict)
    full: dict[str, Any] = field(default_factory=dict)
    measured: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def of(cls, controller: dict[str, Any]) -> Prediction:
        """The prediction of a controller artifact (or body); empty sections when absent."""
        section = controller.get("predicted") or {}
        return cls(
            model=dict(section.get("model") or {}),
            full=dict(section.get("full") or {}),
            measured=dict(section.get("measured") or {}),
        )

    @property
    def bandwidth_hz(self) -> float | None:
        """Closed-loop bandwidth on the full plant [Hz], or None when not computed."""
        return self.full.get("bandwidth_hz")

    @property
    def closed_loop_poles(self) -> list[complex]:
        """Closed-loop poles on the design model [rad/s] (empty when not predicted)."""
        return [complex(p["re"], p["im"]) for p in self.model.get("closed_loop_poles") or []]
