"""Sensor models at their own rates, latency, bandwidth, the in-flight sampling, the named
suites and suite files, the recovery criterion without absolute position, and the CLI."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pytest

from cli_run import run
from mfi.body import hover_state
from mfi.controllers import build_controller
from mfi.errors import MfiInputError
from mfi.experiments.hover import EST_COLUMNS, run_hover
from mfi.model import Numerics
from mfi.sensing import (
    Accelerometer,
    Compass,
    FullStateEstimator,
    Haltere,
    IdealStateSensor,
    MotionCapture,
    Ocelli,
    OpticFlow,
    RateGyro,
    Samples,
    Sensor,
    TimeOfFlight,
)
from mfi.sensing.metrics import (
    RECOVERY_SPEED_MMPS,
    estimation_error,
    velocity_recovery_table,
)
from mfi.sensing.suites import EXAMPLE, SUITES, get_suite, load_suite, sensing_setup
from mfi.sim import simulate

RATE = 400.0  # clock of the synthetic runs [Hz]
ROLL, PITCH, H = 0.2, -0.3, 0.25  # attitude [rad] and height above the ground [m] of _state


def _state(t=0.0):
    """A tilted, moving state at height H above the default ground (z = -0.3 m)."""
    return hover_state((0.01, -0.02, -0.3 + H), (ROLL, PITCH, 0.4), (0.1, -0.2, 0.05),
                       (1.0 + 50.0 * t, -2.0, 0.5))


def _run(sensor, n, seed=0, states=None, a_b=None):
    """``n`` samples at ``m / sensor.rate_hz`` (``RATE`` for a rate-0 sensor): (n, size)."""
    rate = sensor.rate_hz or RATE
    rng = np.random.default_rng(seed)
    s = sensor.init(rng)
    out = np.empty((n, sensor.size))
    for m in range(n):
        t = m / rate
        x = _state() if states is None else states(t)
        out[m], s = sensor.measure(t, x, s, rng, np.zeros(3) if a_b is None else a_b)
    return out


def _truth(sensor, x=None, a_b=None):
    z = sensor.expected(_state() if x is None else x, np.zeros(3) if a_b is None else a_b)
    return (1.0 + sensor.scale_error) * z


# --- each sensor: realised bias and noise -------------------------------------------------

def _ground_d():
    return H / (math.cos(ROLL) * math.cos(PITCH))


def test_truth_functions_are_the_documented_equations():
    x = _state()
    oc = Ocelli().expected(x, None)
    np.testing.assert_allclose(oc, [math.sin(ROLL) * math.cos(PITCH), math.sin(PITCH)],
                               atol=1e-12)
    d = TimeOfFlight().expected(x, None)[0]
    assert d == pytest.approx(_ground_d(), rel=1e-12)
    from mfi.body import rotation_matrix

    v_b = rotation_matrix(x[6:10]).T @ x[3:6]
    np.testing.assert_allclose(OpticFlow().expected(x, None),
                               [v_b[0] / d - x[11], v_b[1] / d + x[10]], rtol=1e-12)
    np.testing.assert_array_equal(Accelerometer().expected(x, np.array([1.0, 2.0, 9.0])),
                                  [1.0, 2.0, 9.0])
    assert Compass().expected(x, None)[0] == pytest.approx(0.4, abs=1e-12)
    # the sine's saturation: 120 deg of roll reads like 60 deg
    a = Ocelli().expected(hover_state(attitude_rad=(math.radians(120), 0, 0)), None)
    b = Ocelli().expected(hover_state(attitude_rad=(math.radians(60), 0, 0)), None)
    np.testing.assert_allclose(a, b, atol=1e-12)


@pytest.mark.parametrize("make", [
    lambda: RateGyro(rate_hz=RATE, noise_density=2e-3, bias=(0.1, -0.05, 0.02),
                     scale_error=(0.02, -0.03, 0.1)),
    lambda: Haltere(noise_density=3e-3, bias=(0.05, 0.0, -0.02), bandwidth_hz=math.inf),
    lambda: Accelerometer(rate_hz=RATE, noise_density=0.02, bias=(0.3, -0.2, 0.1)),
    lambda: Ocelli(rate_hz=RATE, noise_sigma=0.02, bias=(0.01, -0.03)),
    lambda: Compass(rate_hz=RATE, noise_sigma=0.02, bias=0.05),
    lambda: OpticFlow(rate_hz=RATE, noise_sigma=0.1, bias=(0.2, -0.1)),
    lambda: TimeOfFlight(rate_hz=RATE, noise_sigma=2e-3, bias=1e-3, noise_density=1e-4),
])
def test_error_mean_and_std_match_the_bias_and_noise(make):
    s, n = make(), 8000
    a_b = np.array([0.5, -1.0, 9.8])
    y = _run(s, n, seed=11, a_b=a_b)
    err = y - _truth(s, a_b=a_b)
    dt = 1.0 / (s.rate_hz or RATE)
    sigma = math.sqrt(s.noise_sigma ** 2 + s.noise_density ** 2 / dt)
    np.testing.assert_allclose(err.mean(0), s.bias, rtol=0, atol=5 * sigma / math.sqrt(n))
    np.testing.assert_allclose(err.std(0), sigma, rtol=0.03)


def test_bias_random_walk_of_a_clocked_sensor_grows_as_density_squared_times_t():
    d, n1, n2, runs = 0.05, 10, 40, 1000
    g = Accelerometer(rate_hz=RATE, bias_walk_density=d)
    w = np.array([_run(g, n2 + 1, seed=i)[[n1, n2]] for i in range(runs)])  # (runs, 2, 3)
    var = (w ** 2).mean(axis=(0, 2))
    np.testing.assert_allclose(var, d ** 2 * np.array([n1, n2]) / RATE, rtol=0.15)


def test_mocap_at_its_frame_rate_has_its_noise():
    m = MotionCapture(rate_hz=RATE, position_sigma_m=2e-4)
    y = _run(m, 5000, seed=3)
    assert (y[:, 0:3] - _state()[0:3]).std() == pytest.approx(2e-4, rel=0.03)
    assert abs((y[:, 0:3] - _state()[0:3]).mean()) < 5 * 2e-4 / math.sqrt(15000)


def test_same_seed_same_samples_other_seed_others():
    for s in (OpticFlow(rate_hz=RATE, noise_sigma=0.1, bias_walk_density=0.1),
              Ocelli(rate_hz=RATE, noise_sigma=0.01), Haltere(noise_density=1e-3)):
        np.testing.assert_array_equal(_run(s, 50, seed=7), _run(s, 50, seed=7))
        assert not np.array_equal(_run(s, 50, seed=7), _run(s, 50, seed=8))


def test_bad_parameters_are_refused():
    for bad in (dict(rate_hz=-1.0), dict(noise_density=float("nan")), dict(latency_s=-1e-3),
                dict(bandwidth_hz=0.0), dict(bias=(1.0, float("inf"), 0.0)),
                dict(scale_error=-1.5), dict(full_scale=0.0)):
        with pytest.raises(MfiInputError):
            RateGyro(**bad)
    with pytest.raises(MfiInputError):
        Ocelli(light_w=(0.0, 0.0, 0.0))
    with pytest.raises(MfiInputError):
        TimeOfFlight(max_tilt_deg=90.0)
    with pytest.raises(MfiInputError):
        MotionCapture(rate_hz=float("nan"))


def test_ground_sensors_have_no_reading_without_the_ground_in_view():
    steep = hover_state((0, 0, 0), (math.radians(70), 0, 0))
    below = hover_state((0, 0, -0.5))
    for s in (TimeOfFlight(), OpticFlow()):
        for x in (steep, below):
            assert np.all(np.isnan(_run(s, 1, states=lambda t, x=x: x)))
    far = TimeOfFlight(max_range_m=0.1)
    assert np.isnan(_run(far, 1)[0, 0])
    assert _run(TimeOfFlight(), 1)[0, 0] == pytest.approx(_ground_d())


# --- latency and bandwidth ----------------------------------------------------------------

def _moving(t):
    x = hover_state((0.01 * t, -0.02, 0.0), (0.3 * t, -0.2 * t, 0.5 * t),
                    (0.1, 0.2 * t, 0.0), (1.0 + 50.0 * t, -20.0 * t, 3.0))
    return x


@pytest.mark.parametrize("make", [
    lambda L: RateGyro(rate_hz=RATE, latency_s=L),
    lambda L: Ocelli(rate_hz=RATE, latency_s=L),
    lambda L: Compass(rate_hz=RATE, latency_s=L),
    lambda L: OpticFlow(rate_hz=RATE, latency_s=L),
    lambda L: MotionCapture(rate_hz=RATE, latency_s=L),
])
def test_latency_delays_the_signal_by_exactly_the_configured_time(make):
    k, n = 3, 40
    now, late = _run(make(0.0), n, states=_moving), _run(make(k / RATE), n, states=_moving)
    np.testing.assert_array_equal(late[k:], now[:-k])
    np.testing.assert_array_equal(late[:k], np.broadcast_to(now[0], (k, now.shape[1])))


def test_latency_between_samples_interpolates_the_inputs():
    # omega is linear in t: a latency of half an interval reads omega(t - L) exactly
    g = RateGyro(rate_hz=RATE, latency_s=0.5 / RATE)
    y = _run(g, 20, states=_moving)
    t = np.arange(20) / RATE
    np.testing.assert_allclose(y[1:, 0], 1.0 + 50.0 * (t[1:] - 0.5 / RATE), rtol=1e-12)


def test_bandwidth_is_a_first_order_low_pass():
    fc = 20.0
    g = RateGyro(rate_hz=RATE, bandwidth_hz=fc)
    step = _run(g, 200, states=lambda t: hover_state(omega_b_radps=(0.0 if t == 0 else 1.0,
                                                                      0.0, 0.0)))[:, 0]
    m = np.arange(200)
    np.testing.assert_allclose(step, 1.0 - np.exp(-2 * math.pi * fc * m / RATE), atol=1e-12)


# --- the flight loop at sensor rates ------------------------------------------------------

@pytest.fixture(scope="module")
def lqr(model):
    ctl, m, _ = build_controller("lqr", model)
    return ctl, replace(m, numerics=Numerics(steps_per_wingbeat=16, span_stations=4))


class _Recorder:
    """An estimator that keeps what it was handed and passes the state sensor through."""

    name = "recorder"

    def __init__(self):
        self.calls = []

    def init(self):
        return None

    def update(self, t_s, y, u_prev, e):
        self.calls.append((t_s, {k: (v.t_s.copy(), v.y.copy()) for k, v in y.items()}))
        return y["state"].latest(), e


def test_samples_come_at_the_sensors_clock_in_half_open_wingbeat_intervals(lqr):
    ctl, m = lqr
    est = _Recorder()
    rate = 1000.0
    rec = simulate(m, hover_state((0.002, 0, 0)), controller=ctl, n_wingbeats=12,
                   sensors=[IdealStateSensor(), RateGyro(rate_hz=rate)], estimator=est,
                   record_within=True)
    g = rec.measurements["gyro"]
    M = len(g.t_s)
    np.testing.assert_array_equal(g.t_s, np.arange(M) / rate)
    assert g.t_s[-1] <= rec.t_s[11] < (M) / rate  # every sample up to the last estimate
    for j, (t, y) in enumerate(est.calls):
        assert t == rec.t_s[j]
        ts = y["gyro"][0]
        lo = -np.inf if j == 0 else rec.t_s[j - 1]
        assert np.all((ts > lo) & (ts <= t))
        np.testing.assert_array_equal(y["state"][0], [t])  # rate 0: one, at the boundary
    assert est.calls[0][1]["gyro"][0].tolist() == [0.0]
    np.testing.assert_array_equal(rec.measurements["state"].y, rec.states[:-1])


def test_within_wingbeat_samples_interpolate_the_step_boundaries(lqr):
    ctl, m = lqr
    rate = 3000.0
    sens = [IdealStateSensor(), IdealStateSensor(name="fast", rate_hz=rate),
            Accelerometer(rate_hz=rate)]
    rec = simulate(m, hover_state((0.002, 0, 0), (0.1, 0, 0)), controller=ctl, n_wingbeats=6,
                   sensors=sens, estimator=FullStateEstimator(), record_within=True)
    fast, acc = rec.measurements["fast"], rec.measurements["accel"]
    mass = m.preset.body.mass
    for t, y, a in zip(fast.t_s[1:], fast.y[1:], acc.y[1:], strict=True):
        j = int(np.searchsorted(rec.t_s, t) - 1)  # wingbeat j holds (t_j, t_j+1]
        tf, xf, wf = rec.t_fine_s[j], rec.states_fine[j], rec.wrench_fine[j]
        x = np.array([np.interp(t, tf, xf[:, i]) for i in range(13)])
        x[6:10] /= np.linalg.norm(x[6:10])
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-12)
        f = np.array([np.interp(t, tf, wf[:, i]) for i in range(3)])
        np.testing.assert_allclose(a, f / mass, rtol=1e-9, atol=1e-9)
    np.testing.assert_array_equal(acc.y[0], 0.0)  # before the first wingbeat: wings still


def test_accelerometer_reads_the_aerodynamic_force_without_gravity(lqr):
    ctl, m = lqr
    n = m.numerics.steps_per_wingbeat
    rec = simulate(m, hover_state(), controller=ctl, n_wingbeats=30,
                   sensors=[IdealStateSensor(), Accelerometer(rate_hz=20000.0)],
                   estimator=FullStateEstimator(), record_within=True)
    a = rec.measurements["accel"]
    mass = m.preset.body.mass
    for j in range(10, 29):  # the mean over a wingbeat is the wingbeat's mean force / mass
        sel = (a.t_s > rec.t_s[j]) & (a.t_s <= rec.t_s[j + 1])
        mean = np.trapezoid(a.y[sel], a.t_s[sel], axis=0) / (a.t_s[sel][-1] - a.t_s[sel][0])
        np.testing.assert_allclose(mean, rec.mean_wrench_b[j, :3] / mass,
                                   rtol=0, atol=0.02 * 9.81 + 5.0 / n)
    z = a.y[a.t_s > rec.t_s[10], 2].mean()
    assert z == pytest.approx(m.preset.environment.g, rel=0.05)  # hover: lift = weight


def test_latency_in_flight_is_the_earlier_sample(lqr):
    ctl, m = lqr
    rate = 2000.0
    rec = simulate(m, hover_state((0.002, 0, 0), (0.2, 0, 0)), controller=ctl, n_wingbeats=8,
                   sensors=[IdealStateSensor(), RateGyro(rate_hz=rate),
                            RateGyro(name="late", rate_hz=rate, latency_s=5 / rate)],
                   estimator=FullStateEstimator())
    now, late = rec.measurements["gyro"].y, rec.measurements["late"].y
    np.testing.assert_array_equal(late[5:], now[:-5])


def test_same_seed_same_flight_other_seed_other_flight(lqr):
    ctl, m = lqr
    sens = list(get_suite("mocap").sensors) + [IdealStateSensor()]

    def fly(seed):
        return simulate(m, hover_state((0.003, 0, 0)), controller=ctl, n_wingbeats=6,
                        sensors=sens, estimator=FullStateEstimator(), seed=seed)

    a, b, c = fly(1), fly(1), fly(2)
    for k in ("mocap", "gyro"):
        np.testing.assert_array_equal(a.measurements[k].y, b.measurements[k].y)
        assert not np.array_equal(a.measurements[k].y, c.measurements[k].y)
    np.testing.assert_array_equal(fly((1, 4, 2)).measurements["gyro"].y,
                                  fly((1, 4, 2)).measurements["gyro"].y)


def test_ideal_suite_is_todays_flight_bit_for_bit(lqr):
    ctl, m = lqr
    s = sensing_setup("ideal", None, m, ctl)
    assert s.sensors is None and s.estimator is None and s.estimator_name == "full-state"
    plain = run_hover(ctl, m, 15)
    ideal = run_hover(ctl, m, 15, sensing=s, seed=3)
    np.testing.assert_array_equal(ideal.record.states, plain.record.states)
    assert ideal.sensing is None and ideal.record.estimates is None
    # the true state through the Python loop's measurement path: the same flight too
    sensed = simulate(m, plain.record.states[0], controller=ctl, n_wingbeats=15,
                      sensors=list(get_suite("ideal").sensors), estimator=FullStateEstimator())
    np.testing.assert_array_equal(sensed.states, plain.record.states)


def test_seed_must_be_non_negative_integers(lqr):
    ctl, m = lqr
    for bad in (-1, 1.5, (1, -2), ()):
        with pytest.raises(MfiInputError, match="seed"):
            simulate(m, hover_state(), controller=ctl, n_wingbeats=1,
                     sensors=[IdealStateSensor()], estimator=FullStateEstimator(), seed=bad)
    with pytest.raises(MfiInputError, match="rate_hz"):
        simulate(m, hover_state(), controller=ctl, n_wingbeats=1,
                 sensors=[replace(IdealStateSensor(), rate_hz=-1.0)],
                 estimator=FullStateEstimator())


# --- suites, files, metrics ---------------------------------------------------------------

def test_named_suites_and_the_example_file():
    assert list(SUITES) == ["ideal", "mocap", "onboard"]
    for name in SUITES:
        s = get_suite(name)
        assert all(isinstance(x, Sensor) for x in s.sensors)
    onboard = {type(x) for x in get_suite("onboard").sensors}
    assert onboard == {Haltere, Ocelli, Compass, OpticFlow, TimeOfFlight}
    ex = load_suite(EXAMPLE)
    assert [type(x) for x in ex.sensors] == [MotionCapture, RateGyro, Accelerometer]
    assert ex.sensors[0].latency_s == 0.005 and ex.estimator == "mocap-gyro"
    assert get_suite("mocap").with_noise(3.0).sensors[0].position_sigma_m == pytest.approx(3e-4)
    assert {x.latency_s for x in get_suite("onboard").with_latency(2e-3).sensors} == {2e-3}


def test_suite_file_with_a_base(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('base = "onboard"\n[[sensor]]\nname = "tof"\nnoise_sigma = 0.01\n'
                 '[[sensor]]\ntype = "accelerometer"\nrate_hz = 500.0\n')
    s = load_suite(f)
    tof = [x for x in s.sensors if x.name == "tof"][0]
    assert tof.noise_sigma == 0.01 and tof.rate_hz == 50.0  # the rest from the base
    assert s.sensors[-1].name == "accel" and s.estimator == "ekf"


@pytest.mark.parametrize("text, needle", [
    ('[[sensor]]\ntype = "gyro"\nrate_hz = -5.0\n', "rate_hz"),
    ('[[sensor]]\ntype = "gyro"\nnoise_density = nan\n', "noise_density"),
    ('[[sensor]]\ntype = "sonar"\n', "unknown sensor type"),
    ('[[sensor]]\ntype = "gyro"\nrate = 5.0\n', "unknown parameter"),
    ('[[sensor]]\ntype = "gyro"\n[[sensor]]\ntype = "gyro"\n', "unique"),
    ('base = "nowhere"\n', "unknown base"),
    ('estimator = "ekf"\n', "no sensor"),
    ('[[sensor]\n', "not valid TOML"),
])
def test_bad_suite_files_exit_2_with_one_line(capsys, tmp_path, text, needle):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "out"
    code, so, err = run(capsys, "hover", "--wingbeats", "2", "--sensors", str(f),
                        "--out", str(out))
    assert code == 2 and so == "" and err.count("\n") == 1 and needle in err, err
    assert not out.exists()


@pytest.mark.parametrize("args, needle", [
    (("--sensors", "sonar"), "unknown sensor suite"),
    (("--sensors", "mocap", "--estimator", "magic"), "unknown estimator"),
    (("--sensors", "missing.toml"), "not found"),
])
def test_bad_sensing_options_exit_2(capsys, tmp_path, args, needle):
    for command in ("hover", "montecarlo"):
        out = tmp_path / command
        code, so, err = run(capsys, command, "--wingbeats", "2", *args, "--out", str(out))
        assert code == 2 and err.count("\n") == 1 and needle in err, err
        assert not out.exists()


def test_estimation_error_per_group():
    X = np.tile(hover_state(), (3, 1))
    E = X.copy()
    E[:, 0] += [0.001, 0.0, 0.002]
    E[1, 3:6] = (0.3, 0.4, 0.0)
    E[2, 6:10] = hover_state(attitude_rad=(0.0, 0.0, math.radians(10)))[6:10]
    E[0, 12] = -2.0
    err = estimation_error(np.vstack([X, X[-1]]), E)
    assert err["position_mm"]["worst"] == pytest.approx(2.0)
    assert err["position_mm"]["rms"] == pytest.approx(math.sqrt(5 / 3))
    assert err["velocity_mps"]["worst"] == pytest.approx(0.5)
    assert err["attitude_deg"]["worst"] == pytest.approx(10.0)
    assert err["rate_radps"]["rms"] == pytest.approx(2 / math.sqrt(3))


def test_velocity_recovery_criterion():
    K, dt = 60, 1 / 130
    t = np.arange(K + 1) * dt
    X = np.tile(hover_state(), (3, K + 1, 1))
    X[0, :, 0] = 0.5 * RECOVERY_SPEED_MMPS * 1e-3 * t  # drifts slowly: recovered
    X[1, :, 1] = 2.0 * RECOVERY_SPEED_MMPS * 1e-3 * t  # too fast: not
    X[2, :20] = hover_state(attitude_rad=(0.2, 0, 0))  # tilted first: recovered at 20
    tab = velocity_recovery_table(X, np.tile(t, (3, 1)))
    assert tab["recovered_at"].tolist() == [0, -1, 20]
    assert tab["drift_mmps"][0] == pytest.approx(0.5 * RECOVERY_SPEED_MMPS)
    assert velocity_recovery_table(X, np.tile(t, (3, 1)),
                                   np.array([False, True, True]))["recovered_at"][0] == -1


# --- the command line ---------------------------------------------------------------------

def test_hover_csv_is_unchanged_with_ideal_and_gains_estimates_with_a_suite(capsys, tmp_path):
    a, b, c = (tmp_path / k for k in "abc")
    assert run(capsys, "hover", "--wingbeats", "12", "--out", str(a))[0] == 0
    code, out, _ = run(capsys, "hover", "--wingbeats", "12", "--sensors", "ideal",
                       "--out", str(b), "--json")
    assert code == 0 and json.loads(out)["sensing"]["suite"] == "ideal"
    assert (a / "hover.csv").read_bytes() == (b / "hover.csv").read_bytes()
    assert "est_" not in (a / "hover.csv").read_text().splitlines()[0]
    code, out, _ = run(capsys, "hover", "--wingbeats", "12", "--sensors", str(EXAMPLE),
                       "--seed", "4", "--out", str(c), "--json")
    assert code == 0
    rep = json.loads(out)["sensing"]
    assert rep["suite"] == "mocap-slow-imu" and rep["estimator"] == "mocap-gyro"
    assert set(rep["estimation_error"]) == {"position_mm", "velocity_mps", "attitude_deg",
                                            "rate_radps"}
    lines = (c / "hover.csv").read_text().splitlines()
    head = lines[0].split(",")
    assert head[-13:] == list(EST_COLUMNS)
    assert head[:-13] == (a / "hover.csv").read_text().splitlines()[0].split(",")
    assert lines[-1].endswith("," * 13)  # no estimate at the final boundary


def test_montecarlo_with_a_suite_records_it_and_resume_refuses_a_change(capsys, tmp_path):
    out = tmp_path / "mc"
    base = ["montecarlo", "--n", "2", "--chunk", "1", "--wingbeats", "4", "--out", str(out),
            "--sensors", "mocap", "--estimator", "mocap-gyro"]
    code, so, _ = run(capsys, *base, "--json")
    assert code == 0
    assert json.loads(so)["sensing"] == {"suite": "mocap", "estimator": "mocap-gyro",
                                         "recovery_criterion": "position-attitude"}
    manifest = json.loads((out / "run.json").read_text())
    assert manifest["sensors"] == "mocap" and manifest["estimator"] == "mocap-gyro"
    code, _, err = run(capsys, *base[:-1], "full-state", "--resume")
    assert code == 2 and "estimator" in err
    code, _, err = run(capsys, *base[:-4], "--resume")  # back to the true state: a change
    assert code == 2 and "sensors" in err
    assert run(capsys, *base, "--resume")[0] == 0


def test_montecarlo_ideal_manifest_is_as_before(tmp_path):
    from mfi.experiments.montecarlo import MonteCarloSpec, _manifest, _sensing_summary

    man = _manifest(MonteCarloSpec(n=1, seed=0))
    assert "sensors" not in man and "estimator" not in man
    assert MonteCarloSpec(n=1, seed=0, sensors="mocap").estimator in ("ekf", "mocap-gyro")
    onboard = MonteCarloSpec(n=1, seed=0, sensors="onboard")
    assert _sensing_summary(onboard) == {"suite": "onboard", "estimator": onboard.estimator,
                                         "recovery_criterion": "attitude-velocity"}
    assert len(_manifest(onboard)["sensor_values"]) == 5


def test_samples_named_tuple():
    s = Samples(np.array([0.1, 0.2]), np.array([[1.0], [2.0]]))
    assert s.latest().tolist() == [2.0]
    with pytest.raises(MfiInputError, match="no sample"):
        Samples(np.empty(0), np.empty((0, 1))).latest()


def test_montecarlo_with_sensors_on_local_workers_is_the_same_run(tmp_path):
    """Sensed flights on two spawned processes (each chunk split into parts) write the same
    flights, byte for byte, as one process flying them in order; the default is one worker
    for a run too small to share (at least 4 flights a worker) and for a run without sensors."""
    from mfi.experiments.montecarlo import MonteCarloSpec, default_workers, run_montecarlo

    spec = MonteCarloSpec(n=6, seed=3, chunk=4, wingbeats=3, sensors="mocap",
                          estimator="mocap-gyro")
    run_montecarlo(spec, tmp_path / "one", workers=1)
    run_montecarlo(spec, tmp_path / "two", workers=2)
    one = (tmp_path / "one" / "flights.csv").read_bytes()
    assert one == (tmp_path / "two" / "flights.csv").read_bytes()
    assert len(one.splitlines()) == 7
    assert default_workers(spec, 6) == 1
    assert default_workers(MonteCarloSpec(n=400, seed=0), 400) == 1
    with pytest.raises(MfiInputError, match="--workers"):
        run_montecarlo(spec, tmp_path / "bad", workers=-1)
