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

from mfi.errors import MfiInputError
from mfi.rotations import quat_from_rotvec, quat_multiply, rotation_matrix, yaw_from_quat
from mfi.sensing.ekf import Channel, initial_guess, sample_events, undo_lowpass
from mfi.sensing.process import FORCE, TORQUE, HoverProcess, wingbeat_deviation, wrap_angle
from mfi.sensing.quantities import COMPLEMENTARY_READS, POSE_POS, POSE_QUAT
from mfi.slots import OMEGA, POS, POS0, QUAT, VEL, VEL0

__all__ = ["ComplementaryFilter", "CFMemory"]

_EZ = np.r_[0.0, 0.0, 1.0]
_XYZ = [POS0, POS0 + 1, POS0 + 2]  # the position's indices in the state
_Z = POS0 + 2  # the height
_V_XY = slice(VEL0, VEL0 + 2)  # the horizontal velocity


def _layout(ch: Channel) -> str:
    """The layout of the channel's sensor (:data:`mfi.sensing.quantities.LAYOUTS`); a channel
    made without one reads as its kind."""
    return getattr(ch.sensor, "layout", ch.kind)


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
        """The filter on ``channels`` (:func:`mfi.sensing.ekf.channels_of`); a one-line
        :class:`MfiInputError` for a sensor of a layout it cannot read (it would otherwise be
        ignored) or a suite without a rate sensor."""
        for c in channels:
            layout = _layout(c)
            if layout not in COMPLEMENTARY_READS:
                raise MfiInputError(
                    f"estimator 'complementary' cannot use sensor {c.name!r} (it measures "
                    f"{'/'.join(sorted(getattr(c.sensor, 'measures', ()))) or 'nothing'} in "
                    f"layout {layout!r}; the filter reads only {sorted(COMPLEMENTARY_READS)}); "
                    "remove it from the suite or pass --estimator ekf")
        if not any(c.kind in ("body_rate", "state") for c in channels):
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
        mocap = any(c.kind in ("pose", "state") for c in self.channels)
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
            xf[QUAT] /= np.linalg.norm(xf[QUAT])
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
        q = quat_multiply(x[QUAT], quat_from_rotvec(x[OMEGA] * dt))
        R = rotation_matrix(x[QUAT])
        wr = self.proc.wrench(self.u, R.T @ x[VEL], x[OMEGA])
        a = R @ wr[FORCE] / self.proc.mass_kg  # in W
        a[2] -= self.proc.g
        a[0:2] += self.a_b
        x[POS] += x[VEL] * dt + 0.5 * a * dt * dt
        x[VEL] += a * dt
        Iw = self.proc.inertia
        x[OMEGA] += (wr[TORQUE] - np.cross(x[OMEGA], Iw * x[OMEGA])) / Iw * dt
        x[QUAT] = q / np.linalg.norm(q)
        self.t = t
        if self.delayed:
            self.history.append((t, self._full(t)))

    def _correct_attitude(self, w_mes: np.ndarray, dt: float) -> None:
        cf = self.cf
        q = quat_multiply(self.x[QUAT], quat_from_rotvec(cf.k_P * w_mes * dt))
        self.x[QUAT] = q / np.linalg.norm(q)
        self.b = self.b - cf.k_I * w_mes * dt
        self.x[OMEGA] -= -cf.k_I * w_mes * dt  # the held rate is (gyro - bias)

    def _observe(self, axes, err: np.ndarray, dt: float, w_n: float) -> None:
        """Second-order observer of the positions ``axes`` (state indices) and their
        velocities."""
        cf = self.cf
        self.x[axes] += 2.0 * cf.zeta * w_n * dt * err
        self.x[[i + VEL0 - POS0 for i in axes]] += w_n * w_n * dt * err

    def sample(self, t: float, ch: Channel, y: np.ndarray, have_position: bool) -> None:
        """Correct the state by sample ``y``, read by the layout of its sensor."""
        layout = _layout(ch)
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
        R = rotation_matrix(xs[QUAT])
        if ch.kind == "body_rate":
            if xs is self.x:
                self.x[OMEGA] = y - dw - self.b
            else:
                self.x[OMEGA] += y - dw - self.b - xs[OMEGA]
        elif ch.kind in ("pose", "state"):
            q_y = y[POSE_QUAT] if ch.kind == "pose" else y[QUAT]
            p_y = y[POSE_POS] if ch.kind == "pose" else y[POS]
            q_ref = quat_multiply(q_y / np.linalg.norm(q_y), quat_from_rotvec(-dth))
            Rt = R.T @ rotation_matrix(q_ref)
            self._correct_attitude(0.5 * np.r_[Rt[2, 1] - Rt[1, 2], Rt[0, 2] - Rt[2, 0],
                                               Rt[1, 0] - Rt[0, 1]], dt)
            self._observe(_XYZ, p_y - R @ dp - xs[POS], dt, self.cf.w_n)
            if ch.kind == "state":
                self.x[OMEGA] = y[OMEGA] - dw - self.b
        elif layout == "tilt":
            lx, ly = -y[1] / ch.sensor.gain, y[0] / ch.sensor.gain
            l_b = np.r_[lx, ly, math.sqrt(max(1.0 - lx * lx - ly * ly, 0.0))]
            l_smooth = rotation_matrix(quat_from_rotvec(dth)) @ l_b
            self._correct_attitude(np.cross(l_smooth, R.T @ _EZ), dt)
        elif layout == "heading":
            q_full = quat_multiply(xs[QUAT], quat_from_rotvec(dth))
            r = float(wrap_angle(y[0] - yaw_from_quat(q_full)))
            self._correct_attitude(self.cf.k_psi * r * (R.T @ _EZ), dt)
        elif have_position:
            return
        elif layout == "ground_range":
            x_full = self.proc.compose(xs, 0.0, dev=(dp, dv, dth, dw))
            Rf = rotation_matrix(x_full[QUAT])
            z_full = ch.sensor.ground_z_m + float(y[0]) * Rf[2, 2]
            self._observe([_Z], np.r_[z_full - (R @ dp)[2] - xs[_Z]], dt, self.cf.w_n_tof)
        elif layout == "ventral_flow":
            x_full = self.proc.compose(xs, 0.0, dev=(dp, dv, dth, dw))
            Rf = rotation_matrix(x_full[QUAT])
            d = (x_full[_Z] - ch.sensor.ground_z_m) / max(Rf[2, 2], 0.1)
            w = x_full[OMEGA]
            v_b = Rf.T @ x_full[VEL]
            v_b[0:2] = d * np.r_[y[0] + w[1], y[1] - w[0]]
            v_ref = Rf @ v_b - R @ dv
            innov = v_ref[0:2] - xs[_V_XY]
            self.x[_V_XY] += self.cf.k_v * dt * innov
            self.a_b += self.cf.k_a * dt * innov
