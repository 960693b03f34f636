"""The sensor types by name: the ``type`` of a ``[[sensor]]`` table in a suite file.

:data:`SENSOR_TYPES` is a :class:`mfi.registry.Registry` of sensor classes (each a
:class:`mfi.sensing.protocol.Sensor` whose every parameter has a default, so that a suite file
gives only those it changes).  Adding a sensor is one new module in ``mfi/sensing/`` and one
line here.  The module defines a frozen dataclass, for a sensor with the error chain of
:mod:`mfi.sensing.channel` e.g.::

    @dataclass(frozen=True)
    class Barometer(ChainSensor):
        name: str = "baro"
        size = 1
        measures = frozenset({"altitude"})      # names of mfi.sensing.quantities.QUANTITIES

        def expected(self, x, a_b):
            return np.array([x[POS0 + 2]])      # the height z [m]

and the line registers it (the last argument is the one-line summary of the docs and the
help)::

    SENSOR_TYPES.add("baro", Barometer, "barometric altimeter: the height z [m]")

Then a suite file may name it (``type = "baro"``), the EKF uses it through its ``expected``
(its layout is ``"expected"``, the default), ``fitting`` and the recovery criterion read its
``measures``, and the complementary filter, which has no general correction from a reading,
refuses it in one line.  A sensor whose sample has one of the other layouts of
:data:`mfi.sensing.quantities.LAYOUTS` declares it (``layout = "heading"``) and is then read
directly by both filters.
"""

from __future__ import annotations

from mfi.registry import Registry
from mfi.sensing.ideal import IdealStateSensor, NoisyStateSensor
from mfi.sensing.onboard import Ocelli, OpticFlow, TimeOfFlight
from mfi.sensing.sensors import Accelerometer, Compass, Haltere, MotionCapture, RateGyro

__all__ = ["SENSOR_TYPES"]

#: ``type`` of a ``[[sensor]]`` table -> sensor class.
SENSOR_TYPES: Registry[type] = Registry("sensor type", option="a suite file's type")
SENSOR_TYPES.add("gyro", RateGyro, "three-axis rate gyro: omega_B [rad/s]")
SENSOR_TYPES.add("haltere", Haltere, "halteres: a rate gyro sampled once per wingbeat")
SENSOR_TYPES.add("accelerometer", Accelerometer, "three-axis accelerometer: a_b [m/s^2]")
SENSOR_TYPES.add("compass", Compass, "heading: the ZYX yaw [rad]")
SENSOR_TYPES.add("mocap", MotionCapture, "motion capture: position [m] and attitude")
SENSOR_TYPES.add("ocelli", Ocelli, "ocelli: roll and pitch from the light direction")
SENSOR_TYPES.add("optic_flow", OpticFlow, "ventral optic flow [rad/s]")
SENSOR_TYPES.add("tof", TimeOfFlight, "time-of-flight range to the ground [m]")
SENSOR_TYPES.add("state", IdealStateSensor, "the exact state")
SENSOR_TYPES.add("noisy_state", NoisyStateSensor, "the state with white Gaussian noise")
