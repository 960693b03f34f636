"""Wing kinematics: families of stroke and rotation angles, and the compiled dispatch.

A family (:class:`~mfi.kinematics.family.Family`) names four parameters held over one wingbeat,
the last the frequency.  The families (``--kinematics NAME``):

``paper``
    paper eq. 8 as printed (:mod:`mfi.kinematics.paper`);
``antisymmetric``
    eq. 8 with an antisymmetric roll input;
``paper-liftmax``
    eq. 8 as printed about the model's lift maximum (the nominal rotation amplitude identified,
    not the preset's; the ``paper`` wing with another packed ``Upsilon_0``);
``stroke``
    mean stroke offset, differential amplitude, flip timing (:mod:`mfi.kinematics.stroke`);
``fourier``
    Fourier series of stroke, deviation and rotation, steered as ``stroke``
    (:mod:`mfi.kinematics.fourier`; the aerodynamics take a general path with deviation).
``robot``
    steering by the stroke alone, as insect-scale robots: mean stroke offset, differential
    amplitude and an antisymmetric second-harmonic stroke shape, rotation symmetric
    (:mod:`mfi.kinematics.robot`).

Each family is one module of this package: its :class:`Family` (parameter names, units, limits,
summary, and its compiled angles as ``wing``), and one line below that registers it in
:data:`FAMILIES`, whose position is the family's code in the kernels (the packed slot
``I_KIN``).  To add a family ``flap``: write ``mfi/kinematics/flap.py`` with an ``njit``
function ``flap_wing(t, u, P, wing) -> (phi, dphi, ddphi, vartheta, dvartheta, ddvartheta)`` and
``FLAP = Family("flap", params, units, lo, hi, "one-line summary", wing=flap_wing)``, then here
import it with the other families and add its registry line at the end (earlier codes must not
move)::

    from mfi.kinematics.flap import FLAP    # with the imports above
    register(FLAP)                          # the last line of the registry below

Nothing else in the code changes (the ``--kinematics`` help and the table in
``docs/kinematics.md`` are text, kept equal to the registry by
``tests/test_kinematics_registry.py``, which prints what to write): :func:`wing_kinematics`
(what the compiled aerodynamics call) and :func:`wing_kinematics_deviation` are built from the
registry (:func:`mfi.dispatch.compiled_dispatch`, a chain numba inlines), and what other
modules need to know of a family (a deviation, coefficients, a roll map, LQR weights, ...) are
attributes of its :class:`Family`.
:func:`wing_angles` is the array version for users and plots.
"""

from __future__ import annotations

import numpy as np

from mfi.dispatch import compiled_dispatch
from mfi.errors import MfiInputError
from mfi.jit import njit
from mfi.kinematics.family import FAMILIES, Family, register
from mfi.kinematics.fourier import FOURIER, FourierKinematics
from mfi.kinematics.paper import ANTISYMMETRIC, PAPER, PAPER_LIFTMAX, angles, paper_wing
from mfi.kinematics.robot import ROBOT
from mfi.kinematics.stroke import STROKE
from mfi.slots import I_KIN

__all__ = ["FAMILIES", "Family", "FourierKinematics", "family", "family_id",
           "family_code", "family_of_params", "has_deviation", "one_family",
           "rotation_amplitudes", "wing_angles", "wing_kinematics", "wing_kinematics_deviation",
           "angles"]

# the registry, in code order: a new family is one more line at the end
register(PAPER)
register(ANTISYMMETRIC)
register(STROKE)
register(FOURIER)
register(PAPER_LIFTMAX)
register(ROBOT)


def family(name: str) -> Family:
    """The family called ``name``, with a one-line error for unknown names."""
    return FAMILIES[name]


def family_id(name: str) -> int:
    """Kernel code of the family called ``name``."""
    return FAMILIES.code(name)


def family_of_params(names) -> Family | None:
    """The first family, in code order, whose three steering parameters are all in ``names``
    (e.g. the columns of a file); ``None`` if none is.  Families with the same parameter names
    (``paper``, ``antisymmetric``, ``paper-liftmax``) are told apart only by a record of the name.
    """
    have = set(names)
    return next((f for f in FAMILIES.values() if set(f.params[:3]) <= have), None)


def _in_plane(wing6):
    """The nine angles of a family whose wings stay in the stroke plane: deviation 0 (compiled
    with the kernel that calls it, like the links of :func:`mfi.dispatch.compiled_dispatch`)."""
    @njit(inline="always")
    def wing9(t, u, P, wing):
        a = wing6(t, u, P, wing)
        return a[0], a[1], a[2], 0.0, 0.0, 0.0, a[3], a[4], a[5]

    return wing9


