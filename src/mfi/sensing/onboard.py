"""Light and vision sensors the vehicle can carry: ocelli, ventral optic flow, time-of-flight
range.  Each computes its ideal reading ``h(x)`` here and goes through the error chain of
:mod:`mfi.sensing.channel` (rate, latency, bandwidth, noise, bias, random walk, scale error).

Frames: W is z up, B has z along the stroke-plane normal (up at hover), ``R = R_WB`` of the
state's quaternion.  ``e_z`` is the world's up; the body's up in W is ``R e_z``, and ``R_33 =
(R e_z) . e_z = cos(tilt)``, ``tilt`` the angle between the body's and the world's up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mfi.errors import MfiInputError
from mfi.rotations import rotation_matrix
from mfi.sensing.channel import ChainSensor, check_scalar
from mfi.sensing.quantities import EXPECTED
from mfi.slots import OMEGA, POS0, QUAT, VEL

__all__ = ["Ocelli", "OpticFlow", "TimeOfFlight", "ground_range"]


def ground_range(x: np.ndarray, ground_z_m: float, max_tilt_rad: float,
                 max_range_m: float) -> float:
    """Distance [m] along the body's ``-z`` axis from the body to the plane ``z = ground_z_m``;
    NaN when the ground is not in view: body at or below it, ``tilt >= max_tilt_rad`` (the ray
    then misses the sensor's view or runs parallel to the ground) or farther than
    ``max_range_m``.  ``d = (z - ground_z_m) / R_33``."""
    q = np.asarray(x, dtype=float)[QUAT]
    q = q / np.linalg.norm(q)
    r33 = 1.0 - 2.0 * (q[1] ** 2 + q[2] ** 2)
    h = float(x[POS0 + 2]) - ground_z_m
    if h <= 0.0 or r33 <= math.cos(max_tilt_rad):
        return math.nan
    d = h / r33
    return d if d <= max_range_m else math.nan


@dataclass(frozen=True)
class Ocelli(ChainSensor):
    """Ocelli: the tilt of the body relative to a light source from light-intensity
    differences, roll and pitch (2,).

    The light direction ``l_w`` (unit, W; default straight up, assumed: sky or a ceiling lamp
    overhead) seen in B is
    ``l_b = R^T l_w``.  Opposed photoreceptors on the body's x and y axes see intensities
    that differ in proportion to the light's component along their axis, so the normalised
    differences are::

        h = (l_b,y, -l_b,x) = (sin(roll) cos(pitch), sin(pitch))     for l_w = e_z (ZYX angles)

    i.e. (roll, pitch) for small tilts, with the sine's saturation at large tilt: the reading
    peaks at 90 deg and folds back beyond (the sensor cannot tell 60 deg from 120 deg).  The
    response is unitless (rad-equivalent at small angles); ``gain`` scales it (default 1).
    Yaw about the light direction is not sensed.
    """

    light_w: tuple = (0.0, 0.0, 1.0)
    gain: float = 1.0
    name: str = "ocelli"
    size = 2
    measures = frozenset({"tilt"})

    def __post_init__(self) -> None:
        super().__post_init__()
        l_w = np.asarray(self.light_w, dtype=float)
        if l_w.shape != (3,) or not np.all(np.isfinite(l_w)) or np.linalg.norm(l_w) == 0:
            raise MfiInputError(f"Ocelli.light_w must be 3 finite numbers, not all zero, got "
                                f"{self.light_w!r}")
        object.__setattr__(self, "light_w", tuple(float(v) for v in l_w / np.linalg.norm(l_w)))
        object.__setattr__(self, "gain", check_scalar(self.gain, "Ocelli.gain", strict=True))

    @property
    def layout(self) -> str:
        """``"tilt"`` with the light straight up (the reading is then the world's up in B,
        :data:`mfi.sensing.quantities.LAYOUTS`), else ``"expected"``."""
        return "tilt" if np.allclose(self.light_w, (0, 0, 1)) else EXPECTED

    def expected(self, x, a_b):
        R = rotation_matrix(np.asarray(x, dtype=float)[QUAT])
        l_b = R.T @ np.asarray(self.light_w)
        return self.gain * np.array([l_b[1], -l_b[0]])


@dataclass(frozen=True)
class _GroundSensor(ChainSensor):
    """Shared geometry of the ground-looking sensors: a flat ground ``z = ground_z_m``
    (default 0.3 m below the origin, the hover target: assumed, a laboratory flight over a
    floor), seen along the body's ``-z`` axis while ``tilt < max_tilt_deg`` (default 60 deg,
    assumed: the ground leaves a narrow field of view) and within ``max_range_m`` (default
    2 m, assumed); outside those the reading is NaN (no return)."""

    ground_z_m: float = -0.3
    max_tilt_deg: float = 60.0
    max_range_m: float = 2.0

    def __post_init__(self) -> None:
        super().__post_init__()
        cls = type(self).__name__
        g = float(self.ground_z_m)
        if not math.isfinite(g):
            raise MfiInputError(f"{cls}.ground_z_m must be finite, got {self.ground_z_m!r}")
        object.__setattr__(self, "ground_z_m", g)
        t = check_scalar(self.max_tilt_deg, f"{cls}.max_tilt_deg", strict=True)
        if t >= 90.0:
            raise MfiInputError(f"{cls}.max_tilt_deg must be below 90, got {t:g}")
        object.__setattr__(self, "max_tilt_deg", t)
        object.__setattr__(self, "max_range_m", check_scalar(
            self.max_range_m, f"{cls}.max_range_m", strict=True, allow_inf=True))

    def _range(self, x) -> float:
        return ground_range(x, self.ground_z_m, math.radians(self.max_tilt_deg),
                            self.max_range_m)


@dataclass(frozen=True)
class OpticFlow(_GroundSensor):
    """Ventral optic flow (2,) [rad/s]: the image motion at the centre of a sensor looking
    along the body's ``-z`` at the flat ground, in the body's x and y directions.

    A ground point at distance ``d`` (:func:`ground_range`) along the view axis ``u = -e_z``
    (B) moves in the sensor's view with angular velocity ``-(u x v_b) / d - omega_b``; its x
    and y components give::

        h = (v_b,x / d - omega_b,y,  v_b,y / d + omega_b,x)

    (ground speed over distance, minus the rotation the body itself makes; for a level hover
    at height ``H``, ``d = H``).  NaN when the ground is not in view.
    """

    name: str = "flow"
    size = 2
    measures = frozenset({"velocity"})
    layout = "ventral_flow"

    def expected(self, x, a_b):
        x = np.asarray(x, dtype=float)
        d = self._range(x)
        if math.isnan(d):
            return np.full(2, math.nan)
        v_b = rotation_matrix(x[QUAT]).T @ x[VEL]
        w = x[OMEGA]
        return np.array([v_b[0] / d - w[1], v_b[1] / d + w[0]])


@dataclass(frozen=True)
class TimeOfFlight(_GroundSensor):
    """Time-of-flight range (1,) [m] along the body's ``-z`` to the flat ground:
    ``h = d = (z - ground_z_m) / R_33`` (:func:`ground_range`); NaN (no return) when the ground
    is out of view or beyond ``max_range_m``."""

    name: str = "tof"
    size = 1
    measures = frozenset({"altitude"})
    layout = "ground_range"

    def expected(self, x, a_b):
        return np.array([self._range(x)])
