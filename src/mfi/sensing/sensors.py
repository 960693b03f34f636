"""Inertial and external sensors: rate gyro (and the haltere preset of it), accelerometer,
compass, motion capture; and an estimator that builds the state from motion capture and a gyro.

Every sensor follows :class:`mfi.sensing.protocol.Sensor`; its memory is immutable (tuples,
arrays never written to) and a new one is returned by each ``measure``.  The rate gyro, the
accelerometer and the compass share the error chain of :mod:`mfi.sensing.channel` (rate,
latency, bandwidth, noise, bias and its random walk, scale error, full scale).  Every error
magnitude of the classes defaults to zero, an ideal sensor (assumed: the classes model no
particular device); the suites of :mod:`mfi.sensing.suites` give sourced or stated values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mfi.errors import MfiInputError
from mfi.rotations import (  # the three quaternion helpers re-exported
    euler_from_quat,
    quat_from_rotvec,
    quat_multiply,
    rotation_angle,
)
from mfi.sensing.channel import (
    NOMINAL_RATE_HZ,
    ChainSensor,
    check_scalar,
    delay_at,
    delay_push,
)
from mfi.sensing.protocol import Samples
from mfi.sensing.quantities import POSE_POS, POSE_QUAT
from mfi.slots import N_STATE, OMEGA, POS, QUAT, VEL

__all__ = ["RateGyro", "Haltere", "Accelerometer", "MotionCapture", "Compass",
           "MocapGyroEstimator", "quat_multiply", "quat_from_rotvec", "rotation_angle",
           "NOMINAL_RATE_HZ"]


@dataclass(frozen=True)
class RateGyro(ChainSensor):
    """A three-axis rate gyro: ``h(x) = omega_b`` (3,) [rad/s] through the error chain of
    :mod:`mfi.sensing.channel` (noise density in rad/s/sqrt(Hz), bias walk in rad/s/sqrt(s))."""

    name: str = "gyro"
    size = 3
    measures = frozenset({"rates"})
    layout = "body_rate"

    def expected(self, x, a_b):
        return np.asarray(x, dtype=float)[OMEGA]


@dataclass(frozen=True)
class Haltere(RateGyro):
    """Halteres as a rate gyro: they beat with the wings and sense the Coriolis force, so the
    demodulated rate is available once per beat, phase-locked to the wingbeat, and low-passed.

    Defaults: one sample at each wingbeat boundary (``rate_hz = 0``: the haltere's clock is the
    wingbeat); ``bandwidth_hz`` half the reference preset's hover frequency
    (:data:`~mfi.sensing.channel.NOMINAL_RATE_HZ` / 2 = 64.8 Hz; assumed: the Nyquist limit of
    a sensor that yields one rate reading per beat); no noise or bias (assumed; see the
    ``onboard`` suite for stated values).
    """

    rate_hz: float = 0.0
    bandwidth_hz: float = NOMINAL_RATE_HZ / 2
    name: str = "haltere"


@dataclass(frozen=True)
class Accelerometer(ChainSensor):
    """A three-axis accelerometer at the centre of mass: ``h = a_b`` (3,) [m/s^2], the
    specific force in B (aerodynamic force over mass, gravity excluded), through the error chain
    (noise density in m/s^2/sqrt(Hz)).  Within a wingbeat the specific force oscillates at the
    wingbeat frequency and its harmonics (flapping vibration); sampled above the wingbeat rate
    the accelerometer sees that vibration, which is why it is a poor attitude sensor here."""

    name: str = "accel"
    size = 3
    measures = frozenset({"specific_force"})

    def expected(self, x, a_b):
        return np.asarray(a_b, dtype=float)


@dataclass(frozen=True)
class Compass(ChainSensor):
    """Heading: ``h = yaw`` [rad], the ZYX yaw of the attitude, through the error chain (noise
    per sample ``noise_sigma`` [rad], ``bias`` [rad], ...); the reading is wrapped into
    (-pi, pi] and its low-pass works on wrapped differences."""

    name: str = "compass"
    size = 1
    angular = True
    measures = frozenset({"heading"})
    layout = "heading"

    def expected(self, x, a_b):
        return np.array([float(euler_from_quat(np.asarray(x, dtype=float)[QUAT])[2])])

    def _post(self, y):
        return math.pi - (math.pi - y) % (2.0 * math.pi)  # wrap into (-pi, pi]


@dataclass(frozen=True)
class MotionCapture:
    """Motion capture: position (3,) [m] in W and attitude quaternion (4,), ``y = (p, q)``.

    Position gets white noise ``N(0, position_sigma_m^2)`` per axis; the attitude is rotated by
    a small random rotation ``q_meas = q_true (x) exp(r / 2)`` with rotation vector
    ``r ~ N(0, attitude_sigma_rad^2 I)`` (in B), so ``E[angle^2] = 3 attitude_sigma_rad^2``.
    ``rate_hz`` is the frame rate (0: one frame per wingbeat boundary); ``latency_s`` delays
    the pose through the delay line of :mod:`mfi.sensing.channel` (the first pose until the
    delay has passed), with fresh noise on each frame.  Defaults (assumed: an ideal,
    immediate system): zero noise, zero latency.

    Memory: ``(t_prev or None, delay line)``.
    """

    position_sigma_m: float = 0.0
    attitude_sigma_rad: float = 0.0
    rate_hz: float = 0.0
    latency_s: float = 0.0
    nominal_rate_hz: float = NOMINAL_RATE_HZ
    name: str = "mocap"
    size = 7
    measures = frozenset({"position", "attitude"})
    layout = "pose"

    def __post_init__(self) -> None:
        for f in ("position_sigma_m", "attitude_sigma_rad", "rate_hz", "latency_s"):
            object.__setattr__(self, f, check_scalar(getattr(self, f), f"MotionCapture.{f}"))
        object.__setattr__(self, "nominal_rate_hz", check_scalar(
            self.nominal_rate_hz, "MotionCapture.nominal_rate_hz", strict=True))

    interval = ChainSensor.interval

    def expected(self, x, a_b=None):
        """``(p, q / |q|)`` (7,) of the state ``x``."""
        x = np.asarray(x, dtype=float)
        return np.r_[x[POS], x[QUAT] / np.linalg.norm(x[QUAT])]

    def white_sigma(self, dt: float) -> np.ndarray:
        """(6,): ``position_sigma_m`` per axis, ``attitude_sigma_rad`` per rotation axis."""
        return np.r_[[self.position_sigma_m] * 3, [self.attitude_sigma_rad] * 3]

    def init(self, rng: np.random.Generator) -> tuple:
        return (None, ())

    def measure(self, t_s, x, s, rng, a_b=None):
        t_prev, line = s
        dt = self.interval(t_s, t_prev)
        line = delay_push(line, t_s, x, np.zeros(3), self.latency_s, dt)
        xd, _ = delay_at(line, float(t_s) - self.latency_s, dt)
        y = np.r_[xd[POS], xd[QUAT] / np.linalg.norm(xd[QUAT])]
        y[POSE_POS] += self.position_sigma_m * rng.standard_normal(3)
        dq = quat_from_rotvec(self.attitude_sigma_rad * rng.standard_normal(3))
        q = quat_multiply(y[POSE_QUAT], dq)
        y[POSE_QUAT] = q / np.linalg.norm(q)
        return y, (float(t_s), line)


def _latest(y: dict, key: str, who: str) -> Samples:
    try:
        return y[key]
    except KeyError:
        raise MfiInputError(f"estimator {who!r} needs a sensor named {key!r}; the sensors are "
                            f"{sorted(y)}") from None


@dataclass(frozen=True)
class MocapGyroEstimator:
    """The state (13,) from motion capture (position, attitude) and a rate gyro (rates).

    Position and attitude are the latest motion-capture frame, the rates the latest gyro
    sample.  Velocity is the backward difference of motion-capture positions over about
    ``velocity_window_s``: from the latest frame back to the earlier frame whose age is
    nearest the window (among those of the last one and a half windows; zero at the first
    frame), so it lags the true
    velocity by about half the window and averages the position noise over it (its standard
    deviation is ``sqrt(2) sigma_p / window``).  The default window is one wingbeat at the
    reference hover frequency (``NOMINAL_RATE_HZ``, 129.67 Hz): a frame-to-frame difference
    would also see the velocity's swing within the wingbeat.  With one frame per wingbeat
    boundary it is the difference of successive frames.  A wingbeat without a new frame or gyro
    sample keeps the previous values.  No other filtering: noise passes straight through.

    Memory: ``(frames, x_prev (13,))``, ``frames`` a tuple of ``(t, p (3,))`` spanning one and
    a half windows, or ``None`` before the first frame.
    """

    mocap: str = "mocap"
    gyro: str = "gyro"
    velocity_window_s: float = 1.0 / NOMINAL_RATE_HZ
    name: str = "mocap-gyro"

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity_window_s", check_scalar(
            self.velocity_window_s, "MocapGyroEstimator.velocity_window_s", strict=True))

    def init(self) -> None:
        return None

    def update(self, t_s, y, u_prev, e):
        m, g = _latest(y, self.mocap, self.name), _latest(y, self.gyro, self.name)
        mt, my = np.asarray(m.t_s, dtype=float), np.asarray(m.y, dtype=float)
        gy = np.asarray(g.y, dtype=float)
        if my.shape[1:] != (7,) or gy.shape[1:] != (3,):
            raise MfiInputError(f"estimator {self.name!r} needs (7,) motion-capture and (3,) "
                                f"gyro samples, got {my.shape[1:]} and {gy.shape[1:]}")
        if e is None and (len(mt) == 0 or len(gy) == 0):
            raise MfiInputError(f"estimator {self.name!r} needs a motion-capture frame and a "
                                "gyro sample at the start of the flight")
        frames, x = ((), np.zeros(N_STATE)) if e is None else (e[0], e[1].copy())
        if len(gy):
            x[OMEGA] = gy[-1]
        if len(mt) == 0:
            return x, (frames, x.copy())
        frames = frames + tuple((float(t), my[k, POSE_POS].copy()) for k, t in enumerate(mt))
        t_last, w = frames[-1][0], self.velocity_window_s
        while len(frames) >= 3 and t_last - frames[1][0] >= 1.5 * w:
            frames = frames[1:]  # keep what spans one and a half windows
        x[POS] = my[-1, POSE_POS]
        x[QUAT] = my[-1, POSE_QUAT] / np.linalg.norm(my[-1, POSE_QUAT])
        if len(frames) >= 2:  # the older frame whose age is nearest the window
            t0, p0 = min(frames[:-1], key=lambda f: abs(t_last - f[0] - w))
            x[VEL] = (frames[-1][1] - p0) / (t_last - t0)
        return x, (frames, x.copy())
