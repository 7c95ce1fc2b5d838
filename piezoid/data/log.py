"""The log, reference and pose types that the readers return."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from piezoid.errors import DataError

#: Accepted spellings of each role, after the unit suffix is removed (lower case).
ROLE_NAMES: dict[str, tuple[str, ...]] = {
    "time": ("t", "time"),
    "input": ("u", "v", "voltage", "input"),
    "output": ("y", "x", "disp", "displacement", "output"),
    "frequency": ("frequency", "freq", "f"),
}


#: Relative sample-period spread above which a log is rejected (1 %).
JITTER_LIMIT = 0.01


@dataclass(frozen=True)
class Log:
    """One validated log sampled at a constant period.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time [s], uniformly spaced.
    u : ndarray, shape (n,) or (n, channels)
        Drive voltage [V] (mV and kV columns are converted; see ``units``).
    y : ndarray, shape (n,) or (n, channels)
        Displacement [µm] (nm, mm and m columns are converted; see ``units``).
    dt : float
        Sample period [s].
    columns : dict
        Role (``time``, ``input``, ``output``, ``frequency``) to the column name(s) used.
    units : dict
        Role to unit string.
    channels : tuple of str
        Channel names; ``("",)`` for a single-channel log.
    source : str
        File name the log came from.
    sha256 : str
        SHA-256 of the file's bytes.
    frequency_hz : ndarray or None
        Stepped-sine frequency [Hz] of each sample (0 outside segments), when present.
    resampled : bool
        True when the log was resampled onto a uniform grid (``allow_jitter``).
    warnings : tuple of str
        What the reader found doubtful (e.g. a span implausible for the unit).
    origin : str
        Where in the file the data came from when it holds several tables
        (``Table 2 at line 14``), else empty.
    """

    t: np.ndarray
    u: np.ndarray
    y: np.ndarray
    dt: float
    columns: dict[str, str | tuple[str, ...] | None]
    units: dict[str, str]
    channels: tuple[str, ...]
    source: str
    sha256: str
    frequency_hz: np.ndarray | None = None
    resampled: bool = False
    warnings: tuple[str, ...] = ()
    origin: str = ""

    @classmethod
    def from_arrays(
        cls,
        u: np.ndarray,
        y: np.ndarray,
        dt: float,
        *,
        source: str = "<arrays>",
        frequency_hz: np.ndarray | None = None,
    ) -> Log:
        """A single-channel log from in-memory arrays (from Python, not from a file).

        Parameters
        ----------
        u : ndarray, shape (n,)
            Drive voltage [V].
        y : ndarray, shape (n,)
            Displacement [µm].
        dt : float
            Sample period [s]; time starts at 0.
        source : str
            Name recorded in provenance (there is no file, so no hash: ``sha256`` is zeros).
        frequency_hz : ndarray, optional
            Stepped-sine frequency of each sample [Hz].
        """
        u = np.asarray(u, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if u.shape != y.shape or u.ndim != 1:
            raise ValueError(f"u and y must be 1-D of one length, got {u.shape} and {y.shape}")
        if not dt > 0:
            raise ValueError(f"dt must be > 0 s, got {dt}")
        return cls(
            t=np.arange(u.size) * dt,
            u=u,
            y=y,
            dt=float(dt),
            columns={"time": "t", "input": "u", "output": "y"},
            units={"time": "s", "input": "V", "output": "um", "frequency": "Hz"},
            channels=("",),
            source=source,
            sha256="0" * 64,
            frequency_hz=frequency_hz,
        )

    @property
    def n(self) -> int:
        """Number of samples."""
        return int(self.t.shape[0])

    @property
    def fs(self) -> float:
        """Sample rate [Hz]."""
        return 1.0 / self.dt

    @property
    def duration(self) -> float:
        """Time span of the log [s], ``(n - 1) * dt``."""
        return float(self.t[-1] - self.t[0])

    @property
    def n_channels(self) -> int:
        """Number of output channels."""
        return 1 if self.y.ndim == 1 else int(self.y.shape[1])

    def channel(self, name: str) -> Log:
        """Return the single-channel log of channel ``name``.

        Raises
        ------
        DataError
            When the log has no channel of that name.
        """
        if self.y.ndim == 1:
            if name in ("", self.channels[0]):
                return self
            raise DataError(f"{self.source}: has no channel {name!r} (it has one channel)")
        if name not in self.channels:
            raise DataError(
                f"{self.source}: has no channel {name!r}; channels are {', '.join(self.channels)}"
            )
        k = self.channels.index(name)
        u = self.u if self.u.ndim == 1 else self.u[:, k]
        cols = dict(self.columns)
        if isinstance(cols.get("input"), tuple):
            cols["input"] = cols["input"][k]
        cols["output"] = self.columns["output"][k]
        return replace(self, u=u, y=self.y[:, k], columns=cols, channels=(name,))

    def between(self, t0: float | None, t1: float | None) -> Log:
        """The samples with ``t0 <= t < t1`` [s] (either bound may be None).

        Raises
        ------
        DataError
            When no sample falls in the range.
        """
        lo = -np.inf if t0 is None else t0
        hi = np.inf if t1 is None else t1
        keep = (self.t >= lo) & (self.t < hi)
        if not keep.any():
            raise DataError(
                f"{self.source}: empty time range {t0}:{t1} s "
                f"(the log spans {self.t[0]:.6g} to {self.t[-1]:.6g} s)"
            )
        freq = None if self.frequency_hz is None else self.frequency_hz[keep]
        return replace(self, t=self.t[keep], u=self.u[keep], y=self.y[keep], frequency_hz=freq)

    def provenance(self) -> dict[str, object]:
        """Where this log came from, for an artifact's ``provenance`` field."""
        return {
            "file": self.source,
            "sha256": self.sha256,
            "columns": {k: list(v) if isinstance(v, tuple) else v for k, v in self.columns.items()},
            "dt_s": self.dt,
            "n": self.n,
            "channels": list(self.channels),
            "resampled": self.resampled,
        }


#: Accepted names of a reference column (after the unit suffix is removed).
REFERENCE_NAMES = ("ref", "reference", "r", "yd", "y_ref", "y_d", "x_d", "target", "desired")


@dataclass(frozen=True)
class Reference:
    """A desired trajectory sampled at a constant period.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Time [s].
    r : ndarray, shape (n,)
        Reference (µm for a displacement reference).
    dt : float
        Sample period [s].
    column : str
    unit : str
    source : str
    sha256 : str
    """

    t: np.ndarray
    r: np.ndarray
    dt: float
    column: str
    unit: str
    source: str
    sha256: str


@dataclass(frozen=True)
class Pose:
    """A tip-tilt-piston pose trajectory.

    Attributes
    ----------
    t : ndarray
        Time [s].
    pose : ndarray, shape (n, 3)
        Δz [µm], θx [rad], θy [rad].
    dt : float
    source, sha256 : str
    """

    t: np.ndarray
    pose: np.ndarray
    dt: float
    source: str
    sha256: str
