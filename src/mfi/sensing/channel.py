"""The error chain every sensor model shares: clock, delay line, low-pass, scale, bias, noise.

A sensor of this kind computes its ideal reading ``z = h(x, a_b)`` (size,) from the true state
and specific force, and turns it into a sample at time ``t`` as::

    (x_d, a_d) = inputs at t - latency_s          (delay line, linear interpolation)
    z          = (1 + scale_error) * h(x_d, a_d)
    z_f       += (1 - exp(-2 pi bandwidth_hz dt)) (z - z_f)   (first-order low-pass; z_f = z
                                                              at the first sample)
    b_w       += bias_walk_density * sqrt(dt) * n_w            (not at the first sample)
    y          = clip(z_f + bias + b_w + sigma * n, -full_scale, full_scale)
    sigma      = sqrt(noise_sigma^2 + noise_density^2 / dt)

with ``n_w, n ~ N(0, I)`` drawn in that order from the sensor's generator and ``dt`` the sample
interval: ``1 / rate_hz``, or for a sensor sampled at wingbeat boundaries (``rate_hz = 0``) the
time since its previous sample (``1 / nominal_rate_hz`` for the first).  The low-pass is the
exact discretisation of ``dz_f/dt = 2 pi bandwidth_hz (z - z_f)`` for an input held over each
interval.  The delay line keeps the inputs (time, state, specific force) of the last samples;
before the first sample's time plus the latency it holds the first input (the sensor reports
its first reading until the delay has passed), and a time within ``1e-9`` of an interval of a
stored sample counts as that sample's time, so a latency that is a whole number of intervals
delays the inputs exactly.  A reading of NaN (the sensor has none, e.g. the ground out of view)
stays NaN and restarts the low-pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from mfi.body import interpolate_state
from mfi.errors import MfiInputError
from mfi.rotations import quat_from_rotvec, quat_multiply, rotation_angle  # re-exported
from mfi.sensing.quantities import EXPECTED

__all__ = ["NOMINAL_RATE_HZ", "ChainSensor", "quat_multiply", "quat_from_rotvec",
           "rotation_angle", "interpolate_state", "delay_push", "delay_at", "check_scalar",
           "check_vector"]

#: The hover frequency of the reference preset ``mfi``, ``f0 = sqrt(m g / a)`` = 129.67 Hz to
#: 0.01 Hz (docs/model.md, "hover frequency"): the sensors' one copy of it, the wingbeat rate
#: they assume where no model is at hand (the first interval of a boundary-sampled sensor, the
#: haltere's default bandwidth and the ``onboard`` suite's, the mocap-gyro velocity window).
#: Outputs were computed with this rounded value, so it is not derived from a model.
NOMINAL_RATE_HZ = 129.67
_SNAP = 1e-9  # fraction of a sample interval within which two times count as equal


def delay_push(line: tuple, t_s: float, x: np.ndarray, a_b: np.ndarray, latency_s: float,
               dt: float) -> tuple:
    """Delay line ``line`` (a tuple of ``(t, x, a_b)``, oldest first) with the new input
    appended and the entries no longer needed to reach back ``latency_s`` dropped."""
    line = line + ((float(t_s), np.array(x, dtype=float), np.array(a_b, dtype=float)),)
    t_d = float(t_s) - latency_s + _SNAP * dt
    while len(line) >= 2 and line[1][0] <= t_d:
        line = line[1:]
    return line


def delay_at(line: tuple, t_s: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The inputs ``(x (13,), a_b (3,))`` at time ``t_s`` from a delay line (see module)."""
    t0, x0, a0 = line[0]
    if t_s <= t0 + _SNAP * dt or len(line) == 1:
        return x0, a0
    t1, x1, a1 = line[1]
    if t_s >= t1 - _SNAP * dt:
        return x1, a1
    w = (t_s - t0) / (t1 - t0)
    return interpolate_state(x0, x1, w), a0 + w * (a1 - a0)


