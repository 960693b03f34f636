"""The paper's hover controller (sections 6-7), cascaded through eqs. 15, 13, 10 and 8.

Four decoupled pole-placement loops on the sampled state (world position, ZYX Euler angles and
their rates) give mean torques and ``u_z``; the inverse map of eq. 10 turns the torques into
``(alpha_r, alpha_l, gamma)`` and eq. 13 turns ``u_z`` into the frequency.

Two variants of the roll inverse:

``"cubic"`` (controller ``paper``)
    eq. 10 as printed, ``gamma = sat((tau_eta / c)^(1/3))`` -- faithful to the paper;
``"monotone"`` (controller ``paper-monotone``)
    the identified roll table inverted on its monotone branches (:class:`mfi.identify.InverseMap`),
    the inverse that is right for the map as it really is.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mfi.control.linear import DEFAULT_POLES_S, PlaceResult, discretize_zoh, paper_models, place
from mfi.control.protocol import CompiledLaw, Law, Layout, compiled_methods
from mfi.identify import IdentifiedModel, InverseMap
from mfi.jit import njit
from mfi.rotations import euler_and_rates, euler_from_quat, euler_rates  # euler_rates re-exported
from mfi.slots import OMEGA, POS, POS0, QUAT, VEL, VEL0

__all__ = ["PaperDesign", "design_paper", "PaperController", "euler_rates", "paper_law",
           "roll_inverse", "roll_tables", "LAW", "LAYOUT"]

#: The compiled law's data: gains of S1-S4; the inverse map's B (2, 2) row by row; roll c
#: [N m]; f0 [Hz]; rho; roll inverse MODE (0 cubic, 1 monotone); SIGN of the roll torque at
#: gamma = +1; lengths of the two roll branches; then the branches (:func:`roll_tables`).
LAYOUT = Layout(("K1", 4), ("K2", 4), ("K3", 2), ("K4", 2), ("B", 4), ("C", 1), ("F0", 1),
                ("RHO", 1), ("MODE", 1), ("SIGN", 1), ("NPOS", 1), ("NNEG", 1),
                ("TABLES", None))
D = LAYOUT.at


@dataclass(frozen=True)
class PaperDesign:
    """Discrete models and gains of the four loops.

    Attributes
    ----------
    T0 : wingbeat period [s].  models : dict name -> (Ad, bd).  gains : dict name -> PlaceResult.
    poles_s : continuous prototype poles.  vertex_poles : closed-loop eigenvalues of S1 and S2
    for ``dz = -1`` and ``+1`` (the vertices of the uncertainty set) with the nominal gains.
    """

    T0: float
    models: dict
    gains: dict[str, PlaceResult]
    poles_s: dict
    vertex_poles: dict


def design_paper(g: float, inertia: np.ndarray, f0_hz: float, rho: float,
                 poles_s: dict | None = None) -> PaperDesign:
    """ZOH-discretise S1-S4 over ``T0 = 1/f0`` and place the poles ``z = exp(s T0)``."""
    poles_s = dict(DEFAULT_POLES_S if poles_s is None else poles_s)
    T0 = 1.0 / f0_hz
    nominal = paper_models(g, inertia, rho)
    models, gains = {}, {}
    for name, mdl in nominal.items():
        Ad, bd = discretize_zoh(mdl.A, mdl.b, T0)
        models[name] = (Ad, bd)
        gains[name] = place(Ad, bd, np.exp(np.asarray(poles_s[name]) * T0))
    vertex = {}
    for dz in (-1.0, 1.0):
        for name, mdl in paper_models(g, inertia, rho, dz).items():
            if name in ("S1", "S2"):
                Ad, bd = discretize_zoh(mdl.A, mdl.b, T0)
                vertex[f"{name} dz={dz:+g}"] = np.linalg.eigvals(Ad - bd @ gains[name].K)
    return PaperDesign(T0=T0, models=models, gains=gains, poles_s=poles_s, vertex_poles=vertex)


@dataclass(frozen=True, eq=False)
class PaperController:
    """The paper's controller (a :class:`mfi.control.protocol.Controller`, compiled law)."""

    design: PaperDesign
    inverse: InverseMap
    roll_c: float
    roll_inverse: str = "cubic"
    name: str = "paper"
    kinematics: str = "paper"

    @classmethod
    def build(cls, ident: IdentifiedModel, g: float, inertia: np.ndarray, rho: float = 0.1,
              roll_inverse: str = "cubic", poles_s: dict | None = None) -> PaperController:
        design = design_paper(g, inertia, ident.f0_hz, rho, poles_s)
        name = "paper" if roll_inverse == "cubic" else "paper-monotone"
        return cls(design=design, inverse=ident.inverse(rho), roll_c=ident.torque_map.c,
                   roll_inverse=roll_inverse, name=name, kinematics=ident.roll_parameterization)

    @property
    def lo(self) -> np.ndarray:
        return np.r_[-1.0, -1.0, -1.0, self.inverse.frequency(-1.0)]

    @property
    def hi(self) -> np.ndarray:
        return np.r_[1.0, 1.0, 1.0, self.inverse.frequency(1.0)]

    @cached_property
    def law(self) -> CompiledLaw:
        g, inv = self.design.gains, self.inverse
        data = LAYOUT.pack(K1=g["S1"].K[0], K2=g["S2"].K[0], K3=g["S3"].K[0], K4=g["S4"].K[0],
                           B=inv.B, C=self.roll_c, F0=inv.f0_hz, RHO=inv.rho,
                           MODE=0.0 if self.roll_inverse == "cubic" else 1.0, SIGN=inv.pos_sign,
                           NPOS=len(inv.pos_tau), NNEG=len(inv.neg_tau), TABLES=roll_tables(inv))
        return CompiledLaw(LAW, data, c0=np.zeros(0))

    init, update = compiled_methods()

    def torques(self, x: np.ndarray) -> np.ndarray:
        """Eq. 15: ``(u_eta, u_theta, u_psi)`` [N m] and ``u_z`` for state ``x`` (13,)."""
        rpy = euler_from_quat(x[QUAT])
        rates = euler_rates(rpy, x[OMEGA])
        K = {k: v.K[0] for k, v in self.design.gains.items()}
        px, py, pz = x[POS]
        vx, vy, vz = x[VEL]
        u_theta = -K["S1"] @ np.r_[px, rpy[1], vx, rates[1]]
        u_eta = -K["S2"] @ np.r_[py, rpy[0], vy, rates[0]]
        u_psi = -K["S3"] @ np.r_[rpy[2], rates[2]]
        u_z = -K["S4"] @ np.r_[pz, vz]
        return np.array([u_eta, u_theta, u_psi, u_z])

    def update_reference(self, x: np.ndarray) -> np.ndarray:
        """The same law in plain numpy, from :meth:`torques` and the inverse map (for tests)."""
        u_eta, u_theta, u_psi, u_z = self.torques(x)
        ar, al = self.inverse.alphas(u_theta, u_psi)
        if self.roll_inverse == "cubic":
            gamma = float(np.clip(np.cbrt(u_eta / self.roll_c), -1.0, 1.0))
        else:
            gamma = self.inverse.gamma(u_eta)
        return np.array([ar, al, gamma, self.inverse.frequency(u_z)])


