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

Each entry of :data:`ESTIMATORS` is an :class:`EstimatorSpec`: the factory and what it needs of
a suite, in the words of the sensor protocol (:mod:`mfi.sensing.quantities`): the sensors it
needs (:class:`Need`: one that measures one of some quantities, with a sample of one of some
layouts), the layouts it can read (a sensor of another is refused) and the quantities it leaves
out.  :func:`fitting` and the check :func:`build_estimator` makes before a factory runs read
these and the sensors' declarations alone, never a sensor's type, so a new sensor fits the
estimators its declarations say.  A new estimator is one factory and one line::

    ESTIMATORS.add("mine", EstimatorSpec(build_mine, needs=(Need({"rates"}),)), "summary")

This module imports no sensor model and no filter (the factories import theirs when they run),
so the command-line help is made from it without loading numba.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from mfi.errors import MfiInputError
from mfi.registry import Registry
from mfi.sensing.quantities import (
    COMPLEMENTARY_READS,
    LAYOUTS,
    LEFT_OUT_BY_FILTERS,
    QUANTITIES,
    check_declared,
)

__all__ = ["ESTIMATORS", "EstimatorSpec", "Need", "build_estimator", "fitting", "build_ekf",
           "build_complementary", "build_full_state", "build_mocap_gyro"]


@dataclass(frozen=True)
class Need:
    """One sensor an estimator needs: one that measures any of ``quantities`` (empty: any)
    with a sample of one of ``layouts`` (empty: any), names of :mod:`mfi.sensing.quantities`.

    ``says``: how a message says it; empty: "a sensor of type A or B", the registered sensor
    types (:data:`mfi.sensing.sensor_types.SENSOR_TYPES`) whose defaults meet it.
    """

    quantities: frozenset = frozenset()
    layouts: frozenset = frozenset()
    says: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "quantities", frozenset(self.quantities))
        object.__setattr__(self, "layouts", frozenset(self.layouts))
        bad = sorted((self.quantities - QUANTITIES.keys()) | (self.layouts - LAYOUTS.keys()))
        if bad:  # a programming error in a registry line, not bad input
            raise ValueError(f"Need names {bad[0]!r}, no quantity or layout of "
                             "mfi.sensing.quantities")

    def met_by(self, sensor) -> bool:
        """Whether ``sensor``'s declarations meet the need."""
        return ((not self.quantities or bool(self.quantities & sensor.measures))
                and (not self.layouts or sensor.layout in self.layouts))

    def describe(self) -> str:
        """The need as a message says it."""
        if self.says:
            return self.says
        # the sensor models load numba; the help and a refusal need only their names
        from mfi.sensing.sensor_types import SENSOR_TYPES  # lazy: start-up time

        types = []
        for cls in SENSOR_TYPES.values():
            try:
                default = cls()
            except (TypeError, MfiInputError):  # a type with a required parameter
                continue
            if self.met_by(default):
                types.append(cls.__name__)
        what = " or ".join(sorted(self.quantities)) or "anything"
        how = f" as {' or '.join(sorted(self.layouts))}" if self.layouts else ""
        return (f"a sensor of type {' or '.join(types)}" if types
                else f"a sensor that measures {what}{how}")


@dataclass(frozen=True)
class EstimatorSpec:
    """An estimator's factory and what it needs of a suite (module docstring).

    build : ``build(model, sensors, controller, **options) -> Estimator``; the spec is called
        as the factory.
    needs : tuple of Need, each met by a sensor of the suite.
    reads : the layouts it can read; a sensor of another layout is refused (empty: any).
    leaves_out : quantities it does not use: a sensor that measures nothing else is left out of
        it, neither used nor refused.
    """

    build: Callable
    needs: tuple = ()
    reads: frozenset = frozenset()
    leaves_out: frozenset = frozenset()

    def __call__(self, model, sensors, controller, **options):
        return self.build(model, sensors, controller, **options)

    def used(self, sensors) -> list:
        """The sensors it uses: all but those that measure only what it leaves out."""
        for s in sensors:
            check_declared(s)
        return [s for s in sensors if not (s.measures and s.measures <= self.leaves_out)]

    def missing(self, sensors) -> str | None:
        """Why the suite ``sensors`` does not fit (a clause after "estimator NAME"), or None.

        The same conditions the factories check, without building anything (the EKF and the
        complementary filter need the hover orbit, seconds of work, before they look at the
        sensors).
        """
        used = self.used(sensors)
        for s in used:
            if self.reads and s.layout not in self.reads:
                return (f"cannot use sensor {s.name!r} ({type(s).__name__}: it measures "
                        f"{'/'.join(sorted(s.measures))} in layout {s.layout!r}, and it reads "
                        f"only {sorted(self.reads)}); remove the sensor from the suite")
        for need in self.needs:
            if not any(need.met_by(s) for s in used):
                return f"needs {need.describe()}"
        return None


def fitting(sensors) -> list[str]:
    """The names in :data:`ESTIMATORS` whose needs the suite ``sensors`` meets."""
    sensors = list(sensors)
    return sorted(n for n, spec in ESTIMATORS.items() if spec.missing(sensors) is None)


