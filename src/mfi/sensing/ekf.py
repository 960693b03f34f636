"""Extended Kalman filter of the full state at the sensor rates (``--estimator ekf``).

The filter estimates the smooth state ``x_bar`` of :mod:`mfi.sensing.process`, a gyro bias
(3,) and the bias of each other sensor that has one (ocelli, compass, ...; see
:func:`channels_of`); the attitude is a unit quaternion with a multiplicative error.  Error
state (15 + the sensor biases)::

    [dp (W), dv (W), dth (B: q = q_hat (x) exp(dth / 2)), dw (B), db (B), db_sensors]

At each wingbeat boundary ``t_k`` it receives the samples of ``(t_{k-1}, t_k]`` and the
parameters ``u`` flown there.  Every sample is processed at the time its inputs were taken,
``tau = t - latency``, in the order of those times: the filter predicts to ``tau`` (the
averaged model, one RK4 step; covariance ``P <- Phi P Phi^T + Q dt``, ``Phi = I + F dt +
(F dt)^2 / 2``) and updates there at that time's phase.  Since a delayed sample arrives after
later undelayed ones, the filter keeps its final state at the last boundary that the largest
latency has passed (:class:`Lag`) with the samples received since, and re-runs the wingbeats
from there to ``t_k`` at each boundary.  At ``t_k`` it hands over the full state
``x_bar (+) delta(1; u)`` (the boundary state the controller expects) and re-bases its smooth
state on the next wingbeat's phase 0.  See ``docs/sensing.md`` ("Estimators").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mfi.rotations import (
    quat_from_euler,
    quat_from_rotvec,
    quat_log,
    quat_multiply,
    rotation_matrix,
    skew,
)
from mfi.sensing.process import (
    E_OMEGA,
    E_POS,
    E_ROT,
    E_VEL,
    N_ERROR,
    HoverProcess,
    wingbeat_deviation,
    wrap_angle,
)
from mfi.sensing.quantities import LEFT_OUT_BY_FILTERS, POSE_POS, POSE_QUAT, check_declared
from mfi.slots import N_STATE, OMEGA, POS, POS0, QUAT, QUAT0, VEL

__all__ = ["ExtendedKalmanFilter", "EKFMemory", "Lag", "Channel", "channels_of",
           "undo_lowpass", "initial_guess", "sample_events", "measured_events"]

N_ERR = N_ERROR + 3  # the error state: [dp, dv, dth, dw] (N_ERROR) and the gyro bias (3)
E_GYRO_BIAS = slice(N_ERROR, N_ERR)  # the gyro bias in the error state
B_GYRO = slice(0, 3)  # the gyro bias in the biases (after it: the sensors' own)
_PV = slice(POS0, VEL.stop)  # position and velocity in the state
#: the layouts the EKF reads directly; every other one through the sensor's ``expected``
DIRECT = ("state", "pose", "body_rate")
SIGMA_FLOOR = 1e-9  # [SI] smallest noise standard deviation a sample is given
_CONJ = np.r_[1.0, -1.0, -1.0, -1.0]


@dataclass(frozen=True)
class Channel:
    """How the filters read one sensor.

    kind : the sensor's layout where the EKF reads it directly (:data:`DIRECT`): ``"state"``
        (13: the full state), ``"pose"`` (7: position, quaternion), ``"body_rate"`` (3: body
        rate plus bias); else ``"reading"`` (any other sensor, through its expected value
        ``h(x)``, Jacobian by forward differences).
    sigma : standard deviation of one sample's white noise (the sensor's ``white_sigma``:
        (size,), for ``state`` and ``pose`` (12,) and (6,) in the error coordinates).
    lowpass_hz : the sensor's first-order low-pass (``inf``: none), undone before use.
    bias_at : index in the error state of the first component of the sensor's own bias
        (``kind = "reading"``), estimated by the EKF; -1: none (the sensor has no bias).
    bias_sigma : prior standard deviation of each component of that bias [unit of reading]:
        the RMS of the sensor's configured bias (the filter knows the bias's size, not its
        value or sign).  bias_walk : its random walk density [unit / sqrt(s)].
    """

    name: str
    kind: str
    size: int
    sigma: np.ndarray
    latency_s: float = 0.0
    lowpass_hz: float = math.inf
    angular: bool = False
    sensor: object = None
    bias_at: int = -1
    bias_sigma: float = 0.0
    bias_walk: float = 0.0

    def lowpass_pole(self, dt: float) -> float:
        """``a = exp(-2 pi f_c dt)`` of the sensor's discrete low-pass over ``dt`` [s]."""
        return 0.0 if math.isinf(self.lowpass_hz) else math.exp(-2 * math.pi * self.lowpass_hz
                                                                 * dt)


