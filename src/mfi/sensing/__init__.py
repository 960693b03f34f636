"""Sensing and estimation: what the controller is shown instead of the true state.

:mod:`mfi.sensing.protocol` defines the :class:`~mfi.sensing.protocol.Sensor` and
:class:`~mfi.sensing.protocol.Estimator` protocols and the :class:`~mfi.sensing.protocol.Samples`
that :func:`mfi.sim.simulate` passes between them; :mod:`mfi.sensing.channel` the error chain the
sensor models share; :mod:`mfi.sensing.ideal` the exact-state sensor, a Gaussian state sensor,
and the estimator that passes a full-state measurement through; :mod:`mfi.sensing.sensors` a rate
gyro (and halteres), an accelerometer, a compass, motion capture and an estimator from motion
capture and the gyro; :mod:`mfi.sensing.onboard` ocelli, ventral optic flow and a time-of-flight
range sensor; :mod:`mfi.sensing.suites` the named sensor suites and their files;
:mod:`mfi.sensing.sensor_types` the sensor types by name (where a new sensor is registered);
:mod:`mfi.sensing.quantities` the words sensors declare themselves in; and
:mod:`mfi.sensing.estimators` the estimators by name.

The names below load their module on first use (PEP 562), so that the registries of suites
and estimators, and the command-line help made from them, load no sensor model (numba).
"""

import importlib

#: public name -> the module that defines it
_HOME = {
    "FullStateEstimator": "ideal", "IdealStateSensor": "ideal", "NoisyStateSensor": "ideal",
    "Ocelli": "onboard", "OpticFlow": "onboard", "TimeOfFlight": "onboard",
    "Estimator": "protocol", "Samples": "protocol", "Sensor": "protocol",
    "Accelerometer": "sensors", "Compass": "sensors", "Haltere": "sensors",
    "MocapGyroEstimator": "sensors", "MotionCapture": "sensors", "RateGyro": "sensors"}

__all__ = sorted(_HOME)


def __getattr__(name: str):
    if name in _HOME:
        # lazy: start-up time (the sensor models load numba)
        value = getattr(importlib.import_module(f"mfi.sensing.{_HOME[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME))
