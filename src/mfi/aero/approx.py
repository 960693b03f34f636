"""Branch-free polynomial approximations for the lane-vectorised blade-element loop.

This numba/llvmlite build has no SVML, so ``math.atan2``, ``math.sin`` and ``math.cos`` stay
scalar library calls and stop a loop over flights from vectorising.  These functions use only
``+ - * /``, ``abs``, ``min``/``max``, ``floor`` and selects, so that LLVM vectorises the loop
they are inlined into (:mod:`mfi.sim.lanes`).  Each is accurate to a few units in the last place
on its stated range; ``tests/test_lanes.py`` measures the maximum errors on dense grids against
extended-precision references.

* :func:`atan2_pos` -- ``atan2(y, x)`` for ``y, x >= 0`` (the angle of attack ``alpha' =
  atan2(|u_n|, |u_c|)`` in ``[0, pi/2]``): the reduction ``atan(t) = pi/4 + atan((t - 1)/(t +
  1))`` for ``t > tan(pi/8)`` and fdlibm's ``s_atan.c`` polynomial for ``|t| < 7/16``
  (coefficients and the ``pi/4``, ``pi/2`` high/low splits of fdlibm 5.3, Sun Microsystems 1993,
  "freely granted" licence).
* :func:`lift_coefficient`, :func:`drag_coefficient` -- ``c_L(a) = 0.225 + 1.58 sin(2.13 a -
  7.2 deg)`` and ``c_D(a) = 1.92 - 1.55 cos(2.04 a - 9.82 deg)`` (docs/spec.md section 3) for
  ``a`` in ``[0, pi/2]`` directly, as polynomials of degree 16 and 17 in ``d = a - pi/4``
  (``pi/4`` the double nearest it): Chebyshev interpolants on ``[0, pi/2]`` computed in
  50-digit arithmetic (mpmath), converted to monomials in ``d`` and rounded to doubles; the
  first omitted Chebyshev coefficient is below 2e-17; evaluated as ``E(d^2) + d O(d^2)``, the
  even and odd parts by Horner's scheme (two chains of 8 multiply-adds instead of one of 16).
* :func:`sin_cos` -- ``(sin x, cos x)`` for ``|x| <= SIN_COS_MAX_RAD``: Cody-Waite reduction by
  ``pi/2`` in two parts and fdlibm's ``k_sin.c`` / ``k_cos.c`` kernels (musl's form of the cosine
  kernel), the quadrant chosen by selects.  Beyond the bound the caller uses ``math.sin``.
"""

from __future__ import annotations

import math

from mfi.jit import njit

__all__ = ["atan2_pos", "lift_coefficient", "drag_coefficient", "sin_cos", "SIN_COS_MAX_RAD",
           "ALPHA_MAX_RAD", "atan2_pos_array", "coefficients_array", "sin_cos_array"]

#: Largest angle of attack the force-coefficient polynomials are fitted for [rad].
ALPHA_MAX_RAD = 0.5 * math.pi
#: Largest ``|x|`` for which :func:`sin_cos` keeps its accuracy [rad] (the two-part reduction
#: is exact while ``k * PIO2_1`` is, ``|k| < 2^20``; far below that here).
SIN_COS_MAX_RAD = 1.0e5

# fdlibm s_atan.c: atan(1) and atan(inf) in high and low parts, and the polynomial of |t| < 7/16
_PIO4_HI = 7.85398163397448278999e-01
_PIO4_LO = 3.06161699786838301793e-17
_PIO2_HI = 1.57079632679489655800e+00
_PIO2_LO = 6.12323399573676603587e-17
_AT0, _AT1 = 3.33333333333329318027e-01, -1.99999999998764832476e-01
_AT2, _AT3 = 1.42857142725034663711e-01, -1.11111104054623557880e-01
_AT4 = 9.09088713343650656196e-02
_AT5, _AT6 = -7.69187620504482999495e-02, 6.66107313738753120669e-02
_AT7, _AT8 = -5.83357013379057348645e-02, 4.97687799461593236017e-02
_AT9, _AT10 = -3.65315727442169155270e-02, 1.62858201153657823623e-02
_TAN_PI8 = 0.41421356237309503  # tan(pi/8): above it, the reduction about pi/4

# c_L(a), c_D(a) in d = a - pi/4, lowest power first (see the module docstring)
_CL = (1.804561439744441, 0.07928803257103162, -3.5831561479882756, -0.059953645828569366,
       1.3547017606505853, 0.013600184787614189, -0.20487154726132947,
       -0.0014691113858469281, 0.016597887887679463, 9.257236095308237e-05,
       -0.0008366994261787337, -3.818042876698485e-06, 2.875742625142184e-05,
       1.1093059009040864e-07, -7.163187713136341e-07, -2.2961743815689296e-09,
       1.3034445476324897e-08)
_CD = (1.7037459200785057, 3.1310738308147044, 0.44998148950064504, -2.1717128090530786,
       -0.15605358055881005, 0.4518900013077542, 0.021647752694891203, -0.04477584355797735,
       -0.0016087372769482177, 0.002588043756202329, 7.43880028241299e-05,
       -9.791274681480187e-05, -2.3452264718520694e-06, 2.6119921559877693e-06,
       5.3586701608714784e-08, -5.1732307748087844e-08, -8.953925016308331e-10,
       7.65641931044697e-10)