@njit(cache=True)
def _clip1(v):
    return min(max(v, -1.0), 1.0)


def roll_tables(inv: InverseMap) -> np.ndarray:
    """The roll branches of ``inv`` as a law's data reads them (:func:`roll_inverse`):
    ``pos_tau, pos_gamma, neg_tau, neg_gamma``."""
    return np.concatenate([inv.pos_tau, inv.pos_gamma, inv.neg_tau, inv.neg_gamma])


@njit(cache=True)
def roll_inverse(tau, d, i_c, i_mode, i_sign, i_npos, i_nneg, i_tables):
    """``gamma`` for the roll torque ``tau`` [N m]: eq. 10's cubic ``sat((tau / c)^(1/3))``
    (``d[i_mode] == 0``) or the identified roll branches interpolated (:func:`roll_tables`
    at ``d[i_tables:]``, their lengths at ``i_npos, i_nneg``), the branch picked by the sign of
    the torque against ``d[i_sign]``; ``i_*`` are the offsets in the law's data ``d``."""
    if d[i_mode] == 0.0:
        return _clip1(np.cbrt(tau / d[i_c]))
    n_pos, n_neg = int(d[i_npos]), int(d[i_nneg])
    o = i_tables
    if (tau >= 0) == (d[i_sign] > 0):
        return np.interp(tau, d[o:o + n_pos], d[o + n_pos:o + 2 * n_pos])
    o += 2 * n_pos
    return np.interp(tau, d[o:o + n_neg], d[o + n_neg:o + 2 * n_neg])


@njit(cache=True)
def paper_law(x, c, data, u, c_next):
    """The paper's law (eqs. 15, 10, 13) compiled; ``data`` in the :data:`LAYOUT`."""
    roll, pitch, yaw, droll, dpitch, dyaw = euler_and_rates(x)
    d = data
    px, py, pz = x[POS0], x[POS0 + 1], x[POS0 + 2]
    vx, vy, vz = x[VEL0], x[VEL0 + 1], x[VEL0 + 2]
    u_theta = -(d[D.K1] * px + d[D.K1 + 1] * pitch + d[D.K1 + 2] * vx + d[D.K1 + 3] * dpitch)
    u_eta = -(d[D.K2] * py + d[D.K2 + 1] * roll + d[D.K2 + 2] * vy + d[D.K2 + 3] * droll)
    u_psi = -(d[D.K3] * yaw + d[D.K3 + 1] * dyaw)
    u_z = -(d[D.K4] * pz + d[D.K4 + 1] * vz)
    u[0] = _clip1(d[D.B] * u_theta + d[D.B + 1] * u_psi)
    u[1] = _clip1(d[D.B + 2] * u_theta + d[D.B + 3] * u_psi)
    u[2] = roll_inverse(u_eta, d, D.C, D.MODE, D.SIGN, D.NPOS, D.NNEG, D.TABLES)
    u[3] = d[D.F0] * (1.0 + d[D.RHO] * _clip1(u_z))


LAW = Law("paper", paper_law, "the paper's decoupled pole-placement loops through eqs. 15, 10 "
          "and 13 (paper, paper-monotone)", LAYOUT)
