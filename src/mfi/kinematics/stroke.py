"""The ``stroke`` family: steering with the stroke itself, as insect-scale robots do.

Parameters ``(phi0, dPhi, kappa, f)``::

    phi_i(t)      = phi0 + (Phi + s_i' dPhi) cos(omega t),    s_r' = +1, s_l' = -1
    vartheta_i(t) = Upsilon_0 [sin(omega t) - 0.2 kappa_i sin^2(omega t)],  kappa_r = kappa,
                                                                            kappa_l = -kappa

``phi0`` [rad], the mean stroke angle, moves the centre of pressure fore and aft of the centre of
mass (pitch); ``dPhi`` [rad], the differential stroke amplitude, gives one wing more lift than
the other (roll); ``kappa`` [1], antisymmetric flip timing as in eq. 8, steers yaw; ``f`` [Hz]
steers lift.  ``Phi`` and ``Upsilon_0`` come from the preset.  With all three steering
parameters zero the wingbeat is the symmetric eq. 8 wingbeat (``paper`` at ``alpha = gamma =
0``).

Limits (assumed, actuator-like): ``|phi0| <= 15 deg`` and ``|dPhi| <= 15 deg``, so that with the
reference stroke amplitude of 60 deg the stroke stays within +-90 deg of the lateral axis
(60 + 15 + 15); ``|kappa| <= 1`` as the paper's alphas.  A change of ``phi0`` or ``dPhi``
between wingbeats moves the wing at stroke reversal at once; the quasi-steady forces have no
memory, so that jump has no other effect (a real actuator would blend it over a few percent of
a wingbeat).
"""

from __future__ import annotations

import math

from mfi.jit import njit
from mfi.kinematics.family import Family
from mfi.kinematics.paper import angles
from mfi.slots import I_PHI, I_UPS0

__all__ = ["STROKE", "stroke_wing"]

_DEG15 = math.radians(15.0)


@njit(cache=True)
def stroke_wing(t, u, P, wing):
    """Angles (6 floats, as :func:`mfi.kinematics.paper.angles`) of wing 0 (right) or 1."""
    side = 1.0 if wing == 0 else -1.0
    phi, dphi, ddphi, th, dth, ddth = angles(t, u[3], P[I_PHI] + side * u[1], side * u[2],
                                             P[I_UPS0])
    return u[0] + phi, dphi, ddphi, th, dth, ddth


STROKE = Family("stroke", ("phi0", "dPhi", "kappa", "f"), ("rad", "rad", "1", "Hz"),
                (-_DEG15, -_DEG15, -1.0), (_DEG15, _DEG15, 1.0),
                "mean stroke offset phi0 (pitch), differential stroke amplitude dPhi (roll), "
                "antisymmetric flip timing kappa (yaw), frequency f (lift)", wing=stroke_wing,
                # with real pitch authority a faster horizontal approach no longer drives pitch
                # into a saturated limit cycle: 0.35 m/s recovers the paper's scenario in 36
                # wingbeats, not 41
                lqr_weights=(("velocity_clip_mps", 0.35),))