def channels_of(sensors, wingbeat_hz: float,
                leave_out: frozenset = LEFT_OUT_BY_FILTERS) -> tuple[Channel, ...]:
    """The :class:`Channel` of each sensor the filters use, from the sensors' declarations
    alone (:class:`mfi.sensing.protocol.Sensor`: ``layout``, ``measures``, ``white_sigma`` and
    the optional ``latency_s``, ``bandwidth_hz``, ``bias``, ``bias_walk_density``,
    ``angular``).  A sensor that measures nothing but quantities in ``leave_out`` is left out
    (the accelerometer: the flapping vibration swamps the attitude information in its reading).
    The layouts ``state``, ``pose`` and ``body_rate`` are read directly (:data:`DIRECT`); every
    other sensor through its ``expected`` (kind ``"reading"``), and if it has a bias (constant
    or walking) its bias gets a place in the EKF's error state after the gyro bias
    (``bias_at``, in sensor order)."""
    out, n_bias = [], 0
    for s in sensors:
        rate = float(getattr(s, "rate_hz", 0.0))
        dt = 1.0 / (rate if rate > 0 else wingbeat_hz)
        lat = float(getattr(s, "latency_s", 0.0))
        bw = float(getattr(s, "bandwidth_hz", math.inf))
        check_declared(s)
        if s.measures and s.measures <= leave_out:
            continue
        kind = s.layout if s.layout in DIRECT else "reading"
        if kind == "state":
            out.append(Channel(s.name, kind, N_STATE, s.white_sigma(dt), sensor=s))
        elif kind == "pose":
            out.append(Channel(s.name, kind, int(s.size), s.white_sigma(dt), lat, sensor=s))
        elif kind == "body_rate":
            out.append(Channel(s.name, kind, int(s.size), s.white_sigma(dt), lat, bw,
                               sensor=s))
        else:
            size = int(s.size)
            b_sig = float(np.sqrt(np.mean(np.square(getattr(s, "bias", 0.0)))))
            walk = float(getattr(s, "bias_walk_density", 0.0))
            at = -1
            if b_sig > 0.0 or walk > 0.0:
                at, n_bias = N_ERR + n_bias, n_bias + size
            out.append(Channel(s.name, kind, size, s.white_sigma(dt), lat, bw,
                               bool(getattr(s, "angular", False)), sensor=s, bias_at=at,
                               bias_sigma=b_sig, bias_walk=walk))
    return tuple(out)


class EKFMemory(NamedTuple):
    """The filter between two boundaries, as handed over at ``t_s``: time [s], smooth state
    (13,), biases (n_err - 12,: the gyro's, then the sensors' of :func:`channels_of`),
    covariance (n_err, n_err), the last raw sample of each low-passed sensor (for undoing its
    low-pass), the number of boundaries seen, the time of the first one (the flight's start: a
    sensor's delay line reaches no further back), the deviation table of the wingbeat just
    flown and the final state the next boundary re-runs from (:class:`Lag`)."""

    t_s: float
    xbar: np.ndarray
    bias: np.ndarray
    P: np.ndarray
    last: dict
    k: int
    t_start: float
    table: np.ndarray | None = None
    lag: Lag | None = None


class Lag(NamedTuple):
    """The filter's final state at the boundary ``t_s``: every sample measured at or before
    ``t_s`` has been processed (its latency has passed), so this state is never revised.
    ``prev_table``: the deviation table of the wingbeat that ends at ``t_s``; ``wingbeats``:
    ``(t_j, u_j, table_j)`` of the wingbeats flown since, in order (start [s], parameters (4,),
    deviation table or None); ``pending``: the samples measured after ``t_s`` received so far,
    as :func:`measured_events` gives them."""

    t_s: float
    xbar: np.ndarray
    bias: np.ndarray
    P: np.ndarray
    last: dict
    prev_table: np.ndarray | None
    wingbeats: tuple
    pending: tuple


