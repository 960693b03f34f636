"""The paper's design method with its poles tuned on the simulator ("paper-tuned").

The architecture of the paper (sections 6-7), unchanged: the four decoupled SISO models S1-S4,
their ZOH discretisation and pole placement per loop (:func:`mfi.control.paper.design_paper`),
eq. 15 for the mean torques, eq. 10 for ``(alpha_r, alpha_l, gamma)`` and eq. 13 for the
frequency.  Three things differ from the ``paper`` controller:

* the kinematics are ``paper-liftmax`` (:mod:`mfi.kinematics.paper`): eq. 8 about the model's
  lift maximum, where the roll map is odd and monotone, as the paper's choice of ``pi/4`` meant
  it to be;
* the loops act on the error about the periodic hover orbit (:func:`mfi.sim.trim.find_trim`,
  as ``paper-stroke``), with position and velocity in the heading frame (rotated by ``-yaw``, as
  the LQR's :mod:`mfi.control.errors`), so that S1 and S2 see the axes that pitch and roll
  actually tilt the lift along::

      e1 = [x_h, theta - theta*, vx_h - vx*, theta' - theta'*]      u_theta = -K1 e1
      e2 = [y_h, eta - eta*,     vy_h - vy*, eta' - eta'*]          u_eta   = -K2 e2
      e3 = [psi - psi*, psi' - psi'*]                               u_psi   = -K3 e3
      e4 = [z, vz - vz*]                                            u_z     = -K4 e4

  (``p_h = Rz(-psi) p``, ``v_h = Rz(-psi) v``; angles ZYX, rates Euler rates);
* the poles are :data:`TUNED_POLES_S`, found by optimisation on the nonlinear simulator over a
  set of starts that contains the paper's, under the input limits
  (``docs/scripts/tune_paper.py``), as the paper says it placed them.

The inverse about the orbit: ``(alpha_r, alpha_l) = sat(alpha* + B (u_theta, u_psi))`` (eq. 10's
linear part), ``gamma = Psi_eta^-1(Psi_eta(gamma*) + u_eta)`` with ``Psi_eta^-1`` the cubic of
eq. 10 as printed (``roll_inverse="cubic"``) or the identified roll table inverted on its
monotone branches (``"monotone"``), ``f = f* (1 + rho sat(u_z))``; all clipped to the family's
limits.  On ``paper-liftmax`` the orbit has ``alpha* = gamma* = 0``.

The law is compiled (:func:`paper_tuned_law`, registered as :data:`LAW`);
:meth:`PaperTunedController.update_reference` is the same law in plain numpy, for tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mfi.control.linear import DEFAULT_POLES_S
from mfi.control.paper import PaperDesign, _clip1, design_paper, roll_inverse, roll_tables
from mfi.control.protocol import CompiledLaw, Law, Layout, compiled_methods
from mfi.identify import IdentifiedModel, InverseMap
from mfi.jit import njit
from mfi.rotations import euler_and_rates, euler_from_quat, euler_rates
from mfi.slots import OMEGA, POS, POS0, QUAT, VEL, VEL0

__all__ = ["PaperTunedController", "paper_tuned_law", "pole_set", "pole_parameters",
           "POLE_PARAMETERS", "POLE_RATIOS", "DEFAULT_POLE_PARAMETERS", "TUNED_POLE_PARAMETERS",
           "TUNED_POLES_S", "TUNED_ROLL_INVERSE", "LAW", "LAYOUT"]

#: Within-pair ratios of the default poles (:data:`mfi.control.linear.DEFAULT_POLES_S`): S1
#: ``(-15, -18, -39, -45)`` is ``-w_pos (1, 1.2), -w_att (1, 45/39)``, and so on.  The pole search
#: keeps them and moves the pair speeds ``w`` (:func:`pole_set`).
POLE_RATIOS = {"S1": (18.0 / 15.0, 45.0 / 39.0), "S2": (14.0 / 12.0, 48.0 / 40.0),
               "S3": (52.0 / 40.0,), "S4": (9.0 / 7.0,)}
#: The order of the pole parameters: pair speeds [1/s].
POLE_PARAMETERS = ("S1 position", "S1 attitude", "S2 position", "S2 attitude", "S3", "S4")


def pole_set(w) -> dict[str, tuple[float, ...]]:
    """Continuous prototype poles [1/s] from the six pair speeds ``w`` of :data:`POLE_PARAMETERS`.

    ``S1 = (-w0, -r w0, -w1, -r' w1)`` with the ratios ``r`` of :data:`POLE_RATIOS`, likewise
    S2 from ``w2, w3``; ``S3 = (-w4, -r w4)``, ``S4 = (-w5, -r w5)``.
    """
    w = [float(v) for v in w]
    r = POLE_RATIOS
    return {"S1": (-w[0], -r["S1"][0] * w[0], -w[1], -r["S1"][1] * w[1]),
            "S2": (-w[2], -r["S2"][0] * w[2], -w[3], -r["S2"][1] * w[3]),
            "S3": (-w[4], -r["S3"][0] * w[4]),
            "S4": (-w[5], -r["S4"][0] * w[5])}


def pole_parameters(poles_s: dict) -> np.ndarray:
    """The six pair speeds (inverse of :func:`pole_set` on its image)."""
    return -np.array([poles_s["S1"][0], poles_s["S1"][2], poles_s["S2"][0], poles_s["S2"][2],
                      poles_s["S3"][0], poles_s["S4"][0]], dtype=float)


#: The default poles as pair speeds (the starting point of the search).
DEFAULT_POLE_PARAMETERS = pole_parameters(DEFAULT_POLES_S)
#: Pair speeds [1/s] of the poles of ``paper-tuned``, found by ``python
#: docs/scripts/tune_paper.py`` and one restart (``--from``): Nelder-Mead over the six pair
#: speeds of :func:`pole_set`, cost the mean recovery wingbeat over the 12 tuning starts plus
#: penalties for failures and final error, once per roll inverse.  These are the poles found
#: with the monotone inverse (rounded to 0.01 1/s); the search with the cubic inverse found
#: faster poles for the tuning starts, (28.61, 25.79, 27.62, 50.72, 52.90, 29.37), which
#: recover only 80.5 % of the held-out Monte Carlo starts (``--validate``; these: 99.5 % with the
#: cubic inverse).  ``docs/control.md``, "The paper's method, tuned", has the numbers.
TUNED_POLE_PARAMETERS = (24.64, 22.62, 31.00, 52.31, 66.17, 31.50)
TUNED_POLES_S = pole_set(TUNED_POLE_PARAMETERS)
#: The roll inverse of ``paper-tuned``: eq. 10 as printed, which with the poles above recovers
#: more of the held-out starts than the monotone table inverse (99.5 % against 92.5 %).
TUNED_ROLL_INVERSE = "cubic"

#: The compiled law's data: gains of S1-S4; B (2, 2) row by row; roll c [N m]; orbit frequency
#: FS = f* [Hz]; rho; roll inverse MODE (0 cubic, 1 monotone); SIGN of the roll torque at
#: gamma = +1; lengths of the two roll branches; TAU0, the roll torque of the orbit's gamma*
#: [N m]; the orbit's ZYX angles, Euler rates, heading-frame velocity and parameters; lo, hi;
#: then the branches (:func:`mfi.control.paper.roll_tables`).
LAYOUT = Layout(("K1", 4), ("K2", 4), ("K3", 2), ("K4", 2), ("B", 4), ("C", 1), ("FS", 1),
                ("RHO", 1), ("MODE", 1), ("SIGN", 1), ("NPOS", 1), ("NNEG", 1), ("TAU0", 1),
                ("RPY", 3), ("RATES", 3), ("V", 3), ("US", 4), ("LO", 4), ("HI", 4),
                ("TABLES", None))
D = LAYOUT.at


@dataclass(frozen=True, eq=False)
class PaperTunedController:
    """The paper's SISO design on ``paper-liftmax``, about the hover orbit, tuned poles.

    Attributes
    ----------
    design : PaperDesign
    inverse : InverseMap, the identified eq. 10 (``B``, roll branches).
    roll_c : float, ``c`` of eq. 9 [N m].
    roll_inverse : ``"cubic"`` (eq. 10 as printed) or ``"monotone"``.
    trim_state : (13,), trim_params : (4,) the hover orbit at wingbeat boundaries.
    lo, hi : (4,) parameter limits.  rho : frequency authority of eq. 13.
    """

    design: PaperDesign
    inverse: InverseMap
    roll_c: float
    roll_inverse: str
    trim_state: np.ndarray
    trim_params: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    rho: float = 0.1
    name: str = "paper-tuned"
    kinematics: str = "paper-liftmax"

    @classmethod
    def build(cls, ident: IdentifiedModel, trim, g: float, inertia: np.ndarray,
              lo: np.ndarray, hi: np.ndarray, rho: float = 0.1,
              roll_inverse: str = TUNED_ROLL_INVERSE, poles_s: dict | None = None,
              kinematics: str = "paper-liftmax") -> PaperTunedController:
        """Design on the identified model ``ident`` and the orbit ``trim`` (a Trim)."""
        if roll_inverse not in ("cubic", "monotone"):
            raise ValueError(f"roll_inverse must be 'cubic' or 'monotone', not {roll_inverse!r}")
        design = design_paper(g, inertia, ident.f0_hz, rho,
                              TUNED_POLES_S if poles_s is None else poles_s)
        return cls(design=design, inverse=ident.inverse(rho), roll_c=ident.torque_map.c,
                   roll_inverse=roll_inverse, trim_state=np.array(trim.state, dtype=float),
                   trim_params=np.array(trim.params, dtype=float), lo=np.asarray(lo, float),
                   hi=np.asarray(hi, float), rho=rho, kinematics=kinematics)

    def _roll_torque(self, gamma: float) -> float:
        """``Psi_eta(gamma)`` [N m] of the inverse in use (cubic fit or identified table)."""
        if self.roll_inverse == "cubic":
            return self.roll_c * gamma ** 3
        inv = self.inverse
        g = np.r_[inv.neg_gamma, inv.pos_gamma]
        t = np.r_[inv.neg_tau, inv.pos_tau]
        o = np.argsort(g)
        return float(np.interp(gamma, g[o], t[o]))

    @cached_property
    def law(self) -> CompiledLaw:
        g, inv, xs = self.design.gains, self.inverse, self.trim_state
        rpy = euler_from_quat(xs[QUAT])
        data = LAYOUT.pack(
            K1=g["S1"].K[0], K2=g["S2"].K[0], K3=g["S3"].K[0], K4=g["S4"].K[0], B=inv.B,
            C=self.roll_c, FS=self.trim_params[3], RHO=self.rho,
            MODE=0.0 if self.roll_inverse == "cubic" else 1.0, SIGN=inv.pos_sign,
            NPOS=len(inv.pos_tau), NNEG=len(inv.neg_tau),
            TAU0=self._roll_torque(self.trim_params[2]), RPY=rpy,
            RATES=euler_rates(rpy, xs[OMEGA]), V=xs[VEL], US=self.trim_params, LO=self.lo,
            HI=self.hi, TABLES=roll_tables(inv))
        return CompiledLaw(LAW, data, c0=np.zeros(0))

    init, update = compiled_methods()

    def torques(self, x: np.ndarray) -> np.ndarray:
        """Eq. 15 on the orbit errors: ``(u_eta, u_theta, u_psi)`` [N m] and ``u_z``."""
        xs = self.trim_state
        rpy_s = euler_from_quat(xs[QUAT])
        rpy = euler_from_quat(x[QUAT])
        de = rpy - rpy_s
        dw = euler_rates(rpy, x[OMEGA]) - euler_rates(rpy_s, xs[OMEGA])
        c, s = math.cos(rpy[2]), math.sin(rpy[2])
        Rt = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # Rz(-yaw)
        p_h = Rt @ x[POS]
        dv = Rt @ x[VEL] - xs[VEL]
        K = {k: v.K[0] for k, v in self.design.gains.items()}
        u_theta = -K["S1"] @ np.r_[p_h[0], de[1], dv[0], dw[1]]
        u_eta = -K["S2"] @ np.r_[p_h[1], de[0], dv[1], dw[0]]
        u_psi = -K["S3"] @ np.r_[de[2], dw[2]]
        u_z = -K["S4"] @ np.r_[p_h[2], dv[2]]
        return np.array([u_eta, u_theta, u_psi, u_z])

    def update_reference(self, x: np.ndarray) -> np.ndarray:
        """The law in plain numpy (the compiled one is tested against it)."""
        u_eta, u_theta, u_psi, u_z = self.torques(np.asarray(x, dtype=float))
        us = self.trim_params
        a = us[:2] + self.inverse.B @ np.r_[u_theta, u_psi]
        tau = self._roll_torque(us[2]) + u_eta
        if self.roll_inverse == "cubic":
            gamma = float(np.cbrt(tau / self.roll_c))
        else:
            gamma = self.inverse.gamma(tau)
        f = us[3] * (1.0 + self.rho * float(np.clip(u_z, -1.0, 1.0)))
        out = np.r_[np.clip(a, -1.0, 1.0), np.clip(gamma, -1.0, 1.0), f]
        return np.clip(out, self.lo, self.hi)


@njit(cache=True)
def paper_tuned_law(x, c, data, u, c_next):
    """The ``paper-tuned`` law compiled; ``data`` in the :data:`LAYOUT`."""
    d = data
    roll, pitch, yaw, droll, dpitch, dyaw = euler_and_rates(x)
    cy, sy = math.cos(yaw), math.sin(yaw)
    x0, y0, z0 = x[POS0], x[POS0 + 1], x[POS0 + 2]
    vx, vy, vz = x[VEL0], x[VEL0 + 1], x[VEL0 + 2]
    px, py = cy * x0 + sy * y0, -sy * x0 + cy * y0
    v0 = cy * vx + sy * vy - d[D.V]
    v1 = -sy * vx + cy * vy - d[D.V + 1]
    v2 = vz - d[D.V + 2]
    e0, e1, e2 = roll - d[D.RPY], pitch - d[D.RPY + 1], yaw - d[D.RPY + 2]
    w0, w1, w2 = droll - d[D.RATES], dpitch - d[D.RATES + 1], dyaw - d[D.RATES + 2]
    u_theta = -(d[D.K1] * px + d[D.K1 + 1] * e1 + d[D.K1 + 2] * v0 + d[D.K1 + 3] * w1)
    u_eta = -(d[D.K2] * py + d[D.K2 + 1] * e0 + d[D.K2 + 2] * v1 + d[D.K2 + 3] * w0)
    u_psi = -(d[D.K3] * e2 + d[D.K3 + 1] * w2)
    u_z = -(d[D.K4] * z0 + d[D.K4 + 1] * v2)
    u[0] = _clip1(d[D.US] + d[D.B] * u_theta + d[D.B + 1] * u_psi)
    u[1] = _clip1(d[D.US + 1] + d[D.B + 2] * u_theta + d[D.B + 3] * u_psi)
    tau = d[D.TAU0] + u_eta
    u[2] = roll_inverse(tau, d, D.C, D.MODE, D.SIGN, D.NPOS, D.NNEG, D.TABLES)
    u[3] = d[D.FS] * (1.0 + d[D.RHO] * _clip1(u_z))
    for i in range(4):
        u[i] = min(max(u[i], d[D.LO + i]), d[D.HI + i])


LAW = Law("paper-tuned", paper_tuned_law, "the paper's design on paper-liftmax about the hover "
          "orbit, in the heading frame, with poles tuned on the simulator", LAYOUT)
