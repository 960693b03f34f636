"""Recovery from any attitude: a geometric attitude controller that hands over to the LQR.

``large-basin`` is a switching law between two controllers on the ``stroke`` family:

* far from hover, a **geometric attitude controller** (after Lee, Leok & McClamroch 2010,
  "Geometric tracking control of a quadrotor UAV on SE(3)", 49th IEEE CDC) that turns body z
  to a desired thrust direction ``b3d`` with the commanded angular acceleration::

      alpha = -k_R * e_R - k_W * (omega_b - omega*)    (per body axis, * element-wise)
      tau = I alpha + omega_b x I omega_b

  The attitude error ``e_R`` is one of two (``LargeBasinGains.error``):

  ``heading`` (default, :func:`heading_error`)
      the rotation vector of ``R_d^T R``, ``R_d = Rz(yaw) R_t`` with ``yaw`` the ZYX yaw of
      ``R`` and ``R_t`` the smallest rotation from ``e3`` to ``b3d`` seen in the heading frame:
      the LQR's own tilt error (:func:`mfi.control.errors.state_error`), with its yaw part.  A
      tilt beyond 90 deg about the pitch axis reads as a roll beyond 90 deg (ZYX pitch stays
      within +-90 deg), so the law flips about roll, the axis with 7 times the angular
      acceleration of pitch;
  ``geodesic`` (:func:`tilt_error`)
      with ``d = R^T b3d`` (body frame) and ``theta`` the tilt, ``cos theta = d_z``,
      ``e_R = theta (d_y, -d_x, 0) / sin(theta)``, the gradient of ``Psi = theta^2 / 2`` on the
      sphere of thrust directions, ``dPsi/dt = e_R . omega_b``.  Its only critical points are
      upright (the minimum) and exactly inverted (the maximum, where the direction is undefined
      and the law picks the body x axis); it turns along the great circle, about pitch when the
      tilt is about pitch.

  The torque goes to the steering parameters through the inverse of the family's identified
  torque Jacobian (:mod:`mfi.authority`), ``(phi0, dPhi, kappa) = u*[:3] + J^-1 tau``, clipped
  to the box.
  Lift: a vertical acceleration ``a_z = sat(-k_pz z - k_vz v_z)`` becomes the frequency
  ``f = f* sqrt((g + a_z) / (g cos tilt))`` while body z points up (``cos tilt > 0``) and the
  lowest frequency while it points down (the lift then pushes the vehicle down); the horizontal
  acceleration command, which tilts ``b3d`` by at most ``tilt_max``, is scaled by
  ``max(0, cos tilt)`` (tilt priority: the position waits for the attitude);
* near hover, the **LQR** (:mod:`mfi.control.lqr`) on the error about the periodic hover orbit.

Switching (memory ``c = [mode, 4 LQR integrators]``): a flight starts in the LQR if its tilt is
below ``out_tilt`` and its rate error ``|omega_b - omega*|`` below ``in_rate`` (a start the LQR
recovers on its own: tilted, but not spinning), otherwise in the geometric law; the geometric
law hands over when the tilt is below ``in_tilt`` and the rate error below ``in_rate``, and the
LQR hands back only when the tilt exceeds ``out_tilt`` or the rate error ``out_rate``.  The gap
between the two sets is the hysteresis that keeps the law from chattering; the LQR's integrators
start from zero at each handover.

The law is compiled (:func:`large_basin_law`, registered as :data:`LAW`);
:meth:`LargeBasinController.update_reference` is the same law in plain numpy (its LQR branch is
the LQR controller's own ``update``), for tests.  ``docs/control.md`` has the gains, the basin
and the argument why it does not get stuck.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mfi.control.lqr import LAYOUT as LQR_LAYOUT
from mfi.control.lqr import N_INT, lqr_law
from mfi.control.protocol import CompiledLaw, Law, Layout, compiled_methods
from mfi.errors import MfiInputError
from mfi.jit import njit
from mfi.rotations import quat_mul, rotation_matrix, yaw_of
from mfi.slots import OMEGA, OMEGA0, POS, POS0, QUAT, QUAT0, VEL, VEL0

__all__ = ["LargeBasinGains", "LargeBasinController", "large_basin_law", "tilt_error",
           "tilt_potential", "heading_error", "ERRORS", "LAW", "LAYOUT", "MODE_GEOMETRIC",
           "MODE_LQR", "MODE_START"]

#: the attitude errors the geometric law can use (``LargeBasinGains.error``)
ERRORS = ("geodesic", "heading")
MODE_GEOMETRIC, MODE_LQR, MODE_START = 0.0, 1.0, -1.0
_N_C = 1 + N_INT

#: The compiled law's data: the LQR's data (:data:`mfi.control.lqr.LAYOUT`), then J^-1 (3, 3)
#: row by row, inertia, k_R, k_W, k_p, k_v (horizontal), AH = a_h_max, k_pz, k_vz, a_z_max, g,
#: CIN = cos(in_tilt), WIN = in_rate, COUT = cos(out_tilt), WOUT = out_rate, and the attitude
#: error ERR (0: geodesic tilt error on S^2, 1: heading-frame rotation vector).
LAYOUT = Layout(("LQR", LQR_LAYOUT.size), ("JINV", 9), ("I", 3), ("KR", 3), ("KW", 3),
                ("KP", 1), ("KV", 1), ("AH", 1), ("KPZ", 1), ("KVZ", 1), ("AZ", 1), ("G", 1),
                ("CIN", 1), ("WIN", 1), ("COUT", 1), ("WOUT", 1), ("ERR", 1))
D = LAYOUT.at
LQ = LQR_LAYOUT.at  # the LQR's fields, at D.LQR + LQ.* in this law's data
_N_LQR = LQR_LAYOUT.size
_EPS_AXIS = 1e-9  # below this |d_x, d_y| with d_z < 0 the vehicle is exactly inverted


@dataclass(frozen=True)
class LargeBasinGains:
    """Gains of the geometric law and the switching thresholds (``docs/control.md``).

    ``k_R`` [1/s^2] and ``k_W`` [1/s] per body axis (roll, pitch, yaw; the geodesic error has no
    yaw part, so it leaves ``k_R[2]`` unused); position gains in 1/s^2 and 1/s, accelerations in
    m/s^2; angles in degrees, rates in rad/s.  The defaults were chosen by simulation
    (``docs/control.md``); for a double integrator under one wingbeat ``T`` of zero-order hold
    (``k_R T^2 = 0.96, 0.36``, ``k_W T = 1.47, 1.16`` for roll, pitch) they place the poles at
    ``|z| = 0.10, 0.10`` (roll, near dead-beat) and ``0.63, 0.03`` (pitch); the aerodynamic rate
    damping is left out of that count.
    """

    k_R: tuple = (16000.0, 6000.0, 3000.0)
    k_W: tuple = (190.0, 150.0, 60.0)
    k_p: float = 25.0
    k_v: float = 10.0
    tilt_max_deg: float = 20.0
    k_pz: float = 25.0
    k_vz: float = 10.0
    a_z_max: float = 3.0
    in_tilt_deg: float = 20.0
    in_rate: float = 10.0
    out_tilt_deg: float = 60.0
    out_rate: float = 60.0
    #: the attitude error (:data:`ERRORS`): ``geodesic`` (tilt on S^2, :func:`tilt_error`) or
    #: ``heading`` (rotation vector in the heading frame, :func:`heading_error`)
    error: str = "heading"

    def __post_init__(self) -> None:
        if self.error not in ERRORS:
            raise MfiInputError(f"the large-basin error must be one of {list(ERRORS)}, "
                                f"got {self.error!r}")
        if len(self.k_R) != 3 or len(self.k_W) != 3 or min(*self.k_R, *self.k_W) < 0:
            raise MfiInputError("k_R and k_W need three gains >= 0 (roll, pitch, yaw)")
        if not (0 < self.in_tilt_deg < self.out_tilt_deg <= 180
                and 0 < self.in_rate < self.out_rate):
            raise MfiInputError("the handover needs 0 < in_tilt_deg < out_tilt_deg <= 180 and "
                                "0 < in_rate < out_rate (the gap is the hysteresis)")


@dataclass(frozen=True, eq=False)
class LargeBasinController:
    """The switching law of the module docstring (a :class:`mfi.control.protocol.Controller`).

    Attributes
    ----------
    lqr : LQRController, the hover controller it hands over to (``stroke`` family).
    J_inv : (3, 3) inverse of ``d(tau_x, tau_y, tau_z) / d(phi0, dPhi, kappa)`` [1 / N m].
    inertia : (3,) principal inertia [kg m^2].  g : gravity [m/s^2].
    gains : LargeBasinGains.
    """

    lqr: object
    J_inv: np.ndarray
    inertia: np.ndarray
    g: float
    gains: LargeBasinGains = LargeBasinGains()
    name: str = "large-basin"
    kinematics: str = "stroke"

    @property
    def lo(self) -> np.ndarray:
        return self.lqr.lo

    @property
    def hi(self) -> np.ndarray:
        return self.lqr.hi

    @cached_property
    def law(self) -> CompiledLaw:
        k = self.gains
        data = LAYOUT.pack(
            LQR=self.lqr.law.data, JINV=self.J_inv, I=self.inertia, KR=k.k_R, KW=k.k_W,
            KP=k.k_p, KV=k.k_v, AH=self.g * math.tan(math.radians(k.tilt_max_deg)), KPZ=k.k_pz,
            KVZ=k.k_vz, AZ=k.a_z_max, G=self.g, CIN=math.cos(math.radians(k.in_tilt_deg)),
            WIN=k.in_rate, COUT=math.cos(math.radians(k.out_tilt_deg)), WOUT=k.out_rate,
            ERR=ERRORS.index(k.error))
        return CompiledLaw(LAW, data, c0=np.r_[MODE_START, np.zeros(N_INT)])

    init, update = compiled_methods()

    def update_reference(self, x: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The law in plain numpy (the compiled one is tested against it)."""
        k, xs = self.gains, self.lqr.trim_state
        R = rotation_matrix(x[QUAT])
        cos_tilt = R[2, 2]
        rate = float(np.linalg.norm(x[OMEGA] - xs[OMEGA]))
        inner = cos_tilt > math.cos(math.radians(k.in_tilt_deg)) and rate < k.in_rate
        outer = cos_tilt > math.cos(math.radians(k.out_tilt_deg)) and rate < k.out_rate
        mode = c[0]
        if mode == MODE_START:
            mode = MODE_LQR if outer and rate < k.in_rate else MODE_GEOMETRIC
            z = np.zeros(N_INT)
        elif mode == MODE_LQR:
            mode = MODE_LQR if outer else MODE_GEOMETRIC
            z = c[1:]
        else:
            mode = MODE_LQR if inner else MODE_GEOMETRIC
            z = np.zeros(N_INT)
        if mode == MODE_LQR:
            u, z_next = self.lqr.update(x, z)
            return u, np.r_[mode, z_next]
        return self._geometric_reference(x, R), np.r_[mode, np.zeros(N_INT)]

    def _geometric_reference(self, x: np.ndarray, R: np.ndarray) -> np.ndarray:
        k, xs, us = self.gains, self.lqr.trim_state, self.lqr.trim_params
        cos_tilt = R[2, 2]
        a_h = -k.k_p * x[POS][:2] - k.k_v * x[VEL][:2]
        a_h_max = self.g * math.tan(math.radians(k.tilt_max_deg))
        n = float(np.linalg.norm(a_h))
        if n > a_h_max:
            a_h *= a_h_max / n
        a_h *= max(0.0, cos_tilt)
        a_z = float(np.clip(-k.k_pz * x[POS0 + 2] - k.k_vz * x[VEL0 + 2], -k.a_z_max,
                            k.a_z_max))
        b3d = np.r_[a_h, self.g]
        b3d /= np.linalg.norm(b3d)
        e = tilt_error(R.T @ b3d) if k.error == "geodesic" else heading_error(R, b3d)
        w = x[OMEGA]
        alpha = -np.asarray(k.k_R) * e - np.asarray(k.k_W) * (w - xs[OMEGA])
        I = self.inertia
        tau = I * alpha + np.cross(w, I * w)
        steer = us[:3] + self.J_inv @ tau
        ratio = (self.g + a_z) / (self.g * cos_tilt) if cos_tilt > 0.0 else 0.0
        f = us[3] * math.sqrt(max(ratio, 0.0))
        return np.clip(np.r_[steer, f], self.lo, self.hi)