@dataclass(frozen=True, eq=False)
class ExtendedKalmanFilter:
    """The EKF of the module docstring (a :class:`mfi.sensing.protocol.Estimator`).

    Parameters
    ----------
    process : HoverProcess
    channels : tuple of Channel
    q_accel : acceleration noise density [m/s^2/sqrt(Hz)].
    q_angular_accel : angular acceleration noise density [rad/s^2/sqrt(Hz)].
    q_attitude : attitude noise density [rad/sqrt(s)].  q_position [m/sqrt(s)].
    bias_walk : gyro bias random walk density [rad/s/sqrt(s)].
    sigma0 : (15,) standard deviations of the first prior, about the state that the first
        samples give directly (:func:`initial_guess`); the sensor biases' prior is their
        channels' ``bias_sigma``.
    init_iterations : Gauss-Newton iterations of the updates at the first boundary (the prior
        is wide there; 1 is the plain EKF update).
    model : Model, optional
        The model of record.  Given, the orbit's deviation is replaced in each wingbeat by that
        of one simulated wingbeat from the boundary estimate under the parameters flown
        (:func:`mfi.sensing.process.wingbeat_deviation`); None: the orbit's, linear in ``u``.
    """

    process: HoverProcess
    channels: tuple
    # sized on the simulator (docs/sensing.md, "Process noise"): onboard flights of the paper's
    # scenario and the NEES of motion-capture flights; 0.05, 30 and 0.01, the earlier values,
    # overstated the errors three times and let the onboard flights chase the noise
    q_accel: float = 0.0015
    q_angular_accel: float = 0.9
    q_attitude: float = 0.001
    q_position: float = 0.0
    bias_walk: float = 0.0
    sigma0: np.ndarray = None
    init_iterations: int = 8
    model: object = None
    name: str = "ekf"

    def __post_init__(self) -> None:
        if self.sigma0 is None:
            s0 = np.r_[[0.1] * 3, [0.1] * 3, [0.2] * 3, [20.0] * 3, [0.05] * 3]
            object.__setattr__(self, "sigma0", s0)

    @property
    def sensor_biases(self) -> tuple:
        """The channels whose own bias the filter estimates (``bias_at >= 0``)."""
        return tuple(c for c in self.channels if c.bias_at >= 0)

    @property
    def n_err(self) -> int:
        """Size of the error state: 15 plus the estimated sensor biases."""
        return N_ERR + sum(c.size for c in self.sensor_biases)

    @property
    def Qc(self) -> np.ndarray:
        """Continuous process-noise spectral density (n_err,) (diagonal)."""
        return np.r_[[self.q_position ** 2] * 3, [self.q_accel ** 2] * 3,
                     [self.q_attitude ** 2] * 3, [self.q_angular_accel ** 2] * 3,
                     [self.bias_walk ** 2] * 3,
                     *[[c.bias_walk ** 2] * c.size for c in self.sensor_biases]]

    def prior(self) -> np.ndarray:
        """Covariance (n_err, n_err) of the first prior: ``sigma0`` and the sensor biases'."""
        return np.diag(np.r_[self.sigma0, *[[c.bias_sigma] * c.size
                                            for c in self.sensor_biases]] ** 2)

    def init(self) -> None:
        return None

    # -- the filter ------------------------------------------------------------------------
    @property
    def max_latency_s(self) -> float:
        """The longest latency of the channels [s]."""
        return max((c.latency_s for c in self.channels), default=0.0)

    def update(self, t_s, y, u_prev, e):
        t_s = float(t_s)
        if e is None:
            return self._first(t_s, y)
        u = np.asarray(u_prev, dtype=float)
        table = None  # the wingbeat just flown, from the estimate handed over at its start
        if self.model is not None:
            table = wingbeat_deviation(self.model, self.process,
                                       self.process.compose(e.xbar, 0.0), u)
        lag = e.lag
        wbs = lag.wingbeats + ((e.t_s, u, table),)
        events = sorted(lag.pending + tuple(measured_events(self.channels, y, e.t_start)),
                        key=_order)
        # every sample measured at or before the horizon has arrived: final from there back
        horizon = t_s - self.max_latency_s + 1e-12
        state, prev, st = (lag.xbar, lag.bias, lag.P, lag.last), lag.prev_table, None
        while wbs:
            t_end = wbs[1][0] if len(wbs) > 1 else t_s
            if t_end > horizon:
                break
            now = tuple(ev for ev in events if ev[0] <= t_end)
            events = events[len(now):]
            st = self._pass(state, wbs[0], prev, now, t_end, e.t_start)
            state, prev, wbs = st.end, wbs[0][2], wbs[1:]
            lag = Lag(t_end, *state, prev, wbs, ())
        lag = lag._replace(wingbeats=wbs, pending=tuple(events))
        # the rest to this boundary, with the samples received so far (revised later)
        for j, wb in enumerate(wbs):
            t_end = wbs[j + 1][0] if j + 1 < len(wbs) else t_s
            now = tuple(ev for ev in events if ev[0] <= t_end)
            events = events[len(now):]
            st = self._pass(state, wb, prev, now, t_end, e.t_start)
            state, prev = st.end, wb[2]
        return st.x_hat, EKFMemory(t_s, *state, e.k + 1, e.t_start, table, lag)

    def _first(self, t_s: float, y: dict):
        """The first boundary: every sample is of the first state (the delay lines hold it)."""
        xbar = self.process.smooth(initial_guess(self.channels, y), 0.0)
        st = _Run(self, (xbar, np.zeros(self.n_err - N_ERROR), self.prior(), {}),
                  (t_s, None, None),
                  None, t_s)
        for tau, _, t, ch, yy in measured_events(self.channels, y, t_s):
            st.measure(t_s, ch, yy, self.init_iterations, tau, t)
        x_hat = self.process.compose(st.xbar, 0.0, dev=st.deviation(0.0))
        state = (self.process.smooth(x_hat, 0.0), st.b, st.P, st.last)
        return x_hat, EKFMemory(t_s, *state, 1, t_s, None, Lag(t_s, *state, None, (), ()))

    def _pass(self, state: tuple, wingbeat: tuple, prev_table, events, t_end: float,
              t_start: float) -> _Run:
        """One wingbeat ``(t_j, u_j, table_j)`` from the state ``(xbar, b, P, last)`` at its
        start to ``t_end``, each sample processed at the time its inputs were taken (a sample
        measured before ``t_j``, which only the first boundary's samples are, at ``t_j``);
        the run's ``x_hat`` is the full state at ``t_end`` and ``end`` the state re-based on
        the next wingbeat's phase 0."""
        st = _Run(self, state, wingbeat, prev_table, t_start)
        for tau, _, t_arr, ch, yy in events:
            t = max(tau, st.t_wb)
            st.predict(t)
            st.measure(t, ch, yy, 1, tau, t_arr)
        st.predict(t_end)
        st.x_hat = self.process.compose(st.xbar, 1.0, st.u, dev=st.deviation(1.0))
        st.end = (self.process.smooth(st.x_hat, 0.0), st.b, st.P, st.last)
        return st

    def covariance(self, e: EKFMemory) -> np.ndarray:
        """Covariance (12, 12) of the error of the handed-over state ``[p, v, th_b, w]``."""
        return e.P[:N_ERROR, :N_ERROR].copy()