def _first(sensors, need: Need, who: str) -> str:
    """Name of the first sensor that meets ``need``."""
    for s in sensors:
        if need.met_by(s):
            return s.name
    raise MfiInputError(f"estimator {who!r} needs {need.describe()}; the suite has "
                        f"{[type(s).__name__ for s in sensors]}; estimators that fit it: "
                        f"{fitting(sensors)}")


#: what the estimators need (the factories and :func:`fitting` share them)
_STATE = Need({"position"}, {"state"})
_POSE = Need({"position"}, {"pose"})
_RATES = Need({"rates"}, {"body_rate"})


def build_full_state(model, sensors, controller):
    """The :class:`~mfi.sensing.ideal.FullStateEstimator` of the suite's state sensor."""
    from mfi.sensing.ideal import FullStateEstimator  # lazy: start-up time

    return FullStateEstimator(sensor=_first(sensors, _STATE, "full-state"))


def build_mocap_gyro(model, sensors, controller):
    """The :class:`~mfi.sensing.sensors.MocapGyroEstimator` of the suite's mocap and gyro."""
    from mfi.sensing.sensors import MocapGyroEstimator  # lazy: start-up time

    return MocapGyroEstimator(mocap=_first(sensors, _POSE, "mocap-gyro"),
                              gyro=_first(sensors, _RATES, "mocap-gyro"))


def _wingbeat_hz(process) -> float:
    return float(process.trim_params[3])


def build_ekf(model, sensors, controller, **options):
    """The :class:`~mfi.sensing.ekf.ExtendedKalmanFilter` for these sensors."""
    # the filters and the process model load numba and scipy
    from mfi.sensing.ekf import ExtendedKalmanFilter, channels_of  # lazy: start-up time
    from mfi.sensing.process import hover_process  # lazy: start-up time

    proc = hover_process(model, controller)
    chans = channels_of(sensors, _wingbeat_hz(proc))
    if not chans:
        raise MfiInputError("estimator 'ekf' needs at least one sensor it can use (an "
                            "accelerometer alone is not one)")
    walk = max((float(getattr(c.sensor, "bias_walk_density", 0.0)) for c in chans
                if c.kind == "body_rate"), default=0.0)
    options.setdefault("model", model)
    # registers the compiled sensed flight with mfi.sim.simulate (docs/sensing.md)
    import mfi.sensing.sensed_flight  # noqa: F401  # lazy: start-up time (numba kernels)

    return ExtendedKalmanFilter(process=proc, channels=chans, bias_walk=walk, **options)


def build_complementary(model, sensors, controller, **options):
    """The :class:`~mfi.sensing.complementary.ComplementaryFilter` for these sensors."""
    # the filters and the process model load numba and scipy
    from mfi.sensing.complementary import ComplementaryFilter  # lazy: start-up time
    from mfi.sensing.ekf import channels_of  # lazy: start-up time
    from mfi.sensing.process import hover_process  # lazy: start-up time

    proc = hover_process(model, controller)
    options.setdefault("model", model)
    return ComplementaryFilter.build(proc, channels_of(sensors, _wingbeat_hz(proc)), **options)


#: name -> :class:`EstimatorSpec`, called as the factory ``(model, sensors, controller)``
ESTIMATORS: Registry[EstimatorSpec] = Registry("estimator", option="--estimator")
ESTIMATORS.add("full-state", EstimatorSpec(build_full_state, needs=(_STATE,)),
               "the state sensor's sample as it is")
ESTIMATORS.add("mocap-gyro", EstimatorSpec(build_mocap_gyro, needs=(_POSE, _RATES)),
               "pose from motion capture, rates from the gyro, velocity by differences")
ESTIMATORS.add("ekf", EstimatorSpec(
    build_ekf, needs=(Need(says="at least one sensor it can use (an accelerometer alone is not "
                                "one)"),), leaves_out=LEFT_OUT_BY_FILTERS),
               "extended Kalman filter on the averaged model and the hover orbit")
ESTIMATORS.add("complementary", EstimatorSpec(
    build_complementary, needs=(Need({"rates"}, {"body_rate", "state"}),),
    reads=COMPLEMENTARY_READS, leaves_out=LEFT_OUT_BY_FILTERS),
               "complementary filter on SO(3) with fixed-gain position and velocity observers")


def build_estimator(name: str, model, sensors, controller):
    """The estimator ``name`` for these sensors, built on ``model`` for ``controller``."""
    if name not in ESTIMATORS:
        raise MfiInputError(f"unknown estimator {name!r}; use one of {sorted(ESTIMATORS)}")
    sensors = list(sensors)
    spec = ESTIMATORS[name]
    lacks = spec.missing(sensors)
    if lacks is not None:
        raise MfiInputError(f"estimator {name!r} {lacks}; the suite has "
                            f"{[type(s).__name__ for s in sensors]}; pass --estimator NAME, "
                            f"one that fits it: {fitting(sensors)}")
    return spec(model, sensors, controller)
