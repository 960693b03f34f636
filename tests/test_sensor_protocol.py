"""Sensors declare what they measure; estimators and suites read the declarations, never a type.

A new sensor is one class and one registry line: here a barometric altimeter defined in this
file, registered, read from a suite file, flown with motion capture under the EKF (which uses
it: with it the altitude estimate is ten times closer to the truth), and refused in one
line by the complementary filter, which cannot read it.
"""

import ast
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import mfi.sensing
from mfi.errors import MfiInputError
from mfi.sensing.channel import ChainSensor
from mfi.sensing.complementary import ComplementaryFilter
from mfi.sensing.ekf import channels_of
from mfi.sensing.estimators import ESTIMATORS, EstimatorSpec, build_estimator, fitting
from mfi.sensing.metrics import absolute_position
from mfi.sensing.onboard import Ocelli
from mfi.sensing.protocol import LAYOUTS, QUANTITIES, Sensor
from mfi.sensing.sensor_types import SENSOR_TYPES
from mfi.sensing.sensors import MotionCapture, RateGyro
from mfi.sensing.suites import SUITES, get_suite
from mfi.slots import POS0

F_HZ = 129.67


@dataclass(frozen=True)
class Barometer(ChainSensor):
    """The height z [m] with the error chain's noise (a pressure altimeter)."""

    name: str = "baro"
    size = 1
    measures = frozenset({"altitude"})

    def expected(self, x, a_b):
        return np.array([float(np.asarray(x)[POS0 + 2])])


@pytest.fixture
def baro_registered(monkeypatch):
    """``SENSOR_TYPES.add("baro", Barometer, ...)``, the one line, undone after the test."""
    monkeypatch.setattr(SENSOR_TYPES, "_entries", dict(SENSOR_TYPES._entries))
    SENSOR_TYPES.add("baro", Barometer, "barometric altimeter: the height z [m]")


def _sensor_classes() -> set[str]:
    return {cls.__name__ for cls in SENSOR_TYPES.values()} | {"ChainSensor"}


def test_no_module_dispatches_on_a_sensor_type():
    """No ``isinstance(s, RateGyro)`` (or any registered sensor class) anywhere in the
    package: what a sensor can do is read from its declarations."""
    root = Path(mfi.sensing.__file__).resolve().parent.parent
    names = _sensor_classes()
    found = []
    for path in root.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "isinstance"
                    and len(node.args) == 2):
                used = {n.id for n in ast.walk(node.args[1]) if isinstance(n, ast.Name)}
                if used & names:
                    found.append(f"{path.name}:{node.lineno}")
    assert found == []


@pytest.mark.parametrize("name", SENSOR_TYPES.names())
def test_every_registered_sensor_declares_what_it_measures(name):
    """Each type's defaults are a Sensor with known quantities and layout, an expected value of
    its size and a white noise of the size its layout reads."""
    s = SENSOR_TYPES[name]()
    assert isinstance(s, Sensor)
    assert s.measures and s.measures <= QUANTITIES.keys()
    assert s.layout in LAYOUTS
    x = np.r_[0.01, -0.02, 0.05, 0.1, 0.0, -0.1, 1.0, 0.0, 0.0, 0.0, 0.3, -0.2, 0.1]
    z = np.asarray(s.expected(x, np.array([0.0, 0.0, 9.81])))
    assert z.shape == (s.size,)
    width = {"state": 12, "pose": 6}.get(s.layout, s.size)
    assert np.shape(s.white_sigma(1e-3)) == (width,)


def test_the_noiseless_sample_is_the_expected_value():
    """``expected`` is what the error chain samples: an ideal barometer reads z exactly."""
    b = Barometer(rate_hz=100.0)
    x = np.zeros(13)
    x[POS0 + 2], x[6] = 0.123, 1.0
    y, _ = b.measure(0.0, x, b.init(np.random.default_rng(0)), np.random.default_rng(0))
    assert y.tolist() == b.expected(x, np.zeros(3)).tolist() == [0.123]


def test_absolute_position_and_fitting_read_the_declarations(baro_registered):
    """A suite of a barometer and a gyro has no absolute position; the EKF fits it, the
    mocap-gyro estimator (which needs a pose) and the complementary filter (which cannot read
    an ``expected`` layout) do not, and each refusal names what is missing or refused."""
    sensors = [RateGyro(rate_hz=1000.0), Barometer(rate_hz=100.0)]
    assert not absolute_position(sensors)
    assert absolute_position([MotionCapture(), *sensors])
    assert fitting(sensors) == ["ekf"]
    with pytest.raises(MfiInputError, match="needs a sensor of type MotionCapture") as e:
        build_estimator("mocap-gyro", None, sensors, None)
    assert "['ekf']" in str(e.value) and "\n" not in str(e.value)
    with pytest.raises(MfiInputError, match="cannot use sensor 'baro'") as e:
        build_estimator("complementary", None, sensors, None)
    assert "remove the sensor" in str(e.value) and "\n" not in str(e.value)