def _first_sample(y: dict, ch: Channel):
    s = y.get(ch.name)
    if s is None or len(s.t_s) == 0:
        return None
    v = np.asarray(s.y[0], dtype=float)
    return v if np.all(np.isfinite(v)) else None


def initial_guess(channels, y: dict) -> np.ndarray:
    """The state (13,) the first samples give without a prior: position and attitude from a
    full-state sensor or motion capture; else the tilt from ocelli looking at a light straight
    above (``l_b = R^T e_z``, the small-tilt branch), the heading from a compass and the height
    from a time-of-flight range; the rate from a gyro; the rest zero (level, at the origin).
    The sensors are known by their layouts (``pose``, ``tilt``, ``heading``, ``ground_range``,
    ...: :data:`mfi.sensing.quantities.LAYOUTS`)."""
    x = np.zeros(N_STATE)
    x[QUAT0] = 1.0
    roll = pitch = yaw = 0.0
    full = False
    for ch in channels:
        v = _first_sample(y, ch)
        if v is None:
            continue
        if ch.kind == "state":
            return v.copy()
        if ch.kind == "pose":
            x[POS], x[QUAT] = v[POSE_POS], v[POSE_QUAT] / np.linalg.norm(v[POSE_QUAT])
            full = True
        elif ch.kind == "body_rate":
            x[OMEGA] = v
        elif _layout(ch) == "tilt":
            lx, ly = -v[1] / ch.sensor.gain, v[0] / ch.sensor.gain
            lz = math.sqrt(max(1.0 - lx * lx - ly * ly, 0.0))
            roll, pitch = math.atan2(ly, lz), math.asin(max(-1.0, min(1.0, -lx)))
        elif _layout(ch) == "heading":
            yaw = float(v[0])
    if not full:
        x[QUAT] = quat_from_euler(roll, pitch, yaw)
        for ch in channels:
            v = _first_sample(y, ch)
            if v is not None and _layout(ch) == "ground_range":
                x[POS0 + 2] = (ch.sensor.ground_z_m
                               + float(v[0]) * rotation_matrix(x[QUAT])[2, 2])
    return x


