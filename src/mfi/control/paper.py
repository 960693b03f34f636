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

import math
from dataclasses import dataclass

import numpy as np

from mfi.body import euler_from_quat
from mfi.control.linear import DEFAULT_POLES_S, PlaceResult, discretize_zoh, paper_models, place
from mfi.identify import IdentifiedModel, InverseMap

__all__ = ["PaperDesign", "design_paper", "PaperController", "euler_rates"]


def euler_rates(rpy: np.ndarray, omega_b: np.ndarray) -> np.ndarray:
    """ZYX Euler angle rates ``(roll', pitch', yaw')`` from body rates [rad/s]."""
    r, p, _ = rpy
    wx, wy, wz = omega_b
    sr, cr, tp, cp = math.sin(r), math.cos(r), math.tan(p), math.cos(p)
    return np.array([wx + sr * tp * wy + cr * tp * wz, cr * wy - sr * wz,
                     (sr * wy + cr * wz) / cp])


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


@dataclass(frozen=True)
class PaperController:
    """The paper's controller; ``init``/``update`` as :func:`mfi.sim.simulate` expects."""

    design: PaperDesign
    inverse: InverseMap
    roll_c: float
    roll_inverse: str = "cubic"
    name: str = "paper"
    roll_parameterization: str = "paper"

    @classmethod
    def build(cls, ident: IdentifiedModel, g: float, inertia: np.ndarray, rho: float = 0.1,
              roll_inverse: str = "cubic", poles_s: dict | None = None) -> PaperController:
        design = design_paper(g, inertia, ident.f0_hz, rho, poles_s)
        name = "paper" if roll_inverse == "cubic" else "paper-monotone"
        return cls(design=design, inverse=ident.inverse(rho), roll_c=ident.torque_map.c,
                   roll_inverse=roll_inverse, name=name,
                   roll_parameterization=ident.roll_parameterization)

    @property
    def lo(self) -> np.ndarray:
        return np.r_[-1.0, -1.0, -1.0, self.inverse.frequency(-1.0)]

    @property
    def hi(self) -> np.ndarray:
        return np.r_[1.0, 1.0, 1.0, self.inverse.frequency(1.0)]

    def init(self) -> None:
        return None

    def torques(self, x: np.ndarray) -> np.ndarray:
        """Eq. 15: ``(u_eta, u_theta, u_psi)`` [N m] and ``u_z`` for state ``x`` (13,)."""
        rpy = euler_from_quat(x[6:10])
        rates = euler_rates(rpy, x[10:13])
        K = {k: v.K[0] for k, v in self.design.gains.items()}
        u_theta = -K["S1"] @ np.r_[x[0], rpy[1], x[3], rates[1]]
        u_eta = -K["S2"] @ np.r_[x[1], rpy[0], x[4], rates[0]]
        u_psi = -K["S3"] @ np.r_[rpy[2], rates[2]]
        u_z = -K["S4"] @ np.r_[x[2], x[5]]
        return np.array([u_eta, u_theta, u_psi, u_z])

    def update(self, x: np.ndarray, c: None) -> tuple[np.ndarray, None]:
        u_eta, u_theta, u_psi, u_z = self.torques(x)
        ar, al = self.inverse.alphas(u_theta, u_psi)
        if self.roll_inverse == "cubic":
            gamma = float(np.clip(np.cbrt(u_eta / self.roll_c), -1.0, 1.0))
        else:
            gamma = self.inverse.gamma(u_eta)
        return np.array([ar, al, gamma, self.inverse.frequency(u_z)]), None
