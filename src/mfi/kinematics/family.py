"""A kinematics family: the named parameters that shape one wingbeat, and their limits.

Every family has four parameters held over a wingbeat; the last is the wingbeat frequency ``f``
[Hz], limited to ``f0 (1 +- rho)`` about the hover frequency (``docs/spec.md`` section 4).  The
other three steer the mean torques; their limits are fixed by the family.

A family is one module of this package that declares its :class:`Family`, the compiled
function of its angles included, and one line in ``mfi/kinematics/__init__.py`` that registers
it in :data:`FAMILIES` with :func:`register`, beside the import of the module (that module's
docstring shows both).  Everything the rest of the package needs to know about a family is an
attribute here, so no module compares family names or codes: the code inside the kernels is
the family's position in the registry.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from mfi.registry import Registry

__all__ = ["FAMILIES", "Family", "register"]

#: Every kinematics family, by name (``--kinematics NAME``), in code order; filled by
#: ``mfi/kinematics/__init__.py``, one line per family.
FAMILIES: Registry[Family] = Registry("kinematics family", option="--kinematics")


@dataclass(frozen=True)
class Family:
    """A family of wing kinematics.

    Attributes
    ----------
    name : str
        Registry name (``--kinematics NAME``).
    params : tuple of 4 str
        Parameter names; the last is always ``"f"``.
    units : tuple of 4 str
    lo, hi : tuple of 3 float
        Limits of the first three parameters.
    description : str
        One line (the ``--help`` and the docs tables).
    wing : numba dispatcher
        The compiled angles ``wing(t, u, P, wing) -> (phi, dphi, ddphi, vartheta, dvartheta,
        ddvartheta)`` of wing 0 (right) or 1 (left) at ``t`` [s] from the start of the wingbeat,
        for parameters ``u`` (4,) and the packed model ``P``, in rad, rad/s, rad/s^2; a family
        with a deviation leaves it out here.
    wing_with_deviation : numba dispatcher or None
        For a family whose wings leave the stroke plane: the nine angles ``(phi, dphi, ddphi,
        theta, dtheta, ddtheta, vartheta, dvartheta, ddvartheta)`` with the deviation
        ``theta``, same arguments; the aerodynamics then take their general path
        (:func:`mfi.aero.kernels.wing_wrench`).  ``None``: the wings stay in the stroke plane.
    roll_map : numba dispatcher or None
        For a family that rolls by the rotation amplitudes (eq. 8): ``roll_map(gamma,
        Upsilon_0) -> (Upsilon_r, Upsilon_l)`` [rad] (:func:`mfi.kinematics.rotation_amplitudes`).
    coefficients : callable or None
        For a family shaped by coefficients (``fourier``): ``coefficients(preset)`` gives the
        :class:`~mfi.kinematics.fourier.FourierKinematics` a model of the family flies when it is
        given none (attribute ``fourier`` of :class:`mfi.model.Model`, packed after
        ``I_FOURIER``).
    lqr_weights : tuple of (str, float)
        Fields of :class:`mfi.control.lqr.LQRWeights` that the LQR takes otherwise on this
        family (:func:`mfi.controllers.lqr_weights`); empty: the defaults.
    pitch_priority : bool
        The first two parameters are the right and left wing's share of one pitch and one yaw
        command (``paper`` families): saturation keeps pitch first.  Otherwise each parameter is
        clipped to its own limits.
    lift_max_nominal : bool
        The rotation amplitude at zero input, ``Upsilon_0`` (packed slot ``I_UPS0``), is the
        model's lift maximum found by the identification (:func:`mfi.cache.lift_maximum`), not
        the preset's ``wing.rotation_amplitude`` (``paper-liftmax``).
    """

    name: str
    params: tuple[str, str, str, str]
    units: tuple[str, str, str, str]
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    description: str
    wing: Any
    wing_with_deviation: Any = None
    roll_map: Any = None
    coefficients: Callable[[Any], Any] | None = None
    lqr_weights: tuple[tuple[str, float], ...] = ()
    pitch_priority: bool = False
    lift_max_nominal: bool = False

    @property
    def code(self) -> int:
        """Code inside the compiled kernels (the packed slot ``I_KIN``): the family's position
        in :data:`FAMILIES`."""
        return FAMILIES.code(self.name)

    @property
    def has_deviation(self) -> bool:
        """Whether the wings leave the stroke plane (:attr:`wing_with_deviation`)."""
        return self.wing_with_deviation is not None

    def limits(self, f0_hz: float, rho: float) -> tuple[np.ndarray, np.ndarray]:
        """Parameter limits ``(lo, hi)``, shape (4,) each, with ``f`` in ``f0 (1 +- rho)``."""
        return (np.r_[self.lo, f0_hz * (1.0 - rho)], np.r_[self.hi, f0_hz * (1.0 + rho)])

    def neutral(self, f_hz: float) -> np.ndarray:
        """The mirror-symmetric member at frequency ``f_hz``: all steering parameters zero."""
        return np.array([0.0, 0.0, 0.0, float(f_hz)])

    @property
    def half_range(self) -> np.ndarray:
        """Half the range of each steering parameter, shape (3,)."""
        return 0.5 * (np.asarray(self.hi) - np.asarray(self.lo))


def register(fam: Family) -> Family:
    """Add ``fam`` to :data:`FAMILIES` under its name, with its description as the summary; it
    gets the next code.  Returns ``fam``."""
    return FAMILIES.add(fam.name, fam, fam.description)