def _layout(ch: Channel) -> str | None:
    """The layout of the channel's sensor (None without one)."""
    return getattr(ch.sensor, "layout", None)


def sample_events(channels, y: dict):
    """``(t, channel, sample)`` of every sample, in time order (ties: channel order)."""
    ev = []
    for i, ch in enumerate(channels):
        s = y.get(ch.name)
        if s is None:
            continue
        t, Y = np.asarray(s.t_s, dtype=float), np.asarray(s.y, dtype=float)
        ev.extend((float(t[j]), i, j, ch, Y[j]) for j in range(len(t)))
    ev.sort(key=lambda r: (r[0], r[1], r[2]))
    return [(t, ch, yy) for t, _, _, ch, yy in ev]


def measured_events(channels, y: dict, t_start: float) -> list:
    """``(tau, i, t, channel, sample)`` of every sample: ``tau = max(t - latency, t_start)``
    the time its inputs were taken (a delay line holds the first input until its latency has
    passed), ``i`` the channel's index, ``t`` its arrival; in the order of :func:`_order`."""
    ev = []
    for i, ch in enumerate(channels):
        s = y.get(ch.name)
        if s is None:
            continue
        Y = np.asarray(s.y, dtype=float)
        ev.extend((max(float(t) - ch.latency_s, t_start), i, float(t), ch, Y[j])
                  for j, t in enumerate(np.asarray(s.t_s, dtype=float)))
    return sorted(ev, key=_order)


def _order(ev) -> tuple:
    """Measurement time, then channel, then arrival."""
    return ev[0], ev[1], ev[2]


