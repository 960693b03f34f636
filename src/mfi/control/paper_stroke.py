"""The paper's design method on a kinematics family with pitch authority ("paper-stroke").

The method of the paper (sections 6-7), unchanged: the four decoupled SISO models S1-S4, their
ZOH discretisation and pole placement (:func:`mfi.control.paper.design_paper`, the default poles
of :data:`mfi.control.linear.DEFAULT_POLES_S`), and an inverse map from the desired mean torques
to the wing parameters.  Two things differ from the ``paper`` controller, both the model's facts
rather than new design freedom:

* the kinematics are the ``stroke`` family, whose torque map is linear and decoupled enough for
  the paper's inverse: its Jacobian at the neutral wingbeat (:mod:`mfi.authority`) is inverted,
  ``(phi0, dPhi, kappa) = J^-1 (u_eta, u_theta, u_psi)``, and the frequency follows eq. 13,
  ``f = f* (1 + rho sat(u_z))``;
* the loops act on the error about the periodic hover orbit (:func:`mfi.sim.trim.find_trim`):
  the state sampled at stroke reversal is not at rest (``v_x = -19 mm/s``, ``omega_y = -4
  rad/s`` on the reference preset, ``docs/model.md``), and fed back raw, as the paper's eq. 15
  does, it holds the vehicle 14 mm off the hover point.

The law is compiled (:func:`paper_stroke_law`, registered as :data:`LAW`);
:meth:`PaperStrokeController.update_reference` is the same law in plain numpy, for tests.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mfi.control.paper import PaperDesign, _clip1
from mfi.control.protocol import CompiledLaw, Law, Layout, compiled_methods
from mfi.jit import njit
from mfi.rotations import euler_and_rates, euler_from_quat, euler_rates
from mfi.slots import OMEGA, POS, POS0, QUAT, VEL, VEL0

__all__ = ["PaperStrokeController", "paper_stroke_law", "LAW", "LAYOUT"]

#: The compiled law's data: gains of S1-S4; J^-1 (3, 3) row by row; the orbit's ZYX angles,
#: Euler rates, velocity and parameters; lo, hi; rho.
LAYOUT = Layout(("K1", 4), ("K2", 4), ("K3", 2), ("K4", 2), ("JINV", 9), ("RPY", 3),
                ("RATES", 3), ("V", 3), ("US", 4), ("LO", 4), ("HI", 4), ("RHO", 1))
D = LAYOUT.at


@dataclass(frozen=True, eq=False)
class PaperStrokeController:
    """The paper's SISO design on the ``stroke`` family, about the hover orbit.

    Attributes
    ----------
    design : PaperDesign
    J_inv : (3, 3) inverse of ``d(tau_x, tau_y, tau_z) / d(phi0, dPhi, kappa)`` [per N m].
    trim_state : (13,), trim_params : (4,) the hover orbit at wingbeat boundaries.
    lo, hi : (4,) parameter limits.  rho : frequency authority of eq. 13.
    """

    design: PaperDesign
    J_inv: np.ndarray
    trim_state: np.ndarray
    trim_params: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    rho: float = 0.1
    name: str = "paper-stroke"
    kinematics: str = "stroke"

    @cached_property
    def law(self) -> CompiledLaw:
        g, xs = self.design.gains, self.trim_state
        rpy = euler_from_quat(xs[QUAT])
        data = LAYOUT.pack(K1=g["S1"].K[0], K2=g["S2"].K[0], K3=g["S3"].K[0], K4=g["S4"].K[0],
                           JINV=self.J_inv, RPY=rpy, RATES=euler_rates(rpy, xs[OMEGA]),
                           V=xs[VEL], US=self.trim_params, LO=self.lo, HI=self.hi, RHO=self.rho)
        return CompiledLaw(LAW, data, c0=np.zeros(0))

    init, update = compiled_methods()

    def update_reference(self, x: np.ndarray) -> np.ndarray:
        """The law in plain numpy (the compiled one is tested against it)."""
        xs = self.trim_state
        rpy_s = euler_from_quat(xs[QUAT])
        rpy = euler_from_quat(x[QUAT])
        de = rpy - rpy_s
        dw = euler_rates(rpy, x[OMEGA]) - euler_rates(rpy_s, xs[OMEGA])
        dv = x[VEL] - xs[VEL]
        px, py, pz = x[POS]
        K = {k: v.K[0] for k, v in self.design.gains.items()}
        u_theta = -K["S1"] @ np.r_[px, de[1], dv[0], dw[1]]
        u_eta = -K["S2"] @ np.r_[py, de[0], dv[1], dw[0]]
        u_psi = -K["S3"] @ np.r_[de[2], dw[2]]
        u_z = -K["S4"] @ np.r_[pz, dv[2]]
        steer = self.trim_params[:3] + self.J_inv @ np.r_[u_eta, u_theta, u_psi]
        f = self.trim_params[3] * (1.0 + self.rho * float(np.clip(u_z, -1.0, 1.0)))
        return np.clip(np.r_[steer, f], self.lo, self.hi)


@njit(cache=True)
def paper_stroke_law(x, c, data, u, c_next):
    """The ``paper-stroke`` law compiled; ``data`` in the :data:`LAYOUT`."""
    d = data
    roll, pitch, yaw, droll, dpitch, dyaw = euler_and_rates(x)
    e0, e1, e2 = roll - d[D.RPY], pitch - d[D.RPY + 1], yaw - d[D.RPY + 2]
    w0, w1, w2 = droll - d[D.RATES], dpitch - d[D.RATES + 1], dyaw - d[D.RATES + 2]
    v0, v1, v2 = x[VEL0] - d[D.V], x[VEL0 + 1] - d[D.V + 1], x[VEL0 + 2] - d[D.V + 2]
    px, py, pz = x[POS0], x[POS0 + 1], x[POS0 + 2]
    u_theta = -(d[D.K1] * px + d[D.K1 + 1] * e1 + d[D.K1 + 2] * v0 + d[D.K1 + 3] * w1)
    u_eta = -(d[D.K2] * py + d[D.K2 + 1] * e0 + d[D.K2 + 2] * v1 + d[D.K2 + 3] * w0)
    u_psi = -(d[D.K3] * e2 + d[D.K3 + 1] * w2)
    u_z = -(d[D.K4] * pz + d[D.K4 + 1] * v2)
    for i in range(3):
        j = D.JINV + 3 * i
        u[i] = d[D.US + i] + d[j] * u_eta + d[j + 1] * u_theta + d[j + 2] * u_psi
    u[3] = d[D.US + 3] * (1.0 + d[D.RHO] * _clip1(u_z))
    for i in range(4):
        u[i] = min(max(u[i], d[D.LO + i]), d[D.HI + i])


LAW = Law("paper-stroke", paper_stroke_law, "the paper's design on the stroke family, about "
          "the hover orbit, through the inverse torque Jacobian", LAYOUT)