def test_the_complementary_filter_refuses_what_it_cannot_read():
    """Ocelli under a light that is not straight up read only through their expected value:
    the complementary filter says so in one line instead of ignoring them (it did)."""
    sensors = [RateGyro(rate_hz=1000.0), Ocelli(light_w=(0.3, 0.0, 1.0))]
    with pytest.raises(MfiInputError, match="cannot use sensor 'ocelli'") as e:
        ComplementaryFilter.build(None, channels_of(sensors, F_HZ))
    assert "--estimator ekf" in str(e.value) and "\n" not in str(e.value)
    assert "complementary" not in fitting(sensors) and "ekf" in fitting(sensors)
    up = [RateGyro(rate_hz=1000.0), Ocelli()]  # straight up: the tilt layout it reads
    assert ComplementaryFilter.build(None, channels_of(up, F_HZ)).channels[1].name == "ocelli"


def test_a_sensor_without_declarations_is_one_line_not_a_traceback():
    class Bare:
        name, size, rate_hz = "bare", 1, 0.0

    for call in (lambda: build_estimator("ekf", None, [Bare()], None),
                 lambda: channels_of([Bare()], F_HZ)):
        with pytest.raises(MfiInputError, match="'bare' .* does not declare measures, layout, "
                                                "expected, white_sigma") as e:
            call()
        assert "\n" not in str(e.value)


def test_the_registries_are_the_help():
    """Every suite and estimator the registries hold is named in the help, with its summary."""
    from mfi.cli.common import EstimatorOpt, SensorsOpt

    helps = [a.__metadata__[0].help for a in (SensorsOpt, EstimatorOpt)]
    for reg, text in zip((SUITES, ESTIMATORS), helps, strict=True):
        for e in reg.entries():
            assert f"{e.name}" in text and e.summary in text
    assert all(isinstance(v, EstimatorSpec) for v in ESTIMATORS.values())


def _fly(model, sensors, n=12, seed=1):
    from mfi.controllers import build_controller
    from mfi.sim import simulate

    ctl, m, _ = build_controller("lqr", model)
    est = build_estimator("ekf", m, sensors, ctl)
    x0 = ctl.trim_state.copy()
    x0[POS0 + 2] += 0.002
    rec = simulate(m, x0, controller=ctl, n_wingbeats=n, sensors=sensors, estimator=est,
                   seed=seed)
    return rec, est


def test_a_new_sensor_in_one_class_and_one_line_is_used_by_the_ekf(model, baro_registered,
                                                                   tmp_path):
    """The barometer from a suite file (``type = "baro"``) next to motion capture whose
    position is 3 mm noisy: the EKF reads it through its expected value, and the altitude
    estimate is ten times closer to the truth than on the same flight without it."""
    f = tmp_path / "baro.toml"
    f.write_text('base = "mocap"\nestimator = "ekf"\n[[sensor]]\ntype = "baro"\n'
                 'rate_hz = 200.0\nnoise_sigma = 1e-4\n[[sensor]]\nname = "mocap"\n'
                 'position_sigma_m = 3e-3\n')
    suite = get_suite(str(f))
    assert [type(s).__name__ for s in suite.sensors] == ["MotionCapture", "RateGyro",
                                                         "Barometer"]
    assert suite.default_estimator() == "ekf"
    errors = {}
    for label, sensors in (("with", list(suite.sensors)), ("without", list(suite.sensors[:2]))):
        rec, est = _fly(model, sensors)
        if label == "with":
            assert [c.kind for c in est.channels] == ["pose", "body_rate", "reading"]
            assert len(rec.measurements["baro"].t_s) >= 200.0 * float(rec.t_s[-1]) - 1.0
        z = rec.states[:len(rec.estimates), POS0 + 2]
        zh = rec.estimates[:, POS0 + 2]
        errors[label] = float(np.sqrt(np.mean((zh[3:] - z[3:]) ** 2)))
    assert math.isfinite(errors["with"]) and errors["with"] < 2e-4
    assert errors["with"] < 0.1 * errors["without"]