class _Run:
    """The filter's working state inside one ``update`` call."""

    def __init__(self, ekf: ExtendedKalmanFilter, state: tuple, wingbeat: tuple, prev_table,
                 t_start: float):
        self.ekf, self.proc = ekf, ekf.process
        xbar, b, P, last = state
        self.xbar, self.b, self.P, self.last = xbar.copy(), b.copy(), P.copy(), dict(last)
        self.t_wb, self.u, self.table = wingbeat
        self.prev_table = prev_table
        self.f = float(self.proc.trim_params[3] if self.u is None else self.u[3])
        self.t = self.t_wb
        self.t_start = t_start
        self.F = self._F()

    def _F(self) -> np.ndarray:
        n = self.ekf.n_err
        F = np.zeros((n, n))
        F[:N_ERROR, :N_ERROR] = self.proc.error_jacobian(self.xbar, self.u)
        return F

    def predict(self, t: float) -> None:
        dt = t - self.t
        if dt <= 0.0:
            return
        self.F = self._F()
        A = self.F * dt
        Phi = np.eye(len(A)) + A + 0.5 * A @ A
        self.P = Phi @ self.P @ Phi.T + np.diag(self.ekf.Qc * dt)
        self.xbar = self.proc.step(self.xbar, self.u, dt)
        self.t = t

    def phase(self, t: float) -> float:
        return (t - self.t_wb) * self.f

    def deviation(self, phi: float) -> tuple:
        """The deviation at phase ``phi`` of this wingbeat (``phi < 0``: of the previous one)."""
        table = self.table
        if phi < -1e-9 and self.prev_table is not None:
            phi, table = phi + 1.0, self.prev_table
        return self.proc.deviation(phi, self.u, table)

    def delayed_deviation(self, tau: float, ch: Channel) -> tuple:
        """The orbit's deviation in the inputs of a sample whose inputs were taken at ``tau``.

        A clocked sensor's delay line holds its inputs at its own sample times ``m / rate`` and
        interpolates linearly between them (:func:`mfi.sensing.channel.delay_at`), so a latency
        that is not a whole number of intervals mixes the deviations of the two samples around
        ``t - L``; the same mix is taken here.
        """
        rate = float(getattr(ch.sensor, "rate_hz", 0.0))
        if ch.latency_s <= 0.0 or rate <= 0.0:
            return self.deviation(self.phase(tau) if tau > self.t_start else 0.0)
        m = math.floor(tau * rate + 1e-9)
        ta, w = m / rate, min(max(tau * rate - m, 0.0), 1.0)
        da = self.deviation(self.phase(ta) if ta > self.t_start else 0.0)
        if w < 1e-9:
            return da
        tb = (m + 1) / rate
        db = self.deviation(self.phase(tb) if tb > self.t_start else 0.0)
        return tuple((1.0 - w) * a + w * b for a, b in zip(da, db, strict=True))

    def measure(self, t: float, ch: Channel, y: np.ndarray, iterations: int,
                tau: float, t_arr: float) -> None:
        """Update on sample ``y`` that arrived at ``t_arr``, its inputs taken at ``tau <= t``,
        the filter at ``t``.  The passes of :class:`ExtendedKalmanFilter` give ``t = tau``; a
        positive ``L = t - tau`` would be bridged by integrating the nominal back by ``L``, its
        Jacobian ``I - F L``."""
        y, gain = self._undo_lowpass(t_arr, ch, np.asarray(y, dtype=float))
        if y is None:
            return
        L = t - tau
        dev = self.delayed_deviation(tau, ch)
        n = len(self.F)
        back = np.eye(n) - self.F * L if L > 0 else None
        prior_x, prior_b, prior_P = self.xbar.copy(), self.b.copy(), self.P
        dx = np.zeros(n)
        for _ in range(max(1, iterations)):
            xd = self.proc.step(self.xbar, self.u, -L) if L > 0 else self.xbar
            r, H, sig = _innovation(self.proc, ch, xd, self.b, dev, y)
            if r is None:
                return
            # a floor keeps S invertible for exact sensors (P of a measured state reaches 0)
            sig = np.maximum(sig * math.sqrt(gain), SIGMA_FLOOR)
            if back is not None:
                H = H @ back
            # iterated update about the current iterate (Gauss-Newton on the prior and sample)
            r_it = r + H @ dx
            S = H @ prior_P @ H.T + np.diag(sig ** 2)
            K = np.linalg.solve(S, H @ prior_P).T
            dx_new = K @ r_it
            self.xbar, self.b = _inject(prior_x, prior_b, dx_new)
            dx = dx_new
        IKH = np.eye(n) - K @ H
        P = IKH @ prior_P @ IKH.T + K @ np.diag(sig ** 2) @ K.T
        G = np.eye(n)
        G[E_ROT, E_ROT] -= 0.5 * skew(dx[E_ROT])  # reset of the multiplicative attitude error
        self.P = G @ P @ G.T

    def _undo_lowpass(self, t: float, ch: Channel, y: np.ndarray):
        y, gain, self.last[ch.name] = undo_lowpass(ch, self.last.get(ch.name), t, y)
        return y, gain


def undo_lowpass(ch: Channel, prev, t: float, y: np.ndarray):
    """The reading before the sensor's low-pass, ``(y_k - a y_{k-1}) / (1 - a)``, the factor
    ``(1 + a^2) / (1 - a)^2`` this puts on the white noise's variance (the sensor adds its
    noise after the low-pass; the correlation between successive samples that the difference
    makes, ``-a / (1 + a^2)``, is neglected), and the new memory ``(t, y)``.  ``prev`` is the
    memory, ``(t, y)`` of the previous sample or None.  A sample with a NaN restarts the
    low-pass (as the sensor does); ``y`` is None if nothing in it can be used."""
    if not np.all(np.isfinite(y)):
        usable = ch.kind == "reading" and bool(np.any(np.isfinite(y)))
        return (y if usable else None), 1.0, None
    if math.isinf(ch.lowpass_hz):
        return y, 1.0, None
    if prev is None:
        return y, 1.0, (t, y)
    a = ch.lowpass_pole(_sample_dt(ch, t - prev[0]))
    return (y - a * prev[1]) / (1.0 - a), (1.0 + a * a) / (1.0 - a) ** 2, (t, y)


