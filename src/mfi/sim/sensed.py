"""Where :func:`mfi.sim.simulate` finds the compiled form of a sensed flight.

The flight loop sits below the sensor models and estimators (``tests/test_layers.py``), so it
cannot import their compiled forms; the module that provides them
(:mod:`mfi.sensing.sensed_flight`) registers a function here when it is imported (the EKF's
factory imports it).  :func:`fly` asks each registered function in turn; each returns a
:class:`mfi.sim.FlightRecord` equal to the Python loop's, or None where it has no compiled form
of this flight's sensors, estimator, controller or model, and the flight then runs the Python
loop.

:data:`USE_COMPILED_SENSING` (or :func:`python_path` for a block of code) forces the Python
path, for tests and ``mfi bench``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["USE_COMPILED_SENSING", "register", "fly", "python_path"]

#: False: every sensed flight runs the Python loop.
USE_COMPILED_SENSING = True

_FLIERS: list[Callable] = []


def register(flier: Callable) -> Callable:
    """Add ``flier(model, P, x0, controller, N, wind_table, impulses, sensors, estimator,
    seed, record_within) -> FlightRecord | None`` (once)."""
    if flier not in _FLIERS:
        _FLIERS.append(flier)
    return flier


def fly(model, P, x0, controller, N, wind_table, impulses, sensors, estimator, seed,
        record_within):
    """The compiled sensed flight, or None (no compiled form, or the Python path forced)."""
    if not USE_COMPILED_SENSING:
        return None
    for flier in _FLIERS:
        rec = flier(model, P, x0, controller, N, wind_table, impulses, sensors, estimator,
                    seed, record_within)
        if rec is not None:
            return rec
    return None


@contextmanager
def python_path() -> Iterator[None]:
    """Within the block every sensed flight runs the Python loop."""
    global USE_COMPILED_SENSING
    before = USE_COMPILED_SENSING
    USE_COMPILED_SENSING = False
    try:
        yield
    finally:
        USE_COMPILED_SENSING = before
