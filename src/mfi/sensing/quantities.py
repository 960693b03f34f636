"""What a sensor measures and how its sample reads: the words of the sensor protocol.

A sensor declares ``measures``, a frozen set of names of :data:`QUANTITIES`, and ``layout``,
one name of :data:`LAYOUTS` (:class:`mfi.sensing.protocol.Sensor`).  The modules that need to
know what a suite can do read these declarations and never the sensor's type: whether a suite
measures the absolute position (:func:`mfi.sensing.metrics.absolute_position`), which
estimators fit it (:mod:`mfi.sensing.estimators`), and how the EKF and the complementary filter
use each sensor (:func:`mfi.sensing.ekf.channels_of`).

This module imports only :mod:`mfi.errors`, so that the estimator and suite registries (and the
command-line help made from them) need none of the sensor models.
"""

from __future__ import annotations

from mfi.errors import MfiInputError

__all__ = ["QUANTITIES", "LAYOUTS", "EXPECTED", "LEFT_OUT_BY_FILTERS", "POSE_POS", "POSE_QUAT",
           "COMPLEMENTARY_READS", "check_declared"]

#: The quantities a sensor may measure (``Sensor.measures``), each with what it means.
QUANTITIES: dict[str, str] = {
    "position": "the absolute position p_W [m] (all three axes)",
    "velocity": "the velocity, whole or in part [m/s] (optic flow: the horizontal body "
                "velocity over the height)",
    "attitude": "the whole attitude q",
    "tilt": "roll and pitch only (the world's up seen in B)",
    "heading": "the yaw only [rad]",
    "rates": "the body rates omega_B [rad/s]",
    "altitude": "the height only [m] (in W, or above the ground)",
    "specific_force": "the specific force a_b in B [m/s^2] (gravity excluded)",
}

#: The name of the layout of a sample that the estimators read only through the sensor's
#: ``expected(x, a_b)`` (and, in the EKF, its numerical Jacobian).
EXPECTED = "expected"

#: How a sample reads (``Sensor.layout``).  The EKF reads the first three directly and every
#: other one through ``expected``; the complementary filter reads all but ``expected`` and
#: refuses a sensor of that layout (it has no general correction from a reading).
LAYOUTS: dict[str, str] = {
    "state": "the state x (13,) itself; white_sigma (12,) in the error coordinates "
             "(p, v, rotation vector, omega_B)",
    "pose": "position p_W (3,) [m] and attitude quaternion (4,); white_sigma (6,) for p and "
            "the rotation vector",
    "body_rate": "omega_B (3,) [rad/s] plus the sensor's bias (the EKF estimates one such "
                 "bias)",
    "tilt": "gain * (l_b,y, -l_b,x) (2,), l_b = R^T e_z the world's up in B; the sensor has "
            "a ``gain``",
    "heading": "the ZYX yaw (1,) [rad]",
    "ground_range": "the range d (1,) [m] along the body's -z to the plane z = ground_z_m "
                    "(the sensor's attribute)",
    "ventral_flow": "(v_b,x / d - omega_y, v_b,y / d + omega_x) (2,) [rad/s], d the range "
                    "to the plane z = ground_z_m (the sensor's attribute)",
    EXPECTED: "any other reading: the estimators know it only through expected(x, a_b)",
}

#: The layouts the complementary filter reads: all but ``expected`` (it has no general
#: correction from a reading, so it refuses such a sensor in one line).
COMPLEMENTARY_READS = frozenset(LAYOUTS) - {EXPECTED}

#: The two parts of a sample of layout ``pose``: position and quaternion.
POSE_POS, POSE_QUAT = slice(0, 3), slice(3, 7)

#: Quantities the filters (EKF, complementary) do not use: a sensor that measures nothing
#: else is left out of their channels, not refused (the flapping vibration swamps the
#: attitude information in an accelerometer's reading, ``docs/sensing.md``).
LEFT_OUT_BY_FILTERS = frozenset({"specific_force"})


def check_declared(sensor) -> None:
    """A one-line :class:`MfiInputError` if ``sensor`` lacks a declaration the estimators read
    (``measures``, ``layout``, ``expected``, ``white_sigma``: the sensor protocol)."""
    lacks = [a for a in ("measures", "layout", "expected", "white_sigma")
             if not hasattr(sensor, a)]
    if lacks:
        raise MfiInputError(f"sensor {getattr(sensor, 'name', '?')!r} ({type(sensor).__name__}) "
                            f"does not declare {', '.join(lacks)}, which the estimators read; "
                            "add them (mfi.sensing.protocol.Sensor)")