_wing6 = compiled_dispatch([e.value.wing for e in FAMILIES.entries()], paper_wing, name="wing6",
                           arity=4)
#: the codes of the families whose wings leave the stroke plane (-1, no code, if none does)
_DEVIATING = tuple(e.code for e in FAMILIES.entries() if e.value.has_deviation) or (-1,)


@njit(cache=True)
def wing_kinematics(t, u, P, wing):
    """Angles ``phi, dphi, ddphi, th, dth, ddth`` of wing 0 (right) or 1 (left) at time ``t``.

    ``u`` (4,) are the family's parameters, ``P`` the packed model (family code ``P[I_KIN]``);
    an unknown code flies the ``paper`` wing.  A family with a deviation leaves it out here
    (:func:`wing_kinematics_deviation` has all nine angles).
    """
    return _wing6(int(P[I_KIN]), t, u, P, wing)


# only the families with a deviation have a link, so the general path of the aerodynamics
# compares the code with theirs alone; the others take their in-plane angles, deviation 0
_deviating = [e for e in FAMILIES.entries() if e.value.has_deviation]
_wing9 = compiled_dispatch([e.value.wing_with_deviation for e in _deviating],
                           _in_plane(wing_kinematics), name="wing9", arity=4,
                           codes=[e.code for e in _deviating])


# inlined into the aerodynamics, which ask at every force evaluation (a call costs about 2 %
# of a fourier flight)
@njit(cache=True, inline="always")
def wing_kinematics_deviation(t, u, P, wing):
    """``phi, dphi, ddphi, theta, dtheta, ddtheta, vartheta, dvartheta, ddvartheta`` of wing 0
    (right) or 1 (left) at time ``t``: :func:`wing_kinematics` with the stroke-plane deviation
    ``theta`` (0 for a family without one)."""
    return _wing9(int(P[I_KIN]), t, u, P, wing)


@njit(cache=True, inline="always")
def family_code(P):
    """The family code of the packed model ``P`` (its position in :data:`FAMILIES`), for a
    dispatch on it outside this package (the aerodynamics' general path)."""
    return int(P[I_KIN])


def one_family(P) -> bool:
    """Whether every packed model of ``P`` (B, N_PACKED) flies the same family (a batch
    kernel that dispatches once per call needs it)."""
    codes = P[:, I_KIN]
    return bool(np.all(codes == codes[0]))


@njit(cache=True, inline="always")
def has_deviation(P):
    """Whether the family of the packed model ``P`` moves its wings out of the stroke plane."""
    code = int(P[I_KIN])
    for c in _DEVIATING:
        if code == c:
            return True
    return False


def rotation_amplitudes(gamma: float, roll_parameterization: str = "paper",
                        base: float = 0.25 * np.pi) -> tuple[float, float]:
    """``(Upsilon_r, Upsilon_l)`` [rad] of a family that rolls by the rotation amplitudes
    (``paper``, ``antisymmetric``, ``paper-liftmax``) for a roll parameter ``gamma``."""
    fam = family(roll_parameterization)
    if fam.roll_map is None:
        have = ", ".join(f.name for f in FAMILIES.values() if f.roll_map is not None)
        raise MfiInputError(f"rotation_amplitudes is defined for the families that roll by the "
                            f"rotation amplitudes ({have}), not {fam.name}")
    return fam.roll_map(float(gamma), float(base))


def wing_angles(t: np.ndarray, params: np.ndarray, packed: np.ndarray) -> np.ndarray:
    """Angles of both wings over one wingbeat.

    Parameters
    ----------
    t : array, shape (T,)
        Times from the start of the wingbeat [s].
    params : array, shape (4,)
        The family's parameters; the last is ``f`` [Hz].
    packed : array
        :attr:`mfi.model.Model.packed` (stroke amplitude, rotation amplitude, family code).

    Returns
    -------
    array, shape (T, 2, 6)
        For the right (index 0) and left (index 1) wing: ``phi, dphi, ddphi, vartheta,
        dvartheta, ddvartheta`` in rad, rad/s, rad/s^2 (for ``fourier`` without the deviation:
        :func:`wing_kinematics_deviation` has all nine).
    """
    u = np.asarray(params, dtype=float)
    P = np.asarray(packed, dtype=float)
    out = np.empty((len(t), 2, 6))
    for i, ti in enumerate(np.asarray(t, dtype=float)):
        out[i, 0] = wing_kinematics(ti, u, P, 0)
        out[i, 1] = wing_kinematics(ti, u, P, 1)
    return out
