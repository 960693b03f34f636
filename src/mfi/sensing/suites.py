"""Named sensor suites, suite files (TOML) and the estimator registry lookup.

A suite is a list of sensors and the name of the estimator it flies with by default:

* ``ideal``: the true state (no measurement path: the flight is today's, bit for bit);
  estimator ``full-state``.
* ``mocap``: motion capture and a rate gyro, as in laboratory flights of insect-scale robots;
  estimator ``ekf`` where the estimator registry has it, else ``mocap-gyro``.
* ``onboard``: halteres, ocelli, compass, ventral optic flow and a time-of-flight altitude
  sensor, the MFI's own suite (Deng et al. 2006 modelled ocelli, halteres, a magnetic compass
  and optic flow); no absolute horizontal position; estimator ``ekf``.

The values of the suites are listed in ``docs/sensing.md`` ("Suites and the command line"),
each with its source or marked assumed.  A suite file (``--sensors FILE.toml``) has an optional
``estimator`` and one ``[[sensor]]`` table per sensor with its ``type`` (see
:data:`SENSOR_TYPES`) and any of that type's parameters; ``base = "NAME"`` starts from a named
suite instead, its ``[[sensor]]`` tables then changing the parameters of the sensors they name
(``name = ...``) or adding new ones.  An example is ``src/mfi/sensing/suite_files/example.toml``.

Estimators are looked up by name in :data:`mfi.sensing.estimators.ESTIMATORS`; each entry is a
``factory(model, sensors, controller) -> Estimator`` with what it needs of a suite.  The sensor
types of a suite file are :data:`mfi.sensing.sensor_types.SENSOR_TYPES` (also
``mfi.sensing.suites.SENSOR_TYPES``), where a new sensor is registered with one line.

:data:`SUITES` and the estimators are registries (:class:`mfi.registry.Registry`) from which the
help of ``--sensors`` and ``--estimator`` is made, and this module loads no sensor model until
a suite is built or read (each import of one is marked ``lazy: start-up time``), so the command
line answers bad input and ``--help`` without numba.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np

from mfi.errors import MfiInputError
from mfi.limits import check_sensor_rate
from mfi.registry import Registry
from mfi.sensing.estimators import ESTIMATORS, build_estimator

__all__ = ["Suite", "SUITES", "get_suite", "load_suite", "Sensing", "sensing_setup", "EXAMPLE"]

#: The example suite file shipped with the package.
EXAMPLE = Path(__file__).with_name("suite_files") / "example.toml"


def _sensor_types():
    """:data:`mfi.sensing.sensor_types.SENSOR_TYPES`, loaded when a suite file is read."""
    from mfi.sensing.sensor_types import SENSOR_TYPES  # lazy: start-up time

    return SENSOR_TYPES


def __getattr__(name: str):
    if name == "SENSOR_TYPES":  # the public name of earlier versions, loaded on first use
        return _sensor_types()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Suite:
    """A named list of sensors and the estimator it flies with by default.

    ``estimator`` is a registry name, or a tuple of names: the first one the registry has
    (so ``mocap`` can name ``ekf`` before the module that provides it exists).
    """

    name: str
    sensors: tuple
    estimator: str | tuple[str, ...]

    @property
    def ideal(self) -> bool:
        """The exact state and nothing else (one sensor that declares ``exact``): flown
        without a measurement path."""
        return len(self.sensors) == 1 and bool(getattr(self.sensors[0], "exact", False))

    def default_estimator(self) -> str:
        """The first of the suite's estimator names the registry has."""
        names = (self.estimator,) if isinstance(self.estimator, str) else self.estimator
        have = ESTIMATORS
        for n in names:
            if n in have:
                return n
        raise MfiInputError(f"suite {self.name!r} flies with estimator {names[0]!r}, which this "
                            f"installation does not have; pass --estimator NAME, one of "
                            f"{sorted(have)}")

    def with_noise(self, k: float) -> Suite:
        """Every noise magnitude (white noise, bias walk) scaled by ``k >= 0``."""
        if not (math.isfinite(k) and k >= 0):
            raise MfiInputError(f"a noise scale must be a finite number >= 0, got {k!r}")
        keys = ("noise_density", "noise_sigma", "bias_walk_density", "position_sigma_m",
                "attitude_sigma_rad", "sigma")
        out = []
        for s in self.sensors:
            have = {f.name for f in fields(s)}
            out.append(replace(s, **{n: np.asarray(getattr(s, n)) * k if n == "sigma"
                                     else getattr(s, n) * k for n in keys if n in have}))
        return replace(self, sensors=tuple(out), name=f"{self.name}*noise{k:g}")

    def with_latency(self, latency_s: float) -> Suite:
        """Every sensor that has a latency given ``latency_s`` [s]."""
        out = tuple(replace(s, latency_s=latency_s) if "latency_s" in {f.name for f in fields(s)}
                    else s for s in self.sensors)
        return replace(self, sensors=out, name=f"{self.name}+latency{latency_s:g}s")