_D_CENTRE = 0.25 * math.pi  # the double nearest pi/4: a - _D_CENTRE is exact for a >= pi/8

# fdlibm k_sin.c, k_cos.c (|r| <= pi/4) and e_rem_pio2.c (pi/2 = PIO2_1 + PIO2_1T, 2/pi)
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_INV_PIO2 = 6.36619772367581382433e-01
_PIO2_1 = 1.57079632673412561417e+00
_PIO2_1T = 6.07710050650619224932e-11


@njit(cache=True, inline="always")
def atan2_pos(y, x):
    """``atan2(y, x)`` [rad] in ``[0, pi/2]`` for ``y >= 0``, ``x >= 0``, not both 0 (NaN then).

    One division: ``t = min/max``, reduced about ``pi/4`` above ``tan(pi/8)`` so that the
    polynomial argument stays within ``tan(pi/8) < 7/16``; the result reflected to ``pi/2 -
    atan(x/y)`` where ``y > x``.
    """
    mn = min(x, y)
    mx = max(x, y)
    big = mn > _TAN_PI8 * mx
    r = (mn - mx if big else mn) / (mn + mx if big else mx)
    z = r * r
    w = z * z
    s1 = z * (_AT0 + w * (_AT2 + w * (_AT4 + w * (_AT6 + w * (_AT8 + w * _AT10)))))
    s2 = w * (_AT1 + w * (_AT3 + w * (_AT5 + w * (_AT7 + w * _AT9))))
    p = r * (s1 + s2)  # atan(r) = r - p
    hi = _PIO4_HI if big else 0.0
    lo = _PIO4_LO if big else 0.0
    base = hi - ((p - lo) - r)  # atan(min/max), fdlibm's final sum
    flip = y > x
    # pi/2 - base, with the low part of pi/2 carried
    return (_PIO2_HI - (base - _PIO2_LO)) if flip else base


@njit(cache=True, inline="always")
def lift_coefficient(a):
    """``c_L = 0.225 + 1.58 sin(2.13 a - 7.20 deg)`` [1] for ``a`` [rad] in ``[0, pi/2]``."""
    z = a - _D_CENTRE
    w = z * z
    c = _CL
    e = c[16]
    e = c[14] + w * e
    e = c[12] + w * e
    e = c[10] + w * e
    e = c[8] + w * e
    e = c[6] + w * e
    e = c[4] + w * e
    e = c[2] + w * e
    e = c[0] + w * e
    o = c[15]
    o = c[13] + w * o
    o = c[11] + w * o
    o = c[9] + w * o
    o = c[7] + w * o
    o = c[5] + w * o
    o = c[3] + w * o
    o = c[1] + w * o
    return e + z * o


@njit(cache=True, inline="always")
def drag_coefficient(a):
    """``c_D = 1.92 - 1.55 cos(2.04 a - 9.82 deg)`` [1] for ``a`` [rad] in ``[0, pi/2]``."""
    z = a - _D_CENTRE
    w = z * z
    c = _CD
    e = c[16]
    e = c[14] + w * e
    e = c[12] + w * e
    e = c[10] + w * e
    e = c[8] + w * e
    e = c[6] + w * e
    e = c[4] + w * e
    e = c[2] + w * e
    e = c[0] + w * e
    o = c[17]
    o = c[15] + w * o
    o = c[13] + w * o
    o = c[11] + w * o
    o = c[9] + w * o
    o = c[7] + w * o
    o = c[5] + w * o
    o = c[3] + w * o
    o = c[1] + w * o
    return e + z * o


@njit(cache=True, inline="always")
def sin_cos(x):
    """``(sin x, cos x)`` for ``|x| <= SIN_COS_MAX_RAD`` [rad], without branches."""
    k = math.floor(x * _INV_PIO2 + 0.5)
    r = (x - k * _PIO2_1) - k * _PIO2_1T
    z = r * r
    v = z * r
    sr = r + v * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    rc = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    hz = 0.5 * z
    w = 1.0 - hz
    cr = w + (((1.0 - w) - hz) + z * rc)
    q = k - 4.0 * math.floor(0.25 * k)  # the quadrant, 0..3
    odd = q == 1.0 or q == 3.0
    s = cr if odd else sr
    c = sr if odd else cr
    s = -s if q >= 2.0 else s
    c = -c if (q == 1.0 or q == 2.0) else c
    return s, c


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def atan2_pos_array(y, x, out):
    """:func:`atan2_pos` elementwise over arrays (1-D, same length) into ``out``."""
    for i in range(y.shape[0]):
        out[i] = atan2_pos(y[i], x[i])


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def coefficients_array(a, cl, cd):
    """:func:`lift_coefficient` and :func:`drag_coefficient` of ``a`` (1-D) into ``cl``, ``cd``."""
    for i in range(a.shape[0]):
        cl[i] = lift_coefficient(a[i])
        cd[i] = drag_coefficient(a[i])


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def sin_cos_array(x, s, c):
    """:func:`sin_cos` of ``x`` (1-D) into ``s``, ``c``."""
    for i in range(x.shape[0]):
        s[i], c[i] = sin_cos(x[i])

