"""Wind: the velocity of the air in the world frame, sampled for the flight loop.

A wind is any object with ``velocity_w(t_s, p_w) -> v_w``: times ``t_s`` of shape (K,) [s] and
positions ``p_w`` of shape (K, 3) [m] in, air velocities of shape (K, 3) [m/s] in W out.  Winds
add with ``+`` (:class:`WindSum`).  A wind whose velocity depends on position sets
``position_dependent = True``; the others are evaluated at the origin.

The flight loop does not call a wind at every integration step (that would leave compiled
code); it samples it once per flight onto a uniform time grid (:func:`sample_wind`, a
:class:`WindTable`) whose spacing is at most half the shortest RK4 step, and the kernel
interpolates linearly in time at every RK4 stage.  A position-dependent wind is sampled once per
wingbeat instead, on that wingbeat's half-step grid at the position where the wingbeat starts
(the body moves less than 8 mm in one wingbeat at 1 m/s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from mfi import limits
from mfi.errors import MfiInputError
from mfi.limits import MEMORY_FRACTION

__all__ = ["Wind", "WindBase", "SteadyWind", "WindSum", "WindTable", "sample_wind",
           "STILL_AIR"]


@runtime_checkable
class Wind(Protocol):
    """Air velocity in W as a function of time and position (see module docstring)."""

    def velocity_w(self, t_s: np.ndarray, p_w: np.ndarray) -> np.ndarray:
        """Air velocity (K, 3) [m/s] in W at times ``t_s`` (K,) [s], positions ``p_w`` (K, 3)."""
        ...


class WindBase:
    """Mixin that gives a wind ``+`` (composition by adding velocities)."""

    position_dependent: bool = False

    def __add__(self, other: Wind) -> WindSum:
        return WindSum((self, other))


@dataclass(frozen=True)
class SteadyWind(WindBase):
    """Constant wind ``v_w`` [m/s] in W (the same as :attr:`mfi.model.Model.wind_w`)."""

    v_w: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        v = np.asarray(self.v_w, dtype=float)
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise MfiInputError(f"a steady wind needs 3 finite components in m/s, got "
                                f"{self.v_w!r}")

    def velocity_w(self, t_s: np.ndarray, p_w: np.ndarray) -> np.ndarray:
        return np.tile(np.asarray(self.v_w, dtype=float), (len(np.atleast_1d(t_s)), 1))


@dataclass(frozen=True)
class WindSum(WindBase):
    """The sum of several winds."""

    parts: tuple

    @property
    def position_dependent(self) -> bool:  # type: ignore[override]
        return any(getattr(p, "position_dependent", False) for p in self.parts)

    def velocity_w(self, t_s: np.ndarray, p_w: np.ndarray) -> np.ndarray:
        return sum(np.asarray(p.velocity_w(t_s, p_w), dtype=float) for p in self.parts)

    def __add__(self, other: Wind) -> WindSum:
        return WindSum((*self.parts, other))


@dataclass(frozen=True)
class WindTable:
    """Wind sampled on a uniform time grid for the kernels.

    Attributes
    ----------
    t0_s : float
        Time of the first sample [s].
    dt_s : float
        Sample spacing [s].
    v_w : array, shape (M, 3)
        Air velocity in W [m/s] at ``t0_s + i dt_s``.  ``M = 0`` is still air (the kernel adds
        nothing) and ``M = 1`` a constant wind.  Beyond the last sample the last value holds.
    """

    t0_s: float
    dt_s: float
    v_w: np.ndarray


#: The table of still air: nothing is added to the model's steady wind.
STILL_AIR = WindTable(0.0, 1.0, np.zeros((0, 3)))


#: Bytes a row of a sampled wind takes at the peak of :func:`sample_wind` (measured with
#: ``tracemalloc`` for Dryden turbulence: 165 bytes; the times, the positions, the velocities
#: and the filters' noise and states, where the table keeps 24).
TABLE_ROW_BYTES = 170


def _table_rows(duration_s: float, dt_s: float) -> int:
    """Rows of a wind table over ``duration_s`` every ``dt_s``, refused before anything is
    allocated when they do not fit the memory a run may use
    (:data:`mfi.limits.MEMORY_FRACTION` of the machine's)."""
    rows = float(np.ceil(duration_s / dt_s)) + 2
    have = limits.physical_memory_bytes()  # looked up at each call: tests set a machine's size
    if rows * TABLE_ROW_BYTES > MEMORY_FRACTION * have:
        fit = MEMORY_FRACTION * have / TABLE_ROW_BYTES * dt_s
        raise MfiInputError(f"the wind over a flight of up to {duration_s:.4g} s, sampled every "
                            f"{dt_s:.3g} s, is {rows:.3g} rows, "
                            f"about {rows * TABLE_ROW_BYTES / 2 ** 30:.3g} GiB while it is drawn,"
                            f" more than {MEMORY_FRACTION:.0%} of this machine's "
                            f"{have / 2 ** 30:.3g} GiB; fly fewer wingbeats (a gust or "
                            f"turbulence fits flights of up to about {fit:.3g} s)")
    return int(rows)


def sample_wind(wind: Wind | None, duration_s: float, dt_s: float, t0_s: float = 0.0,
                p_w=(0.0, 0.0, 0.0)) -> WindTable:
    """Sample ``wind`` every ``dt_s`` from ``t0_s`` over ``duration_s`` at position ``p_w``.

    A :class:`SteadyWind` gives a one-row table (exactly constant in the kernel), ``None`` the
    still-air table.
    """
    if wind is None:
        return STILL_AIR
    if not hasattr(wind, "velocity_w"):
        raise MfiInputError(f"wind must have a velocity_w(t_s, p_w) method, got {wind!r}")
    if isinstance(wind, SteadyWind):
        return WindTable(t0_s, dt_s, np.asarray(wind.v_w, dtype=float)[None, :].copy())
    if not (duration_s >= 0 and dt_s > 0 and np.isfinite(duration_s)):
        raise MfiInputError("the wind needs a finite flight duration and a positive sample step")
    m = _table_rows(duration_s, dt_s)
    t = t0_s + dt_s * np.arange(m)
    v = np.asarray(wind.velocity_w(t, np.tile(np.asarray(p_w, dtype=float), (m, 1))),
                   dtype=float)
    if v.shape != (m, 3) or not np.all(np.isfinite(v)):
        raise MfiInputError(f"{type(wind).__name__}.velocity_w must return finite values of "
                            f"shape (K, 3), got shape {v.shape}")
    return WindTable(t0_s, dt_s, np.ascontiguousarray(v))