def _ideal() -> Suite:
    from mfi.sensing.ideal import IdealStateSensor  # lazy: start-up time

    return Suite("ideal", (IdealStateSensor(),), "full-state")


def _mocap() -> Suite:
    from mfi.sensing.sensors import MotionCapture, RateGyro  # lazy: start-up time

    return Suite("mocap", (
        MotionCapture(position_sigma_m=1e-4, attitude_sigma_rad=5e-3, rate_hz=500.0,
                      latency_s=2e-3),
        RateGyro(rate_hz=1000.0, bandwidth_hz=250.0, noise_density=2e-4,
                 bias=(5e-3, -3e-3, 4e-3), bias_walk_density=1e-4)), ("ekf", "mocap-gyro"))


def _onboard() -> Suite:
    from mfi.sensing.channel import NOMINAL_RATE_HZ  # lazy: start-up time
    from mfi.sensing.onboard import Ocelli, OpticFlow, TimeOfFlight  # lazy: start-up time
    from mfi.sensing.sensors import Compass, Haltere  # lazy: start-up time

    return Suite("onboard", (
        Haltere(bandwidth_hz=NOMINAL_RATE_HZ / 2, noise_density=1e-3, bias_walk_density=1e-4),
        Ocelli(rate_hz=500.0, noise_sigma=0.01, bias=(0.01, -0.01)),
        Compass(rate_hz=100.0, noise_sigma=0.02, bias=0.01),
        OpticFlow(rate_hz=100.0, latency_s=1e-2, noise_sigma=0.05),
        TimeOfFlight(rate_hz=50.0, noise_sigma=2e-3)), "ekf")


#: The named suites: name -> a function that builds the :class:`Suite`.
SUITES: Registry[Callable[[], Suite]] = Registry("sensor suite", option="--sensors")
SUITES.add("ideal", _ideal, "the true state (no measurement path)")
SUITES.add("mocap", _mocap, "motion capture and a rate gyro")
SUITES.add("onboard", _onboard, "halteres, ocelli, compass, optic flow and a time-of-flight "
                                "altitude sensor (no absolute position)")


def get_suite(name_or_path: str | Path) -> Suite:
    """The suite of a name in :data:`SUITES` or of a ``.toml`` file."""
    s = str(name_or_path)
    if s in SUITES:
        return SUITES[s]()
    if s.endswith(".toml") or Path(s).is_file():
        return load_suite(s)
    raise MfiInputError(f"unknown sensor suite {s!r}; use one of {list(SUITES)} or a suite file "
                        f"FILE.toml (see mfi/sensing/suite_files/{EXAMPLE.name})")


def _sensor(table: dict, where: str, base=None):
    kind = table.get("type")
    params = {k: v for k, v in table.items() if k != "type"}
    types = _sensor_types()
    if base is not None and kind is None:
        cls = type(base)
    elif kind in types:
        cls = types[kind]
    else:
        raise MfiInputError(f"{where}: unknown sensor type {kind!r}; use one of "
                            f"{list(types)}")
    allowed = [f.name for f in fields(cls) if f.name != "size"]
    bad = [k for k in params if k not in allowed]
    if bad:
        raise MfiInputError(f"{where}: unknown parameter {bad[0]!r} of a {cls.__name__}; it "
                            f"takes {allowed}")
    try:
        return cls(**params) if base is None else replace(base, **params)
    except MfiInputError as e:
        raise MfiInputError(f"{where}: {e}") from None
    except (TypeError, ValueError) as e:
        raise MfiInputError(f"{where}: {' '.join(str(e).split())}") from None


