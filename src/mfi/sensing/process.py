"""The estimators' process model: a wingbeat-averaged rigid body plus the periodic hover orbit.

Within a wingbeat the body rocks: on the hover orbit of the reference preset the pitch rate
swings by +-10 rad/s and the velocity by +-20 mm/s about their wingbeat means, and the state at a
wingbeat boundary (what the controllers expect) is not the mean (it is -19 mm/s, -4 rad/s).  A
wingbeat-averaged model cannot predict that, so the estimators split the state into a smooth
part ``x_bar`` (13,), governed by the averaged model, and the orbit's periodic deviation
``delta(phi)`` from its own wingbeat mean, a function of the phase ``phi`` in [0, 1) within the
wingbeat, tabulated once from one simulated wingbeat of the orbit and carried by the body::

    p = p_bar + R(q_bar) dp_b(phi),   v = v_bar + R(q_bar) dv_b(phi),
    q = q_bar (x) exp(dth_b(phi) / 2),   omega_b = omega_bar + dw_b(phi)

(:meth:`HoverProcess.compose`).  The smooth part obeys the rigid body under the mean wrench,
linearised about the orbit in the parameters and the body velocity and rate::

    p_bar' = v_bar,   m v_bar' = R f_b - m g e_z,   I omega_bar' = tau_b - omega_bar x I omega_bar,
    q_bar' = 1/2 q_bar (x) (0, omega_bar),
    (f_b, tau_b) = w_eq + J_u (u - u*) + J_v R^T v_bar + J_w omega_bar

with ``J_u, J_v, J_w`` central differences of :func:`mfi.averaging.mean_wrench` at rest and
``w_eq = (m g R(q_bar*)^T e_z, 0)`` the wrench that holds the orbit's mean state in equilibrium
(the mean wrench at rest differs from it by the orbit's vibration, 0.6 % in lift).  The
deviation depends on the parameters flown (at a saturated roll command the roll rate swings by a
further 16 rad/s), to first order: ``delta(phi; u) = delta*(phi) + G(phi) (u - u*)``, with ``G``
the central difference in ``u`` of the simulated wingbeat from the orbit's boundary state minus
the averaged model's prediction from the same start (so ``G(0) = 0``: the smooth state is
re-based at each boundary, ``x_bar <- x (-) delta(0)``, the true state being continuous).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from mfi.averaging import mean_wrench
from mfi.rotations import (  # quat_log and skew re-exported
    quat_from_rotvec,
    quat_log,
    quat_multiply,
    rotation_matrix,
    skew,
)
from mfi.sim import simulate
from mfi.sim.trim import find_trim
from mfi.slots import N_STATE, OMEGA, POS, QUAT, VEL, VEL0

__all__ = ["HoverProcess", "hover_process", "wingbeat_deviation", "quat_log", "skew",
           "wrap_angle", "E_POS", "E_VEL", "E_ROT", "E_OMEGA", "N_ERROR", "FORCE", "TORQUE"]

# the error state of the estimators and the rows of a deviation table (12,):
# [dp (W; in a table B), dv (W; B), dth_b (rotation vector in B), dw_b]
E_POS, E_VEL, E_ROT, E_OMEGA = slice(0, 3), slice(3, 6), slice(6, 9), slice(9, 12)
N_ERROR = 12
# a wrench (6,): the force [N] then the torque [N m], in B
FORCE, TORQUE = slice(0, 3), slice(3, 6)


def wrap_angle(a):
    """Angle(s) wrapped into [-pi, pi)."""
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True, eq=False)
class HoverProcess:
    """Averaged rigid-body model and the orbit's periodic deviation (module docstring).

    Attributes
    ----------
    mass_kg : float.  inertia : (3,) principal inertia [kg m^2].  g : float [m/s^2].
    trim_params : (4,) the orbit's parameters ``u*``.
    mean_state : (13,) the orbit's wingbeat-mean state ``x_bar*``.
    w_eq : (6,) equilibrium mean wrench [N, N m].
    J_u : (6, 4), J_v : (6, 3) [N s/m, N s], J_w : (6, 3) [N s, N m s]: mean-wrench Jacobians.
    phase : (n + 1,) phases of the table, 0 ... 1.
    dp_b, dv_b, dth_b, dw_b : (n + 1, 3) the deviation ``delta(phi)`` [m, m/s, rad, rad/s].
    G : (n + 1, 12, 4) its derivative in the parameters (see :func:`hover_process`).
    """

    mass_kg: float
    inertia: np.ndarray
    g: float
    trim_params: np.ndarray
    mean_state: np.ndarray
    w_eq: np.ndarray
    J_u: np.ndarray
    J_v: np.ndarray
    J_w: np.ndarray
    phase: np.ndarray
    dp_b: np.ndarray
    dv_b: np.ndarray
    dth_b: np.ndarray
    dw_b: np.ndarray
    G: np.ndarray

    def deviation(self, phi: float, u: np.ndarray | None = None,
                  table: np.ndarray | None = None) -> tuple[np.ndarray, ...]:
        """``(dp_b, dv_b, dth_b, dw_b)`` (3,) each at phase ``phi`` in [0, 1] (outside: wrapped)
        under parameters ``u`` (4,) (None: the trim), or interpolated in ``table`` (n + 1, 12)
        of :func:`wingbeat_deviation` where one is given."""
        if not 0.0 <= phi <= 1.0:  # a rounding step past either end is that end
            phi = 1.0 if 1.0 < phi < 1.0 + 1e-9 else 0.0 if -1e-9 < phi < 0.0 else phi % 1.0
        f = phi * (len(self.phase) - 1)
        i = min(int(f), len(self.phase) - 2)
        w = f - i
        if table is not None:
            d = table[i] + w * (table[i + 1] - table[i])
            return d[E_POS], d[E_VEL], d[E_ROT], d[E_OMEGA]
        d = np.concatenate([a[i] + w * (a[i + 1] - a[i]) for a in (self.dp_b, self.dv_b,
                                                                    self.dth_b, self.dw_b)])
        if u is not None:
            G = self.G[i] + w * (self.G[i + 1] - self.G[i])
            d = d + G @ (np.asarray(u, dtype=float) - self.trim_params)
        return d[E_POS], d[E_VEL], d[E_ROT], d[E_OMEGA]

    def compose(self, xbar: np.ndarray, phi: float, u: np.ndarray | None = None,
                dev: tuple | None = None) -> np.ndarray:
        """The full state (13,) of smooth state ``xbar`` (13,) at phase ``phi`` under ``u``
        (or with the deviation ``dev`` given, as :meth:`deviation` returns it)."""
        dp, dv, dth, dw = self.deviation(phi, u) if dev is None else dev
        R = rotation_matrix(xbar[QUAT])
        x = np.empty(N_STATE)
        x[POS] = xbar[POS] + R @ dp
        x[VEL] = xbar[VEL] + R @ dv
        x[QUAT] = quat_multiply(xbar[QUAT], quat_from_rotvec(dth))
        x[OMEGA] = xbar[OMEGA] + dw
        return x

    def smooth(self, x: np.ndarray, phi: float, u: np.ndarray | None = None,
               dev: tuple | None = None) -> np.ndarray:
        """Inverse of :meth:`compose`: the smooth state (13,) of full state ``x`` at ``phi``."""
        dp, dv, dth, dw = self.deviation(phi, u) if dev is None else dev
        xbar = np.empty(N_STATE)
        q = quat_multiply(x[QUAT], quat_from_rotvec(-dth))
        xbar[QUAT] = q / np.linalg.norm(q)
        R = rotation_matrix(xbar[QUAT])
        xbar[POS] = x[POS] - R @ dp
        xbar[VEL] = x[VEL] - R @ dv
        xbar[OMEGA] = x[OMEGA] - dw
        return xbar

    def wrench(self, u: np.ndarray | None, v_b: np.ndarray, w_b: np.ndarray) -> np.ndarray:
        """Mean body wrench (6,) of parameters ``u`` (None: the trim) at body velocity, rate."""
        w = self.w_eq + self.J_v @ v_b + self.J_w @ w_b
        if u is not None:
            w = w + self.J_u @ (np.asarray(u, dtype=float) - self.trim_params)
        return w

    def derivative(self, xbar: np.ndarray, u: np.ndarray | None) -> np.ndarray:
        """``d x_bar / dt`` (13,) of the averaged model."""
        q, v, w = xbar[QUAT], xbar[VEL], xbar[OMEGA]
        R = rotation_matrix(q)
        wr = self.wrench(u, R.T @ v, w)
        d = np.empty(N_STATE)
        d[POS] = v
        d[VEL] = R @ wr[FORCE] / self.mass_kg
        d[VEL0 + 2] -= self.g
        d[QUAT] = 0.5 * quat_multiply(q, np.r_[0.0, w])
        d[OMEGA] = (wr[TORQUE] - np.cross(w, self.inertia * w)) / self.inertia
        return d

    def step(self, xbar: np.ndarray, u: np.ndarray | None, dt: float) -> np.ndarray:
        """The smooth state after ``dt`` [s] (one classical RK4 step; quaternion renormalised)."""
        if dt == 0.0:
            return xbar.copy()
        k1 = self.derivative(xbar, u)
        k2 = self.derivative(xbar + 0.5 * dt * k1, u)
        k3 = self.derivative(xbar + 0.5 * dt * k2, u)
        k4 = self.derivative(xbar + dt * k3, u)
        x = xbar + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        x[QUAT] /= np.linalg.norm(x[QUAT])
        return x

    def error_jacobian(self, xbar: np.ndarray, u: np.ndarray | None) -> np.ndarray:
        """Continuous-time Jacobian (12, 12) of the error ``[dp, dv, dth_b, dw_b]``.

        ``q = q_bar (x) exp(dth_b / 2)``, the other errors additive (``dp, dv`` in W).
        """
        q, v, w = xbar[QUAT], xbar[VEL], xbar[OMEGA]
        R = rotation_matrix(q)
        v_b = R.T @ v
        wr = self.wrench(u, v_b, w)
        dvb_dv, dvb_dth = R.T, skew(v_b)  # v_b = R^T v: d(v_b) = R^T dv + [v_b]x dth
        m, Iv = self.mass_kg, self.inertia
        F = np.zeros((N_ERROR, N_ERROR))
        F[E_POS, E_VEL] = np.eye(3)
        Jf_v, Jf_w = self.J_v[FORCE], self.J_w[FORCE]
        Jt_v, Jt_w = self.J_v[TORQUE], self.J_w[TORQUE]
        F[E_VEL, E_VEL] = R @ Jf_v @ dvb_dv / m
        F[E_VEL, E_ROT] = R @ (Jf_v @ dvb_dth - skew(wr[FORCE])) / m
        F[E_VEL, E_OMEGA] = R @ Jf_w / m
        F[E_ROT, E_ROT] = -skew(w)
        F[E_ROT, E_OMEGA] = np.eye(3)
        gyro = skew(w) @ np.diag(Iv) - skew(Iv * w)  # d(w x I w)/dw
        F[E_OMEGA, E_VEL] = (Jt_v @ dvb_dv) / Iv[:, None]
        F[E_OMEGA, E_ROT] = (Jt_v @ dvb_dth) / Iv[:, None]
        F[E_OMEGA, E_OMEGA] = (Jt_w - gyro) / Iv[:, None]
        return F


@lru_cache(maxsize=8)
def _cached(model, trim_state: tuple, trim_params: tuple) -> HoverProcess:
    xs, us = np.array(trim_state), np.array(trim_params)
    rec = simulate(model, xs, us[None, :], record_within=True)
    X = rec.states_fine[0]  # (n + 1, 13), phases 0 ... 1
    n = X.shape[0] - 1
    mean = X[:n].mean(axis=0)  # periodic: the rectangle rule on [0, 1)
    q = X[:n, QUAT].mean(axis=0)
    mean[QUAT] = q / np.linalg.norm(q)
    Rm = rotation_matrix(mean[QUAT])
    qinv = mean[QUAT] * np.r_[1.0, -1.0, -1.0, -1.0]
    dth = np.array([quat_log(quat_multiply(qinv, X[i, QUAT])) for i in range(n + 1)])
    body = model.preset.body
    m, inertia, g = float(body.mass), np.asarray(body.inertia, dtype=float), float(model.g)
    w_eq = np.r_[m * g * Rm.T @ np.r_[0.0, 0.0, 1.0], np.zeros(3)]
    du = np.r_[1e-3, 1e-3, 1e-3, 1e-3 * us[3]]
    J_u = np.column_stack([(mean_wrench(model, us + d) - mean_wrench(model, us - d)) / (2 * h)
                           for d, h in ((np.eye(4)[j] * du[j], du[j]) for j in range(4))])
    dv, dw = 1e-3, 1e-2
    J_v = np.column_stack([(mean_wrench(model, us, v_b=np.eye(3)[j] * dv)
                            - mean_wrench(model, us, v_b=-np.eye(3)[j] * dv)) / (2 * dv)
                           for j in range(3)])
    J_w = np.column_stack([(mean_wrench(model, us, omega_b=np.eye(3)[j] * dw)
                            - mean_wrench(model, us, omega_b=-np.eye(3)[j] * dw)) / (2 * dw)
                           for j in range(3)])
    proc = HoverProcess(mass_kg=m, inertia=inertia, g=g, trim_params=us, mean_state=mean,
                        w_eq=w_eq, J_u=J_u, J_v=J_v, J_w=J_w, phase=np.linspace(0.0, 1.0, n + 1),
                        dp_b=(X[:, POS] - mean[POS]) @ Rm, dv_b=(X[:, VEL] - mean[VEL]) @ Rm,
                        dth_b=dth, dw_b=X[:, OMEGA] - mean[OMEGA],
                        G=np.zeros((n + 1, N_ERROR, 4)))
    G = np.empty((n + 1, N_ERROR, 4))
    for j in range(4):
        G[:, :, j] = (_deviations(model, proc, xs, us + np.eye(4)[j] * du[j])
                      - _deviations(model, proc, xs, us - np.eye(4)[j] * du[j])) / (2 * du[j])
    return replace(proc, G=G)


def _deviations(model, proc: HoverProcess, xs: np.ndarray, u: np.ndarray,
                smooth_steps: int | None = None) -> np.ndarray:
    """``x(phi) (-) x_bar(phi)`` (n + 1, 12) over one wingbeat from the boundary state ``xs``
    under ``u``: the simulated state against the averaged model's, both from the same start
    (the averaged model in ``smooth_steps`` RK4 steps, interpolated linearly in between; one
    step per RK4 step of the simulation if None)."""
    rec = simulate(model, xs, u[None, :], record_within=True)
    if rec.wingbeats < 1:  # the wingbeat left the envelope: no deviation to learn from it
        return np.tile(np.concatenate(proc.deviation(0.0)), (len(proc.phase), 1))
    X = rec.states_fine[0]
    n = X.shape[0] - 1
    k = n if smooth_steps is None else int(smooth_steps)
    xb = [proc.smooth(xs, 0.0)]
    for _ in range(k):
        xb.append(proc.step(xb[-1], u, 1.0 / (k * u[3])))
    out = np.empty((n + 1, N_ERROR))
    for i in range(n + 1):
        f = i * k / n
        j = min(int(f), k - 1)
        w = f - j
        xbar = xb[j] + w * (xb[j + 1] - xb[j])
        xbar[QUAT] /= np.linalg.norm(xbar[QUAT])
        R = rotation_matrix(xbar[QUAT])
        qinv = xbar[QUAT] * np.r_[1.0, -1.0, -1.0, -1.0]
        out[i] = np.r_[R.T @ (X[i, POS] - xbar[POS]), R.T @ (X[i, VEL] - xbar[VEL]),
                       quat_log(quat_multiply(qinv, X[i, QUAT])), X[i, OMEGA] - xbar[OMEGA]]
    return out


def wingbeat_deviation(model, proc: HoverProcess, x: np.ndarray, u: np.ndarray,
                       smooth_steps: int = 8) -> np.ndarray:
    """The deviation table (n + 1, 12) ``[dp_b, dv_b, dth_b, dw_b]`` of one wingbeat flown from
    the full state ``x`` (13,) under ``u`` (4,): one simulated wingbeat of the blade-element
    model against the averaged model from the same start (:func:`_deviations`).  It starts at
    the orbit's ``delta*(0)``, the re-basing convention."""
    return _deviations(model, proc, np.asarray(x, dtype=float), np.asarray(u, dtype=float),
                       smooth_steps)


def hover_process(model, controller=None) -> HoverProcess:
    """The process model of ``model`` about the hover orbit the controller flies.

    The orbit is the controller's ``trim_state`` / ``trim_params`` where it has them (the LQR and
    paper-stroke controllers), else :func:`mfi.sim.trim.find_trim` of the model.  Cached.
    """
    xs = getattr(controller, "trim_state", None)
    us = getattr(controller, "trim_params", None)
    if xs is None or us is None:
        trim = find_trim(model)
        xs, us = trim.state, trim.params
    return _cached(model, tuple(np.asarray(xs, dtype=float)), tuple(np.asarray(us, dtype=float)))