def tilt_potential(d: np.ndarray) -> float:
    """``Psi = theta^2 / 2`` of a desired direction ``d`` (3,) in the body frame.

    ``theta`` is the angle between body z and ``d``; ``Psi`` is 0 upright, ``pi^2 / 2`` exactly
    inverted.
    """
    d = np.asarray(d, dtype=float)
    return 0.5 * math.atan2(math.hypot(d[0], d[1]), d[2]) ** 2


def tilt_error(d: np.ndarray) -> np.ndarray:
    """``e_R`` (3,) of a unit desired direction ``d`` in the body frame (module docstring).

    ``dPsi/dt = e_R . omega_b`` for :func:`tilt_potential`; exactly inverted, ``(pi, 0, 0)``.
    """
    d = np.asarray(d, dtype=float)
    s = math.hypot(d[0], d[1])  # sin(theta)
    if s < _EPS_AXIS:
        return np.array([math.pi, 0.0, 0.0]) if d[2] < 0.0 else np.zeros(3)
    return np.array([d[1], -d[0], 0.0]) * (math.atan2(s, d[2]) / s)


def heading_error(R: np.ndarray, b3d: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) of ``R_d^T R`` with ``R_d = Rz(yaw) R_t``, in the body frame.

    ``yaw`` is the ZYX yaw of ``R`` (3, 3) and ``R_t`` the smallest rotation taking ``e3`` to the
    desired direction ``b3d`` (3,, unit, world frame) seen in the heading frame: the tilt error
    in the coordinates of the LQR (:func:`mfi.control.errors.state_error`), with its yaw part.
    A tilt of more than 90 deg about the pitch axis reads as a roll of more than 90 deg, so the
    law flips about the strong roll axis; zero upright at any yaw.
    """
    from scipy.spatial.transform import Rotation  # lazy: start-up time

    yaw = math.atan2(R[1, 0], R[0, 0])
    c, s = math.cos(yaw), math.sin(yaw)
    R_h = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ R
    b = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ np.asarray(b3d, dtype=float)
    axis = np.cross([0.0, 0.0, 1.0], b)
    n = np.linalg.norm(axis)
    R_t = np.eye(3) if n < 1e-15 else Rotation.from_rotvec(
        axis / n * math.atan2(n, b[2])).as_matrix()
    return Rotation.from_matrix(R_t.T @ R_h).as_rotvec()


@njit(cache=True)
def _heading_error(qw, qx, qy, qz, bx, by, bz):
    """:func:`heading_error` from the quaternion and ``b3d`` (world), compiled."""
    yaw = yaw_of(qw, qx, qy, qz)
    ch, sh = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    h0, h1, h2, h3 = quat_mul(ch, 0.0, 0.0, -sh, qw, qx, qy, qz)
    c, s = math.cos(yaw), math.sin(yaw)
    hx, hy = c * bx + s * by, -s * bx + c * by  # b3d in the heading frame
    # smallest rotation e3 -> b: q_t = normalise(1 + b_z, -b_y, b_x, 0); error q_t^-1 q_h
    t0, t1, t2 = 1.0 + bz, -hy, hx
    tn = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    t0, t1, t2 = t0 / tn, t1 / tn, t2 / tn
    d0, d1, d2, d3 = quat_mul(t0, -t1, -t2, 0.0, h0, h1, h2, h3)
    if d0 < 0.0:
        d0, d1, d2, d3 = -d0, -d1, -d2, -d3
    vn = math.sqrt(d1 * d1 + d2 * d2 + d3 * d3)
    k = 2.0 * math.atan2(vn, d0) / vn if vn > 1e-12 else 2.0
    return k * d1, k * d2, k * d3


@njit(cache=True)
def _geometric_law(x, data, u):
    """The geometric attitude law (module docstring) into ``u``."""
    d = data
    qw, qx, qy, qz = x[QUAT0], x[QUAT0 + 1], x[QUAT0 + 2], x[QUAT0 + 3]
    s = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw * s, qx * s, qy * s, qz * s
    # R = R_WB; rows of R^T are the body axes in W
    r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
    r01 = 2.0 * (qx * qy - qw * qz)
    r02 = 2.0 * (qx * qz + qw * qy)
    r10 = 2.0 * (qx * qy + qw * qz)
    r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
    r12 = 2.0 * (qy * qz - qw * qx)
    r20 = 2.0 * (qx * qz - qw * qy)
    r21 = 2.0 * (qy * qz + qw * qx)
    r22 = 1.0 - 2.0 * (qx * qx + qy * qy)
    cos_tilt = r22
    px, py, pz = x[POS0], x[POS0 + 1], x[POS0 + 2]
    vx, vy, vz = x[VEL0], x[VEL0 + 1], x[VEL0 + 2]
    ax = -d[D.KP] * px - d[D.KV] * vx
    ay = -d[D.KP] * py - d[D.KV] * vy
    n = math.sqrt(ax * ax + ay * ay)
    if n > d[D.AH]:
        ax *= d[D.AH] / n
        ay *= d[D.AH] / n
    lean = max(0.0, cos_tilt)
    ax *= lean
    ay *= lean
    az = -d[D.KPZ] * pz - d[D.KVZ] * vz
    az = min(max(az, -d[D.AZ]), d[D.AZ])
    g = d[D.G]
    nb = math.sqrt(ax * ax + ay * ay + g * g)
    bx, by, bz = ax / nb, ay / nb, g / nb
    # desired direction in the body frame, d_b = R^T b3d
    dx = r00 * bx + r10 * by + r20 * bz
    dy = r01 * bx + r11 * by + r21 * bz
    dz = r02 * bx + r12 * by + r22 * bz
    sn = math.sqrt(dx * dx + dy * dy)  # sin(theta)
    e2 = 0.0
    if d[D.ERR] != 0.0:
        e0, e1, e2 = _heading_error(qw, qx, qy, qz, bx, by, bz)
    elif sn < _EPS_AXIS:
        e0, e1 = (math.pi, 0.0) if dz < 0.0 else (0.0, 0.0)
    else:
        k = math.atan2(sn, dz) / sn
        e0, e1 = k * dy, -k * dx
    wx, wy, wz = x[OMEGA0], x[OMEGA0 + 1], x[OMEGA0 + 2]
    ws = D.LQR + LQ.XS + OMEGA0  # the orbit's body rates
    a0 = -d[D.KR] * e0 - d[D.KW] * (wx - d[ws])
    a1 = -d[D.KR + 1] * e1 - d[D.KW + 1] * (wy - d[ws + 1])
    a2 = -d[D.KR + 2] * e2 - d[D.KW + 2] * (wz - d[ws + 2])
    Ix, Iy, Iz = d[D.I], d[D.I + 1], d[D.I + 2]
    t0 = Ix * a0 + (wy * Iz * wz - wz * Iy * wy)
    t1 = Iy * a1 + (wz * Ix * wx - wx * Iz * wz)
    t2 = Iz * a2 + (wx * Iy * wy - wy * Ix * wx)
    for i in range(3):
        j = D.JINV + 3 * i
        u[i] = d[D.LQR + LQ.US + i] + d[j] * t0 + d[j + 1] * t1 + d[j + 2] * t2
    ratio = (g + az) / (g * cos_tilt) if cos_tilt > 0.0 else 0.0
    u[3] = d[D.LQR + LQ.US + 3] * math.sqrt(max(ratio, 0.0))
    for i in range(4):
        u[i] = min(max(u[i], d[D.LQR + LQ.LO + i]), d[D.LQR + LQ.HI + i])


@njit(cache=True)
def large_basin_law(x, c, data, u, c_next):
    """The switching law compiled; ``data`` in the :data:`LAYOUT`, ``c`` (5,)."""
    d = data
    qw, qx, qy, qz = x[QUAT0], x[QUAT0 + 1], x[QUAT0 + 2], x[QUAT0 + 3]
    q2 = qw * qw + qx * qx + qy * qy + qz * qz
    cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy) / q2
    ws = D.LQR + LQ.XS + OMEGA0  # the orbit's body rates
    r0 = x[OMEGA0] - d[ws]
    r1 = x[OMEGA0 + 1] - d[ws + 1]
    r2 = x[OMEGA0 + 2] - d[ws + 2]
    rate = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    inner = cos_tilt > d[D.CIN] and rate < d[D.WIN]
    outer = cos_tilt > d[D.COUT] and rate < d[D.WOUT]
    mode = c[0]
    keep = mode == MODE_LQR
    if mode == MODE_START:
        mode = MODE_LQR if (outer and rate < d[D.WIN]) else MODE_GEOMETRIC
    elif mode == MODE_LQR:
        mode = MODE_LQR if outer else MODE_GEOMETRIC
    else:
        mode = MODE_LQR if inner else MODE_GEOMETRIC
    c_next[0] = mode
    if mode == MODE_LQR:
        z = np.zeros(_N_C - 1)
        if keep:
            for i in range(_N_C - 1):
                z[i] = c[1 + i]
        zn = np.empty(_N_C - 1)
        lqr_law(x, z, d[D.LQR:D.LQR + _N_LQR], u, zn)
        for i in range(_N_C - 1):
            c_next[1 + i] = zn[i]
    else:
        _geometric_law(x, d, u)
        for i in range(_N_C - 1):
            c_next[1 + i] = 0.0


LAW = Law("large-basin", large_basin_law, "a geometric attitude law from any attitude that "
          "hands over to the lqr near hover, with hysteresis", LAYOUT)
