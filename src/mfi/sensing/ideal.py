"""The simplest sensors and estimator: the full state, exact or with white Gaussian noise."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from mfi.errors import MfiInputError
from mfi.slots import N_STATE, OMEGA, QUAT, VEL

#: what a full-state sensor measures
_STATE_MEASURES = frozenset({"position", "velocity", "attitude", "rates"})

__all__ = ["IdealStateSensor", "NoisyStateSensor", "FullStateEstimator"]


@dataclass(frozen=True)
class IdealStateSensor:
    """Measures the exact state (13,): what every controller saw before sensing existed.

    ``exact``: a suite of this sensor alone flies without a measurement path."""

    name: str = "state"
    size: int = N_STATE
    rate_hz: float = 0.0  # one sample at each wingbeat boundary
    measures: ClassVar[frozenset] = _STATE_MEASURES
    layout: ClassVar[str] = "state"
    exact: ClassVar[bool] = True

    def expected(self, x, a_b=None) -> np.ndarray:
        return np.array(x, dtype=float)

    def white_sigma(self, dt: float) -> np.ndarray:
        return np.zeros(N_STATE - 1)

    def init(self, rng: np.random.Generator) -> None:
        return None

    def measure(self, t_s, x, s, rng, a_b=None):
        return np.array(x, dtype=float), s


@dataclass(frozen=True)
class NoisyStateSensor:
    """The state plus independent white Gaussian noise of standard deviation ``sigma`` (13,).

    The quaternion is renormalised after the noise is added.  ``sigma`` is in the state's units
    (m, m/s, 1, rad/s); there is no default value, since no real sensor measures the full state.
    """

    sigma: np.ndarray = field(default_factory=lambda: np.zeros(N_STATE))
    name: str = "state"
    size: int = N_STATE
    rate_hz: float = 0.0  # one sample at each wingbeat boundary
    measures: ClassVar[frozenset] = _STATE_MEASURES
    layout: ClassVar[str] = "state"

    def __post_init__(self) -> None:
        s = np.broadcast_to(np.asarray(self.sigma, dtype=float), (N_STATE,)).copy()
        if not np.all(np.isfinite(s) & (s >= 0)):
            raise MfiInputError("NoisyStateSensor.sigma must be 13 finite numbers >= 0")
        object.__setattr__(self, "sigma", s)

    def expected(self, x, a_b=None) -> np.ndarray:
        return np.array(x, dtype=float)

    def white_sigma(self, dt: float) -> np.ndarray:
        """(12,) in the error coordinates: the noise on the quaternion's vector part is about
        half the rotation angle's."""
        sig = self.sigma
        return np.r_[sig[:VEL.stop], 2.0 * sig[QUAT.start + 1:QUAT.stop], sig[OMEGA]]

    def init(self, rng: np.random.Generator) -> None:
        return None

    def measure(self, t_s, x, s, rng, a_b=None):
        y = np.asarray(x, dtype=float) + self.sigma * rng.standard_normal(N_STATE)
        y[QUAT] /= np.linalg.norm(y[QUAT])
        return y, s


@dataclass(frozen=True)
class FullStateEstimator:
    """Passes the latest full-state sample of sensor ``sensor`` through as the estimate."""

    sensor: str = "state"
    name: str = "full-state"

    def init(self) -> None:
        return None

    def update(self, t_s, y, u_prev, e):
        try:
            x = y[self.sensor]
        except KeyError:
            raise MfiInputError(f"estimator {self.name!r} needs a sensor named "
                                f"{self.sensor!r}; the sensors are {sorted(y)}") from None
        return np.array(x.latest(), dtype=float), e
