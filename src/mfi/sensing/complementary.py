"""Explicit complementary filter on SO(3) for attitude, rate and gyro bias
(``--estimator complementary``), with fixed-gain observers for position and velocity.

Attitude (Mahony, Hamel and Pflimlin, "Nonlinear complementary filters on the special
orthogonal group", IEEE Trans. Automatic Control 53(5), 1203-1218, 2008,
doi:10.1109/TAC.2008.923738: the explicit complementary filter with gyro-bias estimation,
written with quaternions)::

    q_hat' = 1/2 q_hat (x) (0, omega_y - b_hat + k_P omega_mes),     b_hat' = -k_I omega_mes

on the smooth attitude of :mod:`mfi.sensing.process` (the samples have the hover orbit's
deviation at their phase removed).  ``omega_y`` is the latest gyro sample (its low-pass
undone), carried to the next one by the averaged model's angular acceleration (Euler's
equation under the mean torque of the parameters flown: halteres sample only once per
wingbeat); the correction ``omega_mes`` is
formed when an attitude reference arrives and acts over that reference's sample interval:

* motion capture attitude ``R_y``: ``omega_mes = vex(P_a(R_hat^T R_y))`` (``P_a`` the
  antisymmetric part);
* ocelli (the up direction in the body, ``l_b = R^T e_z``, from the tilt reading):
  ``omega_mes = l_b x R_hat^T e_z``;
* compass: ``omega_mes = k_psi wrap(psi_y - psi_hat) R_hat^T e_z`` (about the world vertical,
  so heading corrections leave the tilt alone).

Position and velocity: with motion capture, ``p_hat' = v_hat + 2 zeta w_n (p_y - p_hat)``,
``v_hat' = a + w_n^2 (p_y - p_hat)``, ``a = R_hat f_b(u) / m - g e_z`` from the averaged model's
mean force; without it, the altitude from a time-of-flight range by the same observer at
``w_n_tof``, the horizontal velocity from optic flow (``v_b,xy = d (flow + (omega_y,
-omega_x))``) by ``v_hat' = a + a_hat + k_v (v_flow - v_hat)``, ``a_hat' = k_a (v_flow -
v_hat)`` (``a_hat`` learns a horizontal acceleration bias: a tilt bias of the attitude
reference times g) and the horizontal position integrated (it drifts).

The deviation is that of one wingbeat of the model of record from the boundary estimate under
the parameters flown where the filter has ``model`` (as the EKF), else the orbit's.  A sample of
latency ``L`` is compared with the filter's state at ``t - L`` (a history of its full states,
interpolated) and the difference applied to the state now.  Gains (assumed, chosen for the
suites of :mod:`mfi.sensing.suites`): ``k_P = 20 /s``, ``k_I = k_P^2 / 4`` (the linearised
attitude-bias loop ``s^2 + k_P s + k_I`` critically damped), ``k_psi = 0.5``,
``w_n = 30 rad/s``, ``w_n_tof = 3 rad/s``, ``zeta = 0.7``, ``k_v = 20 /s``, ``k_a = k_v^2 / 4``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from mfi.body import rotation_matrix
from mfi.sensing.channel import quat_from_rotvec, quat_multiply
from mfi.sensing.ekf import Channel, initial_guess, sample_events, undo_lowpass
from mfi.sensing.process import HoverProcess, wingbeat_deviation, wrap_angle

__all__ = ["ComplementaryFilter", "CFMemory"]

_EZ = np.r_[0.0, 0.0, 1.0]


class CFMemory(NamedTuple):
    """Time [s], smooth state (13,) (its rate the latest gyro sample's), gyro bias (3,), the
    low-pass memories, the flight's start time, the full states ``(t, x)`` of the last
    samples as far back as the longest latency reaches (oldest first), and the horizontal
    acceleration bias (2,) [m/s^2, W] of the optic-flow velocity observer (None: zero)."""

    t_s: float
    xbar: np.ndarray
    bias: np.ndarray
    last: dict
    t_start: float
    history: tuple = ()
    accel_bias: np.ndarray | None = None


def _yaw(q) -> float:
    return math.atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] ** 2 + q[3] ** 2))


@dataclass(frozen=True, eq=False)
class ComplementaryFilter:
    """The filter of the module docstring (a :class:`mfi.sensing.protocol.Estimator`)."""

    process: HoverProcess
    channels: tuple
    k_P: float = 20.0
    k_I: float = 100.0
    k_psi: float = 0.5
    w_n: float = 30.0
    zeta: float = 0.7
    k_v: float = 20.0
    #: integral gain of the optic-flow velocity observer [1/s^2], which learns a horizontal
    #: acceleration bias (a tilt bias of the attitude reference, e.g. the ocelli's, times g);
    #: ``k_v^2 / 4``: the loop ``s^2 + k_v s + k_a`` critically damped
    k_a: float = 100.0
    #: natural frequency of the altitude observer on a time-of-flight range [rad/s]: lower
    #: than ``w_n`` (motion capture), for a range noisier by 20 times
    w_n_tof: float = 3.0
    #: the model of record: given, each wingbeat's deviation is that of one simulated wingbeat
    #: from the boundary estimate under the parameters flown (as the EKF's); None: the orbit's,
    #: linear in ``u``
    model: object = None
    name: str = "complementary"

    @classmethod
    def build(cls, process: HoverProcess, channels, **gains) -> ComplementaryFilter:
        from mfi.errors import MfiInputError

        if not any(c.kind in ("gyro", "state") for c in channels):
            raise MfiInputError("estimator 'complementary' needs a rate gyro (or haltere)")
        return cls(process=process, channels=tuple(channels), **gains)

    def init(self) -> None:
        return None

    def update(self, t_s, y, u_prev, e):
        t_s = float(t_s)
        first = e is None
        if first:
            e = CFMemory(t_s, self.process.smooth(initial_guess(self.channels, y), 0.0),
                         np.zeros(3), {}, t_s)
        u = None if u_prev is None else np.asarray(u_prev, dtype=float)
        f = float(self.process.trim_params[3] if u is None else u[3])
        table = None
        if self.model is not None and not first and u is not None:
            table = wingbeat_deviation(self.model, self.process,
                                       self.process.compose(e.xbar, 0.0), u)
        run = _CF(self, e, u, f, table)
        mocap = any(c.kind in ("mocap", "state") for c in self.channels)
        for t, ch, yy in sample_events(self.channels, y):
            run.advance(t)
            run.sample(t, ch, np.asarray(yy, dtype=float), mocap)
        run.advance(t_s)
        horizon = t_s - max((c.latency_s for c in self.channels), default=0.0)
        # the smooth states a delayed sample of the next wingbeats may need (each sample's
        # inputs were taken ``latency`` earlier): those after the horizon and one before it
        hist = run.history
        i0 = max(0, next((i for i, (t, _) in enumerate(hist) if t > horizon), len(hist)) - 1)
        phi = 0.0 if first else 1.0
        x_hat = self.process.compose(run.x, phi, dev=self.process.deviation(phi, u, table))
        return x_hat, CFMemory(t_s, self.process.smooth(x_hat, 0.0), run.b, run.last,
                               e.t_start, tuple(hist[i0:]), run.a_b.copy())


class _CF:
    """Working state of one ``update``."""

    def __init__(self, cf: ComplementaryFilter, e: CFMemory, u, f_hz: float, table=None):
        self.cf, self.proc, self.u, self.f, self.table = cf, cf.process, u, f_hz, table
        self.x, self.b, self.last = e.xbar.copy(), e.bias.copy(), dict(e.last)
        self.a_b = np.zeros(2) if e.accel_bias is None else e.accel_bias.copy()
        self.t, self.t_wb, self.t_start = e.t_s, e.t_s, e.t_start
        # full states (the smooth state is re-based at every boundary; the full one is not),
        # kept only where a delayed sample will look them up
        self.delayed = any(c.latency_s > 0.0 for c in cf.channels)
        self.history = list(e.history) + ([(e.t_s, self._full(e.t_s))] if self.delayed else [])

    def _full(self, t: float) -> np.ndarray:
        return self.proc.compose(self.x, 0.0, dev=self.dev(t))

    def at(self, tau: float) -> np.ndarray:
        """The smooth state (13,) at ``tau`` on this wingbeat's basis: the full state
        interpolated in the history (its first state before the history begins), less the
        deviation at ``tau``."""
        h = self.history
        j = next((i for i in range(len(h) - 1, -1, -1) if h[i][0] <= tau), None)
        if j is None or j == len(h) - 1:
            xf = h[0][1] if j is None else h[-1][1]
        else:
            (ta, xa), (tb, xb) = h[j], h[j + 1]
            w = (tau - ta) / (tb - ta) if tb > ta else 1.0
            xf = (1.0 - w) * xa + w * xb
            xf[6:10] /= np.linalg.norm(xf[6:10])
        return self.proc.smooth(xf, 0.0, dev=self.dev(tau))

    def dev(self, t: float, latency: float = 0.0) -> tuple:
        tau = t - latency
        return self.proc.deviation((tau - self.t_wb) * self.f if tau > self.t_start else 0.0,
                                   self.u, self.table)

    def advance(self, t: float) -> None:
        """Gyro integration of the attitude and the model's acceleration, to ``t``."""
        dt = t - self.t
        if dt <= 0.0:
            return
        x = self.x
        q = quat_multiply(x[6:10], quat_from_rotvec(x[10:13] * dt))
        R = rotation_matrix(x[6:10])
        wr = self.proc.wrench(self.u, R.T @ x[3:6], x[10:13])
        a = R @ wr[0:3] / self.proc.mass_kg
        a[2] -= self.proc.g
        a[0:2] += self.a_b
        x[0:3] += x[3:6] * dt + 0.5 * a * dt * dt
        x[3:6] += a * dt
        Iw = self.proc.inertia
        x[10:13] += (wr[3:6] - np.cross(x[10:13], Iw * x[10:13])) / Iw * dt
        x[6:10] = q / np.linalg.norm(q)
        self.t = t
        if self.delayed:
            self.history.append((t, self._full(t)))

    def _correct_attitude(self, w_mes: np.ndarray, dt: float) -> None:
        cf = self.cf
        q = quat_multiply(self.x[6:10], quat_from_rotvec(cf.k_P * w_mes * dt))
        self.x[6:10] = q / np.linalg.norm(q)
        self.b = self.b - cf.k_I * w_mes * dt
        self.x[10:13] -= -cf.k_I * w_mes * dt  # the held rate is (gyro - bias)

    def _observe(self, axes, err: np.ndarray, dt: float, w_n: float) -> None:
        cf = self.cf
        self.x[axes] += 2.0 * cf.zeta * w_n * dt * err
        self.x[[i + 3 for i in axes]] += w_n * w_n * dt * err

    def sample(self, t: float, ch: Channel, y: np.ndarray, have_position: bool) -> None:
        from mfi.sensing.onboard import Ocelli, OpticFlow, TimeOfFlight
        from mfi.sensing.sensors import Compass

        y, _, self.last[ch.name] = undo_lowpass(ch, self.last.get(ch.name), t, y)
        if y is None or not np.all(np.isfinite(y)):
            return
        rate = float(getattr(ch.sensor, "rate_hz", 0.0))
        dt = 1.0 / (rate if rate > 0 else self.f)
        dp, dv, dth, dw = self.dev(t, ch.latency_s)
        # a delayed sample is compared with the state at the time its inputs were taken and
        # the difference applied now (the rate in a 10 ms old optic-flow reading is not
        # today's: in the first wingbeats it changes by several rad/s within 10 ms)
        xs = self.x if ch.latency_s <= 0.0 else self.at(t - ch.latency_s)
        R = rotation_matrix(xs[6:10])
        if ch.kind == "gyro":
            if xs is self.x:
                self.x[10:13] = y - dw - self.b
            else:
                self.x[10:13] += y - dw - self.b - xs[10:13]
        elif ch.kind in ("mocap", "state"):
            q_y = y[3:7] if ch.kind == "mocap" else y[6:10]
            q_ref = quat_multiply(q_y / np.linalg.norm(q_y), quat_from_rotvec(-dth))
            Rt = R.T @ rotation_matrix(q_ref)
            self._correct_attitude(0.5 * np.r_[Rt[2, 1] - Rt[1, 2], Rt[0, 2] - Rt[2, 0],
                                               Rt[1, 0] - Rt[0, 1]], dt)
            self._observe([0, 1, 2], y[0:3] - R @ dp - xs[0:3], dt, self.cf.w_n)
            if ch.kind == "state":
                self.x[10:13] = y[10:13] - dw - self.b
        elif isinstance(ch.sensor, Ocelli) and np.allclose(ch.sensor.light_w, (0, 0, 1)):
            lx, ly = -y[1] / ch.sensor.gain, y[0] / ch.sensor.gain
            l_b = np.r_[lx, ly, math.sqrt(max(1.0 - lx * lx - ly * ly, 0.0))]
            l_smooth = rotation_matrix(quat_from_rotvec(dth)) @ l_b
            self._correct_attitude(np.cross(l_smooth, R.T @ _EZ), dt)
        elif isinstance(ch.sensor, Compass):
            q_full = quat_multiply(xs[6:10], quat_from_rotvec(dth))
            r = float(wrap_angle(y[0] - _yaw(q_full)))
            self._correct_attitude(self.cf.k_psi * r * (R.T @ _EZ), dt)
        elif have_position:
            return
        elif isinstance(ch.sensor, TimeOfFlight):
            x_full = self.proc.compose(xs, 0.0, dev=(dp, dv, dth, dw))
            Rf = rotation_matrix(x_full[6:10])
            z_full = ch.sensor.ground_z_m + float(y[0]) * Rf[2, 2]
            self._observe([2], np.r_[z_full - (R @ dp)[2] - xs[2]], dt, self.cf.w_n_tof)
        elif isinstance(ch.sensor, OpticFlow):
            x_full = self.proc.compose(xs, 0.0, dev=(dp, dv, dth, dw))
            Rf = rotation_matrix(x_full[6:10])
            d = (x_full[2] - ch.sensor.ground_z_m) / max(Rf[2, 2], 0.1)
            w = x_full[10:13]
            v_b = Rf.T @ x_full[3:6]
            v_b[0:2] = d * np.r_[y[0] + w[1], y[1] - w[0]]
            v_ref = Rf @ v_b - R @ dv
            innov = v_ref[0:2] - xs[3:5]
            self.x[3:5] += self.cf.k_v * dt * innov
            self.a_b += self.cf.k_a * dt * innov
