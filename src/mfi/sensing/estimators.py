"""Estimators by name, what ``--estimator NAME`` builds: ``ESTIMATORS[name](model, sensors,
controller) -> Estimator``; a new estimator is one factory and one line in :data:`ESTIMATORS`.

``full-state``
    the state of an :class:`~mfi.sensing.ideal.IdealStateSensor` or
    :class:`~mfi.sensing.ideal.NoisyStateSensor` as it is (:mod:`mfi.sensing.ideal`).
``mocap-gyro``
    pose from motion capture, rates from the gyro, velocity by differences
    (:class:`mfi.sensing.sensors.MocapGyroEstimator`).

``ekf``
    extended Kalman filter of the full state and a gyro bias at the sensor rates
    (:mod:`mfi.sensing.ekf`), on the averaged process model with the hover orbit's periodic
    deviation (:mod:`mfi.sensing.process`).
``complementary``
    explicit complementary filter on SO(3) (Mahony, Hamel and Pflimlin 2008) for attitude, rate
    and gyro bias, with fixed-gain observers for position and velocity
    (:mod:`mfi.sensing.complementary`).

Both read the sensors' configured noise, rates, latencies and low-passes, and need the
controller's hover orbit (``trim_state``, ``trim_params``) or find it from the model.
"""

from __future__ import annotations

from collections.abc import Callable

from mfi.errors import MfiInputError

__all__ = ["ESTIMATORS", "build_estimator", "build_ekf", "build_complementary",
           "build_full_state", "build_mocap_gyro"]


def _first(sensors, cls, who: str) -> str:
    """Name of the first sensor of type ``cls``."""
    for s in sensors:
        if isinstance(s, cls):
            return s.name
    raise MfiInputError(f"estimator {who!r} needs a {cls.__name__} sensor; the suite has "
                        f"{[type(s).__name__ for s in sensors]}")


def build_full_state(model, sensors, controller):
    """The :class:`~mfi.sensing.ideal.FullStateEstimator` of the suite's state sensor."""
    from mfi.sensing.ideal import FullStateEstimator, IdealStateSensor, NoisyStateSensor

    return FullStateEstimator(sensor=_first(sensors, IdealStateSensor | NoisyStateSensor,
                                            "full-state"))


def build_mocap_gyro(model, sensors, controller):
    """The :class:`~mfi.sensing.sensors.MocapGyroEstimator` of the suite's mocap and gyro."""
    from mfi.sensing.sensors import MocapGyroEstimator, MotionCapture, RateGyro

    return MocapGyroEstimator(mocap=_first(sensors, MotionCapture, "mocap-gyro"),
                              gyro=_first(sensors, RateGyro, "mocap-gyro"))


def _wingbeat_hz(process) -> float:
    return float(process.trim_params[3])


def build_ekf(model, sensors, controller, **options):
    """The :class:`~mfi.sensing.ekf.ExtendedKalmanFilter` for these sensors."""
    from mfi.sensing.ekf import ExtendedKalmanFilter, channels_of
    from mfi.sensing.process import hover_process

    proc = hover_process(model, controller)
    chans = channels_of(sensors, _wingbeat_hz(proc))
    if not chans:
        raise MfiInputError("estimator 'ekf' needs at least one sensor it can use (an "
                            "accelerometer alone is not one)")
    walk = max((float(getattr(c.sensor, "bias_walk_density", 0.0)) for c in chans
                if c.kind == "gyro"), default=0.0)
    options.setdefault("model", model)
    return ExtendedKalmanFilter(process=proc, channels=chans, bias_walk=walk, **options)


def build_complementary(model, sensors, controller, **options):
    """The :class:`~mfi.sensing.complementary.ComplementaryFilter` for these sensors."""
    from mfi.sensing.complementary import ComplementaryFilter
    from mfi.sensing.ekf import channels_of
    from mfi.sensing.process import hover_process

    proc = hover_process(model, controller)
    options.setdefault("model", model)
    return ComplementaryFilter.build(proc, channels_of(sensors, _wingbeat_hz(proc)), **options)


#: name -> factory(model, sensors, controller)
ESTIMATORS: dict[str, Callable] = {"full-state": build_full_state, "mocap-gyro": build_mocap_gyro,
                                   "ekf": build_ekf, "complementary": build_complementary}


def build_estimator(name: str, model, sensors, controller):
    """The estimator ``name`` for these sensors, built on ``model`` for ``controller``."""
    if name not in ESTIMATORS:
        raise MfiInputError(f"unknown estimator {name!r}; use one of {sorted(ESTIMATORS)}")
    return ESTIMATORS[name](model, list(sensors), controller)
