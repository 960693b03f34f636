"""The hover orbit and the wingbeat map linearised about it, as values.

:func:`mfi.sim.trim.find_trim` and :func:`mfi.sim.trim.linearize` compute them by flying
wingbeats; the types live here, apart from the flight loop, so that the compiled laws
(:mod:`mfi.control.lqr`, imported by the simulator's kernel) can name them without importing
the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mfi.rotations import euler_from_quat
from mfi.slots import QUAT

__all__ = ["Trim", "Linearization"]


@dataclass(frozen=True)
class Trim:
    """Periodic hover orbit at wingbeat boundaries.

    Attributes
    ----------
    state : (13,) state at the start of each wingbeat of the orbit (position 0, yaw 0).
    params : (4,) ``(alpha_r, alpha_l, gamma, f)`` that keep it.
    residual : float, largest error of ``F(x*, u*) - x*`` in error coordinates.
    """

    state: np.ndarray
    params: np.ndarray
    residual: float

    @property
    def attitude_rad(self) -> np.ndarray:
        return euler_from_quat(self.state[QUAT])


@dataclass(frozen=True)
class Linearization:
    """``e_{k+1} = A e_k + B (u_k - u*)`` in the error coordinates about a trim orbit.

    Attributes
    ----------
    A : (12, 12).  B : (12, 4).  trim : Trim.
    """

    A: np.ndarray
    B: np.ndarray
    trim: Trim