def check_scalar(value, what: str, lo: float = 0.0, strict: bool = False,
                 allow_inf: bool = False) -> float:
    """``value`` as a float ``>= lo`` (``> lo`` if strict), finite unless ``allow_inf``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise MfiInputError(f"{what} must be a number, got {value!r}") from None
    ok = (math.isfinite(v) or (allow_inf and v == math.inf)) and v >= lo and not (
        strict and v == lo)
    if not ok:
        raise MfiInputError(f"{what} must be a {'' if allow_inf else 'finite '}number "
                            f"{'>' if strict else '>='} {lo:g}, got {value!r}")
    return v


def check_vector(value, n: int, what: str, lo: float | None = None) -> np.ndarray:
    """``value`` (a number or ``n`` numbers) as a finite array (n,), each ``>= lo``."""
    try:
        v = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    except (TypeError, ValueError):
        raise MfiInputError(f"{what} must be one number or {n} numbers, got {value!r}") from None
    if not np.all(np.isfinite(v)) or (lo is not None and np.any(v < lo)):
        bound = "" if lo is None else f" >= {lo:g}"
        raise MfiInputError(f"{what} must be finite{bound}, got {value!r}")
    return v


@dataclass(frozen=True)
class ChainSensor:
    """Base of the sensor models: the error chain of the module docstring.

    Subclasses set ``size``, ``measures`` and ``layout`` (class attributes,
    :mod:`mfi.sensing.quantities`), give ``name`` a default and implement
    ``expected(x, a_b) -> z (size,)``.  Parameters (units those of the reading):

    rate_hz : samples per second on the sensor's clock, ``t = m / rate_hz``; 0: one sample at
        each wingbeat boundary.
    latency_s : delay of the inputs [s].
    bandwidth_hz : cut-off of the first-order low-pass [Hz]; ``inf``: none.
    noise_density : white noise density [unit / sqrt(Hz)].
    noise_sigma : white noise standard deviation per sample [unit] (adds in variance to the
        density term).
    bias : constant bias, one number or ``size`` numbers [unit].
    bias_walk_density : bias random walk density [unit / sqrt(s)].
    scale_error : scale factor error [1], one or ``size`` numbers.
    full_scale : the reading is clipped to ``[-full_scale, full_scale]`` [unit]; ``inf``: none.
    nominal_rate_hz : the rate assumed for the first sample of a boundary-sampled sensor [Hz].

    Memory: ``(t_prev or None, delay line, z_f or None, b_w (size,))``.
    """

    rate_hz: float = 0.0
    latency_s: float = 0.0
    bandwidth_hz: float = math.inf
    noise_density: float = 0.0
    noise_sigma: float = 0.0
    bias: np.ndarray | float = 0.0
    bias_walk_density: float = 0.0
    scale_error: np.ndarray | float = 0.0
    full_scale: float = math.inf
    nominal_rate_hz: float = NOMINAL_RATE_HZ
    name: str = "sensor"

    size = 0
    #: what the reading measures (names of :data:`mfi.sensing.quantities.QUANTITIES`)
    measures: ClassVar[frozenset] = frozenset()
    #: how the reading reads (:data:`mfi.sensing.quantities.LAYOUTS`); by default only
    #: through :meth:`expected`
    layout: ClassVar[str] = EXPECTED
    #: the reading is an angle [rad]: the low-pass works on wrapped differences
    angular = False

    def __post_init__(self) -> None:
        cls = type(self).__name__
        for f in ("rate_hz", "latency_s", "noise_density", "noise_sigma", "bias_walk_density"):
            object.__setattr__(self, f, check_scalar(getattr(self, f), f"{cls}.{f}"))
        for f in ("bandwidth_hz", "full_scale"):
            object.__setattr__(self, f, check_scalar(getattr(self, f), f"{cls}.{f}",
                                                     strict=True, allow_inf=True))
        object.__setattr__(self, "nominal_rate_hz", check_scalar(
            self.nominal_rate_hz, f"{cls}.nominal_rate_hz", strict=True))
        object.__setattr__(self, "bias", check_vector(self.bias, self.size, f"{cls}.bias"))
        object.__setattr__(self, "scale_error", check_vector(
            self.scale_error, self.size, f"{cls}.scale_error", lo=-1.0))
        if not (isinstance(self.name, str) and self.name):
            raise MfiInputError(f"{cls}.name must be a non-empty string, got {self.name!r}")

    def expected(self, x: np.ndarray, a_b: np.ndarray) -> np.ndarray:
        """The ideal reading ``h(x, a_b)`` (size,) (:class:`mfi.sensing.protocol.Sensor`)."""
        raise NotImplementedError

    def white_sigma(self, dt: float) -> np.ndarray:
        """Standard deviation (size,) of one sample's white noise at the interval ``dt`` [s]:
        ``sqrt(noise_sigma^2 + noise_density^2 / dt)`` (the module docstring)."""
        return np.full(self.size, math.sqrt(self.noise_sigma ** 2
                                            + self.noise_density ** 2 / dt))

    def init(self, rng: np.random.Generator) -> tuple:
        return (None, (), None, np.zeros(self.size))

    def interval(self, t_s: float, t_prev: float | None) -> float:
        """The sample interval ``dt`` [s] ending at ``t_s`` (see the module docstring)."""
        if t_prev is not None and not float(t_s) > t_prev:
            raise MfiInputError(f"sample times must increase, got {t_prev!r} then {t_s!r}")
        if self.rate_hz > 0:
            return 1.0 / self.rate_hz
        return 1.0 / self.nominal_rate_hz if t_prev is None else float(t_s) - t_prev

    def measure(self, t_s, x, s, rng, a_b=None):
        t_prev, line, zf, walk = s
        dt = self.interval(t_s, t_prev)
        a_b = np.zeros(3) if a_b is None else a_b
        line = delay_push(line, t_s, x, a_b, self.latency_s, dt)
        xd, ad = delay_at(line, float(t_s) - self.latency_s, dt)
        z = (1.0 + self.scale_error) * self.expected(xd, ad)
        if zf is None or math.isinf(self.bandwidth_hz) or not np.all(np.isfinite(zf)):
            zf = z
        else:
            d = z - zf
            if self.angular:
                d = (d + math.pi) % (2.0 * math.pi) - math.pi
            zf = zf - math.expm1(-2.0 * math.pi * self.bandwidth_hz * dt) * d
        if t_prev is not None:
            walk = walk + self.bias_walk_density * math.sqrt(dt) * rng.standard_normal(
                self.size)
        sigma = math.sqrt(self.noise_sigma ** 2 + self.noise_density ** 2 / dt)
        y = zf + self.bias + walk + sigma * rng.standard_normal(self.size)
        if not math.isinf(self.full_scale):
            y = np.clip(y, -self.full_scale, self.full_scale)
        return self._post(y), (float(t_s), line, zf, walk)

    def _post(self, y: np.ndarray) -> np.ndarray:
        return y