def _sample_dt(ch: Channel, gap: float) -> float:
    rate = float(getattr(ch.sensor, "rate_hz", 0.0))
    return 1.0 / rate if rate > 0 else gap


def _inject(xbar, b, dx):
    x = xbar.copy()
    x[POS] += dx[E_POS]
    x[VEL] += dx[E_VEL]
    q = quat_multiply(xbar[QUAT], quat_from_rotvec(dx[E_ROT]))
    x[QUAT] = q / np.linalg.norm(q)
    x[OMEGA] += dx[E_OMEGA]
    return x, b + dx[N_ERROR:]


def _innovation(proc: HoverProcess, ch: Channel, xd, b, dev, y):
    """Residual, Jacobian (m, 15) and noise sigmas (m,) of sample ``y`` for smooth state ``xd``
    with the orbit's deviation ``dev``; ``(None, None, None)`` if nothing in it is usable."""
    n_err = N_ERROR + len(b)
    sig = ch.sigma
    if ch.kind in ("state", "pose"):
        if ch.kind == "state":
            ys = proc.smooth(y, 0.0, dev=dev)
        else:
            ys = np.zeros(N_STATE)
            ys[POS], ys[QUAT] = y[POSE_POS], y[POSE_QUAT] / np.linalg.norm(y[POSE_QUAT])
            ys = proc.smooth(ys, 0.0, dev=dev)
            ys[POS] = y[POSE_POS] - rotation_matrix(xd[QUAT]) @ dev[0]
        r_full = np.r_[ys[_PV] - xd[_PV], quat_log(quat_multiply(xd[QUAT] * _CONJ, ys[QUAT])),
                       ys[OMEGA] - xd[OMEGA]]
        rows = np.arange(N_ERROR) if ch.kind == "state" else np.r_[E_POS, E_ROT]
        H = np.zeros((len(rows), n_err))
        H[np.arange(len(rows)), rows] = 1.0
        return r_full[rows], H, sig
    if ch.kind == "body_rate":
        w = dev[3]  # the deviation's rate dw_b
        H = np.zeros((3, n_err))
        H[:, E_OMEGA] = np.eye(3)
        H[:, E_GYRO_BIAS] = np.eye(3)
        return y - (xd[OMEGA] + w + b[B_GYRO]), H, sig
    # a reading through the sensor's expected value h(x): forward differences in the 12
    # state errors
    h = ch.sensor.expected
    y0 = np.asarray(h(proc.compose(xd, 0.0, dev=dev), np.zeros(3)), dtype=float)
    ok = np.isfinite(y0) & np.isfinite(y)
    if not ok.any():
        return None, None, None
    H = np.zeros((ch.size, n_err))
    steps = np.r_[[1e-6] * 3, [1e-5] * 3, [1e-6] * 3, [1e-4] * 3]
    for j in range(N_ERROR):
        d = np.zeros(n_err)
        d[j] = steps[j]
        xj, _ = _inject(xd, b, d)
        yj = np.asarray(h(proc.compose(xj, 0.0, dev=dev), np.zeros(3)), dtype=float)
        diff = yj - y0
        if ch.angular:
            diff = wrap_angle(diff)
        H[:, j] = diff / steps[j]
    if ch.bias_at >= 0:  # the sensor's own bias, estimated
        k = ch.bias_at - N_ERROR
        y0 = y0 + b[k:k + ch.size]
        H[:, ch.bias_at:ch.bias_at + ch.size] = np.eye(ch.size)
    r = y - y0
    if ch.angular:
        r = wrap_angle(r)
    ok &= np.all(np.isfinite(H), axis=1)
    if not ok.any():
        return None, None, None
    return r[ok], H[ok], sig[ok]
