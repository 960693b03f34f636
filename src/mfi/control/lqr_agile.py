"""Attitude priority that hands back to position control: ``lqr-agile``.

A switching law between two gains of the same LQR design (:mod:`mfi.control.lqr`), both about
the same hover orbit and with the same compiled law :func:`~mfi.control.lqr.lqr_law`:

* **attitude mode**: the ``lqr-attitude`` gain (tilt and yaw Bryson scales 0.03 rad, horizontal
  errors clipped at 2 mm and 0.05 m/s, :data:`mfi.controllers.LQR_ATTITUDE_WEIGHTS`), which
  levels the body fast and lets the position wait (``docs/agility.md``);
* **LQR mode**: the ``lqr`` gain, which brings the position back.

Switching (memory ``c = [mode, count, 4 integrators]``), on the LQR's own error coordinates
about the orbit (:func:`mfi.control.errors.state_error`): the tilt ``|(e_roll, e_pitch)|``, the
yaw ``|e_yaw|``, the rate error ``|omega_b - omega*|`` and the horizontal speed error
``|v_h - v_h*|``.

* a flight starts in the attitude mode if the tilt exceeds ``tilt_start`` or the yaw
  ``yaw_out``, otherwise in the LQR;
* the LQR hands over to the attitude mode when the tilt exceeds ``tilt_out`` or the yaw
  ``yaw_out``;
* the attitude mode hands back once the state is *small* (tilt below ``tilt_in``, yaw below
  ``yaw_in``, rate below ``rate_in`` and horizontal speed below ``speed_in``) at ``hold``
  consecutive wingbeat boundaries.

The gaps between the sets are the hysteresis.  The integrators start from zero at each switch
(as in :mod:`mfi.control.large_basin`): each gain's integral state belongs to its own design.
In the LQR mode the law calls :func:`~mfi.control.lqr.lqr_law` on the ``lqr`` controller's own
data, so its parameters are the ``lqr`` law's, bit for bit.

How the thresholds were chosen (:class:`AgileSwitch`; not tuned on ``mfi agility``'s
correction times; the flights named are the paper's scenario and offset starts, which showed
the chattering of first versions):

* ``tilt_start``: the tilt beyond which the vehicle falls whatever it does with its frequency,
  ``cos(tilt_start) = (f* / f_max)^2``: the wingbeat-mean lift grows as ``f^2``
  (``docs/control.md``), so at the highest frequency ``f_max`` of the box the lift is
  ``(f_max / f*)^2`` times the hover orbit's (1.21 for ``f0 (1 + 0.1)``: 34 deg on the
  reference model).  Beyond it the attitude comes first;
* ``tilt_out = 60 deg``: once it flies, the LQR tilts far on its own to start or brake an
  approach (to 34 deg handed over at rest 35 mm off, paper's scenario; to 50 deg braking a
  drift of 0.25 m/s about 45 mm off): a threshold below those throws the LQR's own manoeuvres back
  into the attitude mode, where the position waits (first versions with 20 deg and with
  ``tilt_start`` chattered between the modes).  60 deg is ``large-basin``'s own hand-back
  tilt (:class:`mfi.control.large_basin.LargeBasinGains`), beyond those manoeuvres;
* no rate in the tests for the attitude mode: the rate is what the LQR commands itself when it
  turns (52 rad/s at the first wingbeat after a handover on the paper's scenario); a kick is
  seen through the attitude it leaves at the next wingbeat boundary, the first at which any
  law can act;
* ``yaw_out = 10 deg``: the LQR never asks for yaw (its target heading is fixed), so a yaw
  error is a disturbance; assumed, at two thirds of the LQR's yaw scale of 0.15 rad;
* ``tilt_in = 0.15 rad`` (8.6 deg) and ``rate_in = 5 rad/s``: the LQR's own Bryson scales of
  tilt and rate, the errors it was designed to correct with a full input; ``tilt_in`` lies above
  the braking tilt the attitude mode asks for itself (about 4.7 deg after a roll of 100 deg,
  ``docs/agility.md``), so the attitude mode cannot hold itself in by its own position loop;
* ``speed_in = 0.1 m/s``: the LQR brakes a horizontal speed by tilting (its velocity error is
  clipped at 0.35 m/s, a tilt of tens of degrees), so the attitude mode keeps braking a drift
  with its small tilt until the speed is down to twice the LQR's velocity scale of 0.05 m/s
  (assumed); above the attitude mode's own approach speed (its velocity error is clipped at
  0.05 m/s), so it cannot hold itself in either;
* ``yaw_in = 0.03 rad``: the attitude mode's own yaw scale; the position does not ask for yaw,
  so the attitude mode can always bring the yaw within it before it hands back (the LQR's yaw is
  slow: 38 wingbeats from 45 deg to 2 deg);
* ``hold = 3`` wingbeats: assumed, the order of the rest-to-rest rotation bound of roll, pitch
  and yaw at full authority (3-4 wingbeats, ``docs/agility.md``), so that a body that passes
  through the small set once, still turning, is not handed back.

The law is compiled (:func:`lqr_agile_law`, registered as :data:`LAW`);
:meth:`LQRAgileController.mode_after` is its switch in plain numpy, for tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from mfi.control.errors import ERROR_SIZE, state_error
from mfi.control.lqr import LAYOUT as LQR_LAYOUT
from mfi.control.lqr import N_INT, lqr_law
from mfi.control.protocol import CompiledLaw, Law, Layout, LQRBox, compiled_methods
from mfi.errors import MfiInputError
from mfi.jit import njit
from mfi.slots import N_STATE

__all__ = ["AgileSwitch", "LQRAgileController", "lqr_agile_law", "switch_measures", "LAW",
           "LAYOUT", "MODE_ATTITUDE", "MODE_LQR", "MODE_START"]

MODE_ATTITUDE, MODE_LQR, MODE_START = 0.0, 1.0, -1.0
_N_C = 2 + N_INT  # mode, count, integrators
_Z0 = 2  # first integrator in the memory
# error coordinates of the attitude (mfi.control.errors.state_error)
_E_VX, _E_ROLL, _E_PITCH, _E_YAW, _E_RATE = 3, 6, 7, 8, 9

#: The compiled law's data: the ``lqr`` law's data, the ``lqr-attitude`` law's data (both in
#: :data:`mfi.control.lqr.LAYOUT`), then the thresholds TSTART, TOUT, YOUT [rad] (to the
#: attitude mode), TIN, YIN [rad], WIN [rad/s], VIN [m/s] (small state) and HOLD [wingbeats].
LAYOUT = Layout(("LQR", LQR_LAYOUT.size), ("ATT", LQR_LAYOUT.size), ("TSTART", 1),
                ("TOUT", 1), ("YOUT", 1), ("TIN", 1), ("YIN", 1), ("WIN", 1), ("VIN", 1),
                ("HOLD", 1))
D = LAYOUT.at
LQ = LQR_LAYOUT.at
_N_LQR = LQR_LAYOUT.size


@dataclass(frozen=True)
class AgileSwitch:
    """The thresholds of the mode switch (module docstring): angles in degrees, rates in rad/s,
    speeds in m/s, ``hold`` in wingbeats.

    ``tilt_start_deg`` None: from the lift margin of the controller's frequency box.
    """

    tilt_start_deg: float | None = None
    tilt_out_deg: float = 60.0
    yaw_out_deg: float = 10.0
    tilt_in_deg: float = math.degrees(0.15)
    yaw_in_deg: float = math.degrees(0.03)
    rate_in: float = 5.0
    speed_in: float = 0.1
    hold: int = 3

    def __post_init__(self) -> None:
        start = self.tilt_out_deg if self.tilt_start_deg is None else self.tilt_start_deg
        if not (0 < self.tilt_in_deg < min(start, self.tilt_out_deg) and self.tilt_out_deg <= 180
                and 0 < self.yaw_in_deg < self.yaw_out_deg <= 180
                and self.rate_in > 0 and self.speed_in > 0):
            raise MfiInputError("the lqr-agile switch needs 0 < tilt_in_deg < tilt_start_deg, "
                                "tilt_out_deg <= 180, 0 < yaw_in_deg < yaw_out_deg <= 180 (the "
                                "gaps are the hysteresis) and rate_in, speed_in > 0")
        if int(self.hold) != self.hold or self.hold < 1:
            raise MfiInputError(f"the lqr-agile hold must be a whole number of wingbeats >= 1, "
                                f"got {self.hold!r}")


@dataclass(frozen=True, eq=False)
class LQRAgileController(LQRBox):
    """The switching law of the module docstring (a :class:`mfi.control.protocol.Controller`).

    Attributes
    ----------
    lqr : LQRController, the position mode (``lqr``).
    attitude : LQRController, the attitude mode (``lqr-attitude``), same family and orbit.
    switch : AgileSwitch.
    """

    lqr: object
    attitude: object
    switch: AgileSwitch = AgileSwitch()
    name: str = "lqr-agile"

    def __post_init__(self) -> None:
        if (self.lqr.kinematics != self.attitude.kinematics
                or not np.array_equal(self.lqr.trim_state, self.attitude.trim_state)
                or not np.array_equal(self.lqr.trim_params, self.attitude.trim_params)):
            raise MfiInputError("lqr-agile needs its two LQR gains designed for the same "
                                "family and hover orbit")

    @property
    def tilt_start_deg(self) -> float:
        """``tilt_start`` [deg]: the switch's own, or ``acos((f* / f_max)^2)`` from the hover
        orbit's frequency ``f*`` and the box's highest ``f_max`` (module docstring)."""
        if self.switch.tilt_start_deg is not None:
            return float(self.switch.tilt_start_deg)
        margin = (self.lqr.hi[3] / self.lqr.trim_params[3]) ** 2
        if not margin > 1.0:
            raise MfiInputError("lqr-agile needs a frequency limit above the hover orbit's "
                                "frequency (a lift margin) to set its tilt threshold")
        return math.degrees(math.acos(1.0 / margin))

    @cached_property
    def law(self) -> CompiledLaw:
        s = self.switch
        if not s.tilt_in_deg < self.tilt_start_deg:
            raise MfiInputError(f"the lqr-agile switch needs tilt_in_deg < tilt_start_deg "
                                f"({self.tilt_start_deg:.1f} deg)")
        r = math.radians
        data = LAYOUT.pack(
            LQR=self.lqr.law.data, ATT=self.attitude.law.data, TSTART=r(self.tilt_start_deg),
            TOUT=r(s.tilt_out_deg), YOUT=r(s.yaw_out_deg), TIN=r(s.tilt_in_deg),
            YIN=r(s.yaw_in_deg), WIN=s.rate_in, VIN=s.speed_in, HOLD=float(s.hold))
        return CompiledLaw(LAW, data, c0=np.r_[MODE_START, 0.0, np.zeros(N_INT)])

    init, update = compiled_methods()

    def mode_after(self, x: np.ndarray, c: np.ndarray) -> tuple[float, int]:
        """The switch in plain numpy: the mode and hold count after state ``x`` (13,) with
        memory ``c`` (6,) (the compiled law is tested against it)."""
        s = self.switch
        tilt, yaw, rate, speed = switch_measures(x, self.lqr.trim_state)
        mode, count = c[0], int(c[1])
        if mode in (MODE_START, MODE_LQR):
            limit = self.tilt_start_deg if mode == MODE_START else s.tilt_out_deg
            large = tilt > math.radians(limit) or yaw > math.radians(s.yaw_out_deg)
            return (MODE_ATTITUDE if large else MODE_LQR), 0
        small = (tilt < math.radians(s.tilt_in_deg) and yaw < math.radians(s.yaw_in_deg)
                 and rate < s.rate_in and speed < s.speed_in)
        count = count + 1 if small else 0
        return (MODE_LQR, 0) if count >= s.hold else (MODE_ATTITUDE, count)


def switch_measures(x: np.ndarray, trim_state: np.ndarray) -> tuple[float, float, float, float]:
    """Tilt [rad], |yaw| [rad], rate error [rad/s] and horizontal speed error [m/s] of state
    ``x`` (13,) about the orbit's ``trim_state`` (13,): the switch's measures."""
    e = np.empty(ERROR_SIZE)
    state_error(np.asarray(x, dtype=float), np.asarray(trim_state, dtype=float), e)
    return (math.hypot(e[_E_ROLL], e[_E_PITCH]), abs(e[_E_YAW]),
            float(np.linalg.norm(e[_E_RATE:_E_RATE + 3])), math.hypot(e[_E_VX], e[_E_VX + 1]))


@njit(cache=True)
def lqr_agile_law(x, c, data, u, c_next):
    """The switching law compiled; ``data`` in the :data:`LAYOUT`, ``c`` (6,)."""
    d = data
    e = np.empty(ERROR_SIZE)
    state_error(x, d[D.LQR + LQ.XS:D.LQR + LQ.XS + N_STATE], e)
    tilt = math.sqrt(e[_E_ROLL] * e[_E_ROLL] + e[_E_PITCH] * e[_E_PITCH])
    yaw = abs(e[_E_YAW])
    mode = c[0]
    count = 0.0
    if mode == MODE_START or mode == MODE_LQR:
        limit = d[D.TSTART] if mode == MODE_START else d[D.TOUT]
        new = MODE_ATTITUDE if (tilt > limit or yaw > d[D.YOUT]) else MODE_LQR
    else:
        r0, r1, r2 = e[_E_RATE], e[_E_RATE + 1], e[_E_RATE + 2]
        rate = math.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
        speed = math.sqrt(e[_E_VX] * e[_E_VX] + e[_E_VX + 1] * e[_E_VX + 1])
        small = (tilt < d[D.TIN] and yaw < d[D.YIN] and rate < d[D.WIN]
                 and speed < d[D.VIN])
        count = c[1] + 1.0 if small else 0.0
        new = MODE_ATTITUDE
        if count >= d[D.HOLD]:
            new = MODE_LQR
            count = 0.0
    c_next[0] = new
    c_next[1] = count
    # the integrators belong to one gain: carried within a mode, zero at a switch and the start
    z = np.zeros(N_INT)
    if new == mode:
        for i in range(N_INT):
            z[i] = c[_Z0 + i]
    zn = np.empty(N_INT)
    if new == MODE_LQR:
        lqr_law(x, z, d[D.LQR:D.LQR + _N_LQR], u, zn)
    else:
        lqr_law(x, z, d[D.ATT:D.ATT + _N_LQR], u, zn)
    for i in range(N_INT):
        c_next[_Z0 + i] = zn[i]


LAW = Law("lqr-agile", lqr_agile_law, "the lqr-attitude gain while the attitude error is large, "
          "the lqr gain otherwise, with hysteresis (lqr-agile)", LAYOUT)
