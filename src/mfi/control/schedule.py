"""Open loop as a controller: a fixed schedule of wing parameters, one row per wingbeat.

Compiled law data (:data:`LAYOUT`): the schedule flattened row by row, ``(N * 4,)``;
memory: the index of the next row, ``(1,)``.  Past the last row the parameters are NaN, which
stops the flight with :attr:`mfi.sim.FlightStatus.INVALID_PARAMS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mfi.control.protocol import CompiledLaw, Law, Layout, compiled_methods
from mfi.errors import MfiInputError
from mfi.jit import njit

__all__ = ["Schedule", "schedule_law", "LAW", "LAYOUT"]

#: The compiled law's data: the rows, flattened.
LAYOUT = Layout(("ROWS", None))
D = LAYOUT.at


@njit(cache=True)
def schedule_law(x, c, data, u, c_next):
    """Row ``c[0]`` of the flattened schedule ``data`` into ``u``; ``c_next = c + 1``."""
    base = D.ROWS + 4 * int(c[0])
    for i in range(4):
        u[i] = data[base + i] if base + 4 <= data.shape[0] else np.nan
    c_next[0] = c[0] + 1.0


@dataclass(frozen=True, eq=False)
class Schedule:
    """Wing parameters ``(alpha_r, alpha_l, gamma, f)`` per wingbeat, shape (N, 4).

    ``kinematics`` is None (the schedule flies whatever kinematics the model has) unless given.
    """

    params: np.ndarray
    kinematics: str | None = None
    name: str = "schedule"

    def __post_init__(self) -> None:
        p = np.ascontiguousarray(self.params, dtype=float)
        if p.ndim != 2 or p.shape[1] != 4:
            raise MfiInputError("schedule must have shape (N, 4): alpha_r, alpha_l, gamma, f")
        bad = ~(np.all(np.isfinite(p), axis=1) & (p[:, 3] > 0))
        if bad.any():
            j = int(np.argmax(bad))
            raise MfiInputError(f"schedule row {j} must be 4 finite numbers (alpha_r, alpha_l, "
                                f"gamma, f > 0), got {p[j].tolist()}")
        object.__setattr__(self, "params", p)

    @property
    def lo(self) -> np.ndarray:
        return self.params.min(axis=0) if len(self.params) else np.full(4, np.nan)

    @property
    def hi(self) -> np.ndarray:
        return self.params.max(axis=0) if len(self.params) else np.full(4, np.nan)

    @cached_property
    def law(self) -> CompiledLaw:
        return CompiledLaw(LAW, LAYOUT.pack(ROWS=self.params), c0=np.zeros(1))

    init, update = compiled_methods()


LAW = Law("schedule", schedule_law, "open loop: one row of wing parameters per wingbeat", LAYOUT)