def load_suite(path: str | Path) -> Suite:
    """Read a suite file (module docstring); every error is one MfiInputError line."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise MfiInputError(f"suite file {p} not found") from None
    except (OSError, UnicodeDecodeError) as e:
        raise MfiInputError(f"cannot read suite file {p}: {e}") from None
    except tomllib.TOMLDecodeError as e:
        raise MfiInputError(f"suite file {p} is not valid TOML: {e}") from None
    unknown = [k for k in data if k not in ("base", "estimator", "sensor", "name")]
    if unknown:
        raise MfiInputError(f"suite file {p}: unknown key {unknown[0]!r}; use base, name, "
                            "estimator and [[sensor]] tables")
    tables = data.get("sensor", [])
    if not isinstance(tables, list) or not all(isinstance(t, dict) for t in tables):
        raise MfiInputError(f"suite file {p}: sensors are [[sensor]] tables")
    base = None
    if "base" in data:
        if data["base"] not in SUITES:
            raise MfiInputError(f"suite file {p}: unknown base suite {data['base']!r}; use one "
                                f"of {list(SUITES)}")
        base = SUITES[data["base"]]()
    sensors = list(base.sensors) if base else []
    for i, t in enumerate(tables):
        where = f"suite file {p}, sensor {i + 1}"
        names = [s.name for s in sensors]
        if base is not None and t.get("name") in names:
            j = names.index(t["name"])
            if "type" in t and _sensor_types().get(t["type"]) is not type(sensors[j]):
                raise MfiInputError(f"{where}: sensor {t['name']!r} of the base suite is a "
                                    f"{type(sensors[j]).__name__}, not a {t['type']!r}")
            sensors[j] = _sensor({k: v for k, v in t.items() if k != "type"}, where,
                                 sensors[j])
        else:
            sensors.append(_sensor(t, where))
    if not sensors:
        raise MfiInputError(f"suite file {p} lists no sensor; add [[sensor]] tables or a base")
    for s in sensors:  # each clocked sample is a Python call and a row kept for the flight
        check_sensor_rate(getattr(s, "rate_hz", 0.0), f"suite file {p}, sensor {s.name!r}")
    names = [s.name for s in sensors]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise MfiInputError(f"suite file {p}: sensor names must be unique, {dup[0]!r} is used "
                            "twice (set name = ...)")
    est = data.get("estimator", base.estimator if base else "mocap-gyro")
    if not (isinstance(est, str) or (isinstance(est, tuple) and base)):
        raise MfiInputError(f"suite file {p}: estimator must be a name, got {est!r}")
    return Suite(str(data.get("name", p.stem)), tuple(sensors), est)


@dataclass(frozen=True)
class Sensing:
    """What a flight is given: the suite and estimator names, and the sensors and estimator
    (both None for the ideal suite with the full-state estimator: today's flight)."""

    suite: str
    estimator_name: str
    sensors: list | None
    estimator: object | None

    @property
    def ideal(self) -> bool:
        return self.sensors is None

    def to_json(self) -> dict:
        return {"suite": self.suite, "estimator": self.estimator_name}


def sensing_setup(sensors: str | Path | Suite = "ideal", estimator: str | None = None,
                  model=None, controller=None) -> Sensing:
    """The :class:`Sensing` of ``--sensors`` and ``--estimator``.

    ``model`` and ``controller`` are passed to the estimator's factory; the ideal suite with
    its own estimator needs neither and flies without a measurement path.
    """
    suite = sensors if isinstance(sensors, Suite) else get_suite(sensors)
    name = suite.default_estimator() if estimator is None else str(estimator)
    if suite.ideal and name == "full-state":
        return Sensing(suite.name, name, None, None)
    return Sensing(suite.name, name, list(suite.sensors),
                   build_estimator(name, model, suite.sensors, controller))
