"""Sensor and estimator protocols of the measurement path of :func:`mfi.sim.simulate`.

Each sensor runs on its own clock: a sensor of rate ``rate_hz > 0`` samples at
``t = m / rate_hz`` (m = 0, 1, ...); ``rate_hz = 0`` means one sample at each wingbeat
boundary.  A sample is computed from the true state ``x`` (13,) at its time and the specific
force ``a_b`` (3,) [m/s^2] in the body frame there (the aerodynamic force on the body divided by
its mass, gravity excluded: what an ideal accelerometer at the centre of mass reads).  Inside a
wingbeat both are interpolated linearly between the RK4 step boundaries (the quaternion
renormalised).  At each wingbeat boundary ``t_k`` the flight loop hands the estimator, per
sensor, the :class:`Samples` taken in ``(t_{k-1}, t_k]`` (at ``t_0 = 0``: the sample at 0), and
feeds the estimate to the controller::

    s_i = sensor_i.init(rng_i)                                  # once per flight
    y_i, s_i = sensor_i.measure(t, x(t), s_i, rng_i, a_b(t))    # at each of its clock times
    x_hat, e = estimator.update(t_k, {name_i: Samples_i}, u_prev, e)   # each boundary
    params, c = controller.update(x_hat, c)

Latency is the sensor's own business (a delay line in its memory): the sample returned at ``t``
is what is *available* at ``t``.  A sample may hold NaN where the sensor has no reading (a
ground-looking sensor without the ground in view); estimators skip such samples.  ``rng_i`` is
sensor ``i``'s own :class:`numpy.random.Generator`, seeded from the flight's seed and the
sensor's position in the list, so adding a sensor does not change the others' noise.
``u_prev`` is the parameter set (4,) flown in the wingbeat that just ended, or None at the
start.  The record keeps every sample (:attr:`mfi.sim.FlightRecord.measurements`) and the
estimates next to the true states.

A sensor also says what it measures, so that no module needs its type: ``measures`` (names of
:data:`QUANTITIES`), ``layout`` (how its sample reads, a name of :data:`LAYOUTS`), its expected
value ``expected(x, a_b)`` (the reading without noise, bias, delay or low-pass) and the white
noise of one sample ``white_sigma(dt)``.  The estimators build on these alone: the EKF uses any
sensor, those of a layout it has no direct form for through ``expected`` and its Jacobian by
forward differences; the complementary filter refuses, in one line, a sensor of a layout it
cannot read.  Optional attributes the estimators read where a sensor has them: ``latency_s``
(0), ``bandwidth_hz`` (a first-order low-pass they undo; inf: none), ``bias`` and
``bias_walk_density`` (the EKF estimates the bias of a sensor that has one), ``angular`` (the
reading is an angle: residuals are wrapped), ``exact`` (True: the sample is the true state
itself, so a suite of that sensor alone flies without a measurement path).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from mfi.sensing.quantities import EXPECTED, LAYOUTS, QUANTITIES

# the type of the samples a flight records, defined with the records (below the sensors)
from mfi.sim.record import Samples

__all__ = ["Sensor", "Estimator", "Samples", "QUANTITIES", "LAYOUTS", "EXPECTED"]


@runtime_checkable
class Sensor(Protocol):
    """A sensor: ``name`` (key of its samples), ``size`` (length of one sample),
    ``rate_hz`` (samples per second on its own clock, 0: one per wingbeat boundary),
    ``measures`` (a frozen set of names of :data:`QUANTITIES`) and ``layout`` (a name of
    :data:`LAYOUTS`: how its sample reads; ``"expected"``: through :meth:`expected` only)."""

    name: str
    size: int
    rate_hz: float
    measures: frozenset
    layout: str

    def expected(self, x: np.ndarray, a_b: np.ndarray) -> np.ndarray:
        """The ideal reading (size,) of the true state ``x`` (13,) and the body-frame specific
        force ``a_b`` (3,) [m/s^2]: no noise, bias, scale error, delay or low-pass; NaN where
        the sensor has no reading."""
        ...

    def white_sigma(self, dt: float) -> np.ndarray:
        """Standard deviations of one sample's white noise at the sample interval ``dt`` [s],
        in the reading's units (for the layouts ``state`` and ``pose`` in the error
        coordinates, :data:`LAYOUTS`)."""
        ...

    def init(self, rng: np.random.Generator) -> Any:
        """The sensor's memory at the start of a flight (bias, delay line, ...)."""
        ...

    def measure(self, t_s: float, x: np.ndarray, s: Any, rng: np.random.Generator,
                a_b: np.ndarray) -> tuple[np.ndarray, Any]:
        """Sample (size,) available at ``t_s`` [s] from the true state ``x`` (13,) and the
        body-frame specific force ``a_b`` (3,) [m/s^2] at ``t_s``; and the next memory."""
        ...


@runtime_checkable
class Estimator(Protocol):
    """A state estimator: samples in, an estimate of the state (13,) out."""

    name: str

    def init(self) -> Any:
        """The estimator's memory at the start of a flight."""
        ...

    def update(self, t_s: float, y: dict[str, Samples], u_prev: np.ndarray | None,
               e: Any) -> tuple[np.ndarray, Any]:
        """State estimate (13,) at the wingbeat boundary ``t_s`` from the samples taken since
        the previous boundary, and the next memory."""
        ...
