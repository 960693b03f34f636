"""How a flight ended: :class:`FlightStatus` and the sane envelope of the state."""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from mfi.jit import njit
from mfi.slots import N_STATE, POS0, VEL0

__all__ = ["FlightStatus", "MAX_DISTANCE_M", "MAX_SPEED_MPS", "envelope_code", "envelope_status",
           "params_valid"]

#: A flight farther than this from the origin has diverged [m] (assumed: 1 m is about 100 body
#: lengths, far outside any hover study).
MAX_DISTANCE_M = 1.0
#: A flight faster than this has diverged [m/s] (assumed: far above the flight speeds of
#: insects of this size).
MAX_SPEED_MPS = 10.0


class FlightStatus(IntEnum):
    """Why a flight ended; the value is the code the compiled kernels return."""

    OK = 0
    NONFINITE = 1
    TOO_FAR = 2
    TOO_FAST = 3
    INVALID_PARAMS = 4

    @property
    def ok(self) -> bool:
        """True for a flight that completed every wingbeat asked for."""
        return self is FlightStatus.OK

    @property
    def text(self) -> str:
        """One-line description (the ``status`` column of CSV output)."""
        return _TEXT[self]


_TEXT = {FlightStatus.OK: "ok",
         FlightStatus.NONFINITE: "diverged: non-finite state",
         FlightStatus.TOO_FAR: f"diverged: more than {MAX_DISTANCE_M:g} m from the origin",
         FlightStatus.TOO_FAST: f"diverged: faster than {MAX_SPEED_MPS:g} m/s",
         FlightStatus.INVALID_PARAMS: "stopped: the controller gave invalid parameters"}


@njit(cache=True)
def envelope_code(x):
    """Kernel status code of a state (13,): OK, NONFINITE, TOO_FAR or TOO_FAST."""
    for i in range(N_STATE):
        if not math.isfinite(x[i]):
            return 1
    if x[POS0] ** 2 + x[POS0 + 1] ** 2 + x[POS0 + 2] ** 2 > MAX_DISTANCE_M ** 2:
        return 2
    if x[VEL0] ** 2 + x[VEL0 + 1] ** 2 + x[VEL0 + 2] ** 2 > MAX_SPEED_MPS ** 2:
        return 3
    return 0


@njit(cache=True)
def params_valid(u):
    """True if wing parameters ``u`` (4,) are finite with a positive frequency."""
    for i in range(4):
        if not math.isfinite(u[i]):
            return False
    return u[3] > 0.0


def envelope_status(x: np.ndarray) -> FlightStatus:
    """The :class:`FlightStatus` of state ``x`` (13,): OK or why it is outside the envelope."""
    return FlightStatus(int(envelope_code(np.asarray(x, dtype=float))))
