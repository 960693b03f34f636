"""The simulated model: a preset plus aerodynamic switches, kinematics choice and numerics.

:class:`Model` is what every simulation, identification and controller takes.  It packs itself
into flat float arrays (:attr:`Model.packed`, :attr:`Model.span`) for the compiled kernels; the
index constants below name the slots, so kernels read ``P[I_MASS]``, not ``P[0]``.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field
from functools import cached_property

import numpy as np

from mfi.errors import MfiInputError
from mfi.kinematics import Family, FourierKinematics, family
from mfi.morphology import Preset, load_preset

__all__ = ["AeroTerms", "Numerics", "Model", "default_model", "N_PACKED"]

from mfi.slots import (  # noqa: E402,F401  (the slots of Model.packed, re-exported)
    I_AM,
    I_CMAX,
    I_DH,
    I_FOURIER,
    I_G,
    I_IXX,
    I_IYY,
    I_IZZ,
    I_KIN,
    I_MASS,
    I_PHI,
    I_R,
    I_RHO,
    I_ROT,
    I_TRANS,
    I_UPS0,
    I_WIND,
    I_WIND_X,
    I_WIND_Y,
    I_WIND_Z,
    I_X0,
    I_XH,
    I_ZH,
    N_PACKED,
)


@dataclass(frozen=True)
class AeroTerms:
    """Which blade-element force terms are on (docs/spec.md section 3)."""

    translational: bool = True
    rotational: bool = True
    added_mass: bool = True


@dataclass(frozen=True)
class Numerics:
    """Discretisation of one wingbeat.

    Attributes
    ----------
    steps_per_wingbeat : int
        Fixed RK4 steps per wingbeat.  The default keeps the error below 1e-3 of the state change
        per wingbeat (``tests/test_convergence.py`` measures it).
    span_stations : int
        Gauss-Legendre nodes per wing in the angle ``theta`` of ``r = R (1 - cos theta) / 2``,
        which removes the square-root ends of the elliptic chord.
    """

    steps_per_wingbeat: int = 64
    span_stations: int = 8

    def __post_init__(self) -> None:
        if self.steps_per_wingbeat < 4 or self.span_stations < 1:
            raise MfiInputError("steps_per_wingbeat must be >= 4 and span_stations >= 1")


@dataclass(frozen=True)
class Model:
    """Everything that defines the physics of a flight.

    Attributes
    ----------
    preset : Preset
        Morphology and environment.
    terms : AeroTerms
        Force terms switched on.
    kinematics : str
        Kinematics family, a name in :data:`mfi.kinematics.FAMILIES` (``"paper"``,
        ``"antisymmetric"``, ``"stroke"``, ``"fourier"``, ``"paper-liftmax"``).
    numerics : Numerics
        Time steps and span stations.
    wind_w : tuple of 3 float
        Constant wind velocity in W [m/s]; still air by default.
    fourier : FourierKinematics or None
        Coefficients of a family shaped by them (``fourier``).  Such a model given none takes
        its family's :attr:`~mfi.kinematics.Family.coefficients` of the preset (for ``fourier``
        the preset's ``[kinematics.fourier]``, else the symmetric eq. 8 wingbeat of the preset,
        :meth:`FourierKinematics.eq8`); other families ignore them.
    lift_maximum_rad : float or None
        ``Upsilon*`` [rad], the identified lift maximum over the rotation amplitude, which a
        family with ``lift_max_nominal`` (``paper-liftmax``) flies as its nominal amplitude;
        other families ignore it.  Set by :func:`mfi.cache.resolve_lift_maximum` (what
        :func:`mfi.controllers.build_controller` and the CLI apply), so that the model is
        a value and never runs the search itself; until then such a model cannot be packed.
        Not part of :meth:`key` (it is a function of what is).  ``dataclasses.replace`` keeps
        it: resolve again after changing the preset, the force terms or the numerics.
    """

    preset: Preset
    terms: AeroTerms = field(default_factory=AeroTerms)
    kinematics: str = "paper"
    numerics: Numerics = field(default_factory=Numerics)
    wind_w: tuple[float, float, float] = (0.0, 0.0, 0.0)
    fourier: FourierKinematics | None = None
    lift_maximum_rad: float | None = None

    def __post_init__(self) -> None:
        fam = family(self.kinematics)
        if self.lift_maximum_rad is not None and not (
                math.isfinite(self.lift_maximum_rad) and 0.0 < self.lift_maximum_rad < math.pi):
            raise MfiInputError(f"Model.lift_maximum_rad must be a rotation amplitude in (0, pi) "
                                f"rad, got {self.lift_maximum_rad!r}")
        if self.fourier is not None and not isinstance(self.fourier, FourierKinematics):
            raise MfiInputError("Model.fourier must be a FourierKinematics")
        if fam.coefficients is not None and self.fourier is None:
            object.__setattr__(self, "fourier", fam.coefficients(self.preset))

    @cached_property
    def packed(self) -> np.ndarray:
        """Flat parameter vector for the kernels, shape (N_PACKED,)."""
        p, w, e = self.preset, self.preset.wing, self.preset.environment
        out = np.zeros(N_PACKED)
        out[I_MASS] = p.body.mass
        out[I_IXX:I_IZZ + 1] = p.body.inertia
        out[I_R], out[I_CMAX], out[I_X0] = w.length, w.max_chord, w.rotation_axis_chord_fraction
        out[I_XH:I_ZH + 1] = w.hinge
        out[I_PHI], out[I_RHO], out[I_G] = w.stroke_amplitude, e.rho_air, e.g
        out[I_UPS0] = self.nominal_rotation_amplitude
        out[I_TRANS] = float(self.terms.translational)
        out[I_ROT] = float(self.terms.rotational)
        out[I_AM] = float(self.terms.added_mass)
        out[I_KIN] = family(self.kinematics).code
        out[I_WIND:I_WIND + 3] = self.wind_w
        if self.fourier is not None:
            out[I_FOURIER:] = self.fourier.packed()
        out.flags.writeable = False
        return out

    @cached_property
    def nominal_rotation_amplitude(self) -> float:
        """Rotation amplitude ``Upsilon_0`` at zero input [rad] (packed slot ``I_UPS0``).

        The preset's ``wing.rotation_amplitude``; for a family with ``lift_max_nominal``
        (``paper-liftmax``) the identified lift maximum :attr:`lift_maximum_rad`.

        Raises
        ------
        MfiInputError
            For such a family when :attr:`lift_maximum_rad` is not set.
        """
        if self.family.lift_max_nominal:
            if self.lift_maximum_rad is None:
                raise MfiInputError(
                    f"the {self.kinematics} kinematics fly the identified lift maximum, which "
                    "this model does not carry yet: build it with "
                    "mfi.cache.resolve_lift_maximum(model) before flying or packing it")
            return self.lift_maximum_rad
        return self.preset.wing.rotation_amplitude

    @cached_property
    def span(self) -> np.ndarray:
        """Span quadrature, shape (3, M): radius r [m], chord c(r) [m], weight dr [m]."""
        return span_quadrature(self.preset.wing.length, self.preset.wing.max_chord,
                               self.numerics.span_stations)

    @property
    def mass(self) -> float:
        return self.preset.body.mass

    @property
    def g(self) -> float:
        return self.preset.environment.g

    @property
    def family(self) -> Family:
        """The kinematics family (its parameter names and limits)."""
        return family(self.kinematics)

    @property
    def roll_parameterization(self) -> str:
        """Former name of :attr:`kinematics`."""
        return self.kinematics

    def perturbed_packed(self, mass_scale, inertia_scale) -> np.ndarray:
        """Packed parameters with mass and principal inertia scaled, one row per flight.

        Parameters
        ----------
        mass_scale : array, shape (B,)
            Factor on the mass of each flight [1].
        inertia_scale : array, shape (B, 3)
            Factors on ``(Ixx, Iyy, Izz)`` of each flight [1].

        Returns
        -------
        array, shape (B, N_PACKED)
        """
        mass_scale = np.asarray(mass_scale, dtype=float)
        P = np.tile(self.packed, (len(mass_scale), 1))
        P[:, I_MASS] *= mass_scale
        P[:, I_IXX:I_IZZ + 1] *= np.asarray(inertia_scale, dtype=float)
        return P

    def key(self) -> str:
        """Stable hash of everything the physics depends on (for on-disk caches)."""
        pre = asdict(self.preset) | {"sources": None, "path": None}
        if pre["fourier"] is None:  # keys of presets without coefficients unchanged
            del pre["fourier"]
        d = {"preset": pre,
             "terms": asdict(self.terms), "kinematics": self.kinematics,
             "numerics": asdict(self.numerics), "wind": list(self.wind_w)}
        if self.fourier is not None:  # absent for models without coefficients: keys unchanged
            d["fourier"] = self.fourier.as_dict()
        blob = json.dumps(d, sort_keys=True, default=str)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def span_quadrature(R: float, c_max: float, n: int) -> np.ndarray:
    """Gauss-Legendre quadrature of ``int_0^R g(r) dr`` on the elliptic wing.

    With ``r = R (1 - cos theta)/2`` the chord ``c = c_max sin theta`` and ``dr = R/2 sin theta
    dtheta`` are smooth in ``theta``, so the rule converges spectrally for smooth integrands.

    Returns
    -------
    array, shape (3, n)
        Rows: radius [m], chord [m], weight [m].
    """
    x, wq = np.polynomial.legendre.leggauss(n)
    theta = 0.5 * math.pi * (x + 1.0)
    out = np.empty((3, n))
    out[0] = 0.5 * R * (1.0 - np.cos(theta))
    out[1] = c_max * np.sin(theta)
    out[2] = 0.5 * R * np.sin(theta) * wq * 0.5 * math.pi
    return out


def default_model(preset: str | Preset = "mfi", **kw) -> Model:
    """The model of docs/spec.md for a preset name, path or object, all terms on."""
    p = preset if isinstance(preset, Preset) else load_preset(preset)
    return Model(preset=p, **kw)
