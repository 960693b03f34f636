"""The one flight loop: controller protocol, compiled and Python paths, disturbances, sensing."""

from dataclasses import replace

import numpy as np
import pytest

from mfi.aero.reference import wingbeat_reference
from mfi.body import hover_state
from mfi.control.protocol import compiled_law
from mfi.control.schedule import Schedule
from mfi.controllers import CONTROLLERS, build_controller
from mfi.disturbances import Impulse, SteadyWind
from mfi.disturbances.wind import WindBase
from mfi.errors import MfiInputError
from mfi.model import AeroTerms, Numerics
from mfi.sensing import FullStateEstimator, IdealStateSensor, NoisyStateSensor
from mfi.sim import FlightStatus, simulate, simulate_batch

X0 = hover_state((0.015, 0.04, -0.02), np.radians((30.0, -45.0, 60.0)))


@pytest.fixture(scope="module")
def built(model):
    return {name: build_controller(name, model)[:2] for name in CONTROLLERS}


def test_controller_on_the_wrong_kinematics_is_refused(model, built):
    ctl, m = built["lqr"]
    assert m.kinematics == "stroke" and model.kinematics == "paper"
    with pytest.raises(MfiInputError, match="built for the 'stroke' kinematics"):
        simulate(model, X0, controller=ctl, n_wingbeats=2)
    with pytest.raises(MfiInputError, match="kinematics"):
        simulate_batch(model, X0[None], controller=ctl, n_wingbeats=2)


@pytest.mark.parametrize("name", CONTROLLERS)
def test_every_controller_flies_the_same_through_every_path(built, name):
    ctl, m = built[name]
    m = replace(m, numerics=Numerics(steps_per_wingbeat=16, span_stations=4))
    starts = np.stack([X0, hover_state((0.0, 0.01, 0.0), (0.1, 0.2, -0.3))])
    compiled = simulate(m, starts[0], controller=ctl, n_wingbeats=12)
    python = simulate(m, starts[0], controller=ctl, n_wingbeats=12, use_compiled=False)
    # the scalar batch kernel: bit for bit the single flight
    batch = simulate_batch(m, starts, controller=ctl, n_wingbeats=12, lanes=False)
    serial = simulate_batch(m, starts, controller=ctl, n_wingbeats=12, parallel=False,
                            lanes=False)
    for rec in (python, batch.flight(0), serial.flight(0)):
        np.testing.assert_array_equal(rec.states, compiled.states)
        np.testing.assert_array_equal(rec.params, compiled.params)
        np.testing.assert_array_equal(rec.t_s, compiled.t_s)
        assert rec.status is compiled.status is FlightStatus.OK
    np.testing.assert_array_equal(batch.states, serial.states)
    second = simulate(m, starts[1], controller=ctl, n_wingbeats=12)
    np.testing.assert_array_equal(batch.flight(1).states, second.states)
    # the default, the lane kernel: the same flights to rounding, the same on one thread
    lanes = simulate_batch(m, starts, controller=ctl, n_wingbeats=12)
    one_thread = simulate_batch(m, starts, controller=ctl, n_wingbeats=12, parallel=False)
    np.testing.assert_array_equal(lanes.states, one_thread.states)
    for b, rec in enumerate((compiled, second)):
        _close(lanes.flight(b), rec)


def test_compiled_paper_law_equals_the_numpy_law(built, rng):
    for name in ("paper", "paper-monotone", "paper-stroke"):
        ctl, _ = built[name]
        for _ in range(50):
            x = hover_state(rng.uniform(-0.05, 0.05, 3), rng.uniform(-1.2, 1.2, 3),
                            rng.uniform(-0.5, 0.5, 3), rng.uniform(-20, 20, 3))
            u, _ = ctl.update(x, ctl.init())
            np.testing.assert_allclose(u, ctl.update_reference(x), rtol=1e-12, atol=1e-12)


def test_an_open_loop_schedule_is_a_controller(model, rng):
    U = np.column_stack([rng.uniform(-1, 1, (5, 3)), rng.uniform(120, 140, 5)])
    a = simulate(model, X0, U)
    b = simulate(model, X0, controller=Schedule(U), n_wingbeats=5)
    np.testing.assert_array_equal(a.states, b.states)
    # past the end of its rows a schedule gives NaN, which stops the flight with a status
    c = simulate(model, X0, controller=Schedule(U), n_wingbeats=7)
    assert c.status is FlightStatus.INVALID_PARAMS and c.wingbeats == 5
    with pytest.raises(MfiInputError, match="row 1"):
        Schedule(np.array([[0, 0, 0, 130.0], [0, 0, 0, -1.0]]))


def _close(rec, want, rel=1e-11):
    """``rec`` flies ``want``'s flight to rounding: the same wingbeats and status, every state
    component within ``rel`` of that component's largest magnitude over the flight (the lane
    kernel's arithmetic is rearranged, so it is not bit for bit; issue 20 asks 1e-9)."""
    assert rec.wingbeats == want.wingbeats and rec.status is want.status
    a, b = rec.states, want.states
    scale = np.abs(b).max(axis=0)
    assert np.all(np.abs(a - b) <= rel * scale), np.abs(a - b).max(axis=0) / scale
    np.testing.assert_allclose(rec.t_s, want.t_s, rtol=rel, atol=0.0)


def _fast(model):
    return replace(model, numerics=Numerics(steps_per_wingbeat=16, span_stations=4))


def test_zero_disturbance_changes_nothing(model, rng):
    m = _fast(model)
    U = np.column_stack([rng.uniform(-1, 1, (4, 3)), rng.uniform(120, 140, 4)])
    still = simulate(m, X0, U, record_within=True)
    zero = simulate(m, X0, U, record_within=True, wind=SteadyWind((0.0, 0.0, 0.0)),
                    impulses=[Impulse(0.01, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))])
    np.testing.assert_array_equal(zero.states, still.states)
    np.testing.assert_array_equal(zero.wrench_fine, still.wrench_fine)


def test_constant_wind_input_equals_model_wind(model, rng):
    m = _fast(model)
    U = np.column_stack([rng.uniform(-1, 1, (4, 3)), rng.uniform(120, 140, 4)])
    v = (0.4, -0.2, 0.1)
    by_model = simulate(replace(m, wind_w=v), X0, U)
    by_input = simulate(m, X0, U, wind=SteadyWind(v))
    np.testing.assert_array_equal(by_input.states, by_model.states)
    assert not np.array_equal(by_input.states, simulate(m, X0, U).states)


class Ramp(WindBase):
    """Wind growing linearly in time along x: exact under the kernel's linear interpolation."""

    def __init__(self, rate):
        self.rate = rate

    def velocity_w(self, t_s, p_w):
        t = np.asarray(t_s, dtype=float)
        return np.column_stack([self.rate * t, 0.0 * t, 0.5 * self.rate * t])


def test_time_varying_wind_matches_the_reference_path(model):
    m = replace(model, numerics=Numerics(steps_per_wingbeat=16, span_stations=8))
    U = np.array([[0.2, -0.1, 0.3, 128.0], [0.0, 0.4, -0.2, 132.0], [0.1, 0.1, 0.0, 130.0]])
    wind = Ramp(40.0)  # 0.9 m/s after three wingbeats
    rec = simulate(m, X0, U, wind=wind)
    x, t = X0, 0.0
    for k, u in enumerate(U):
        x, _ = wingbeat_reference(x, u, m.packed, m.span, 16,
                                  wind=lambda s: wind.velocity_w([s], None)[0], t_start=t)
        t += 1.0 / u[3]
        np.testing.assert_allclose(rec.states[k + 1], x, rtol=1e-9, atol=1e-12)
    assert rec.t_s[-1] == pytest.approx(t, rel=1e-15)
    # the wind must matter: the same flight in still air ends elsewhere
    assert np.abs(simulate(m, X0, U).states[-1, 3:6] - rec.states[-1, 3:6]).max() > 1e-3


def test_position_dependent_wind_is_sampled_where_the_body_is(model):
    m = _fast(model)

    class Shear(WindBase):
        position_dependent = True

        def velocity_w(self, t_s, p_w):
            return np.column_stack([20.0 * p_w[:, 2], 0 * p_w[:, 2], 0 * p_w[:, 2]])

    U = np.tile([0.0, 0.0, 0.0, 130.0], (3, 1))
    low = simulate(m, hover_state((0, 0, -0.02)), U, wind=Shear())
    ref = simulate(replace(m, wind_w=(-0.4, 0.0, 0.0)), hover_state((0, 0, -0.02)), U)
    # the body stays within a fraction of a mm of z = -20 mm, where the shear blows -0.4 m/s
    np.testing.assert_allclose(low.states[:, 3:6], ref.states[:, 3:6], atol=2e-4)


def test_an_impulse_changes_momentum_by_exactly_the_impulse(model):
    m = replace(_fast(model), terms=AeroTerms(False, False, False))  # gravity only
    mass, inertia = m.mass, m.preset.body.inertia
    J, L = np.array([2e-6, -1e-6, 3e-6]), np.array([1e-11, -2e-11, 5e-12])
    U = np.tile([0.0, 0.0, 0.0, 125.0], (4, 1))
    x0 = hover_state(attitude_rad=(0.3, -0.2, 0.5))
    free = simulate(m, x0, U)
    kicked = simulate(m, x0, U, impulses=[Impulse(1.5 / 125.0, J, L)])  # mid-flight
    np.testing.assert_allclose(mass * (kicked.states[-1, 3:6] - free.states[-1, 3:6]), J,
                               rtol=1e-12, atol=1e-20)
    # angular momentum in W is conserved in torque-free motion: after the kick it is R L
    from mfi.body import rotation_matrix

    for row in kicked.states[2:]:
        H_w = rotation_matrix(row[6:10]) @ (inertia * row[10:13])
        np.testing.assert_allclose(H_w, rotation_matrix(x0[6:10]) @ L, rtol=1e-7, atol=1e-20)
    np.testing.assert_array_equal(kicked.states[:2], free.states[:2])  # nothing before it


def test_batch_disturbances_per_flight_equal_single_flights(model):
    m = _fast(model)
    U = np.tile([0.1, -0.1, 0.2, 129.0], (2, 3, 1))
    winds = [Ramp(20.0), SteadyWind((0.3, 0.0, 0.0))]
    imps = [[], [Impulse(0.01, (1e-6, 0, 0))]]
    batch = simulate_batch(m, np.stack([X0, X0]), U, wind=winds, impulses=imps, lanes=False)
    lanes = simulate_batch(m, np.stack([X0, X0]), U, wind=winds, impulses=imps)
    for b in range(2):
        one = simulate(m, X0, U[b], wind=winds[b], impulses=imps[b])
        np.testing.assert_array_equal(batch.flight(b).states, one.states)
        _close(lanes.flight(b), one)


def test_estimator_of_the_true_state_flies_exactly_as_without_one(built):
    ctl, m = built["lqr"]
    m = _fast(m)
    plain = simulate(m, X0, controller=ctl, n_wingbeats=10)
    sensed = simulate(m, X0, controller=ctl, n_wingbeats=10, sensors=[IdealStateSensor()],
                      estimator=FullStateEstimator())
    np.testing.assert_array_equal(sensed.states, plain.states)
    np.testing.assert_array_equal(sensed.estimates, plain.states[:-1])
    np.testing.assert_array_equal(sensed.measurements["state"].y, plain.states[:-1])
    np.testing.assert_array_equal(sensed.measurements["state"].t_s, plain.t_s[:-1])


def test_noisy_sensor_changes_the_flight_reproducibly(built):
    ctl, m = built["lqr"]
    m = _fast(m)
    sigma = np.r_[[1e-4] * 3, [1e-3] * 3, [1e-3] * 4, [0.1] * 3]

    def fly(seed):
        return simulate(m, X0, controller=ctl, n_wingbeats=6, sensors=[NoisyStateSensor(sigma)],
                        estimator=FullStateEstimator(), seed=seed)

    a, b, c = fly(1), fly(1), fly(2)
    np.testing.assert_array_equal(a.states, b.states)
    assert not np.array_equal(a.states, c.states)
    err = a.measurements["state"].y[:, :3] - a.states[:-1, :3]
    assert 0 < np.abs(err).max() < 6e-4


def test_noisy_sensor_realises_its_standard_deviation(rng):
    sigma = np.linspace(0.01, 0.13, 13)
    s = NoisyStateSensor(sigma)
    x = hover_state()
    x[6:10] = 0.5  # a unit quaternion, so renormalising changes it only at second order
    y = np.array([s.measure(0.0, x, None, rng)[0] for _ in range(20000)])
    np.testing.assert_allclose((y - x)[:, :6].std(axis=0), sigma[:6], rtol=0.03)
    np.testing.assert_allclose((y - x)[:, 10:].std(axis=0), sigma[10:], rtol=0.03)
    assert np.all(np.abs((y - x)[:, :6].mean(axis=0)) < 4 * sigma[:6] / np.sqrt(20000))


def test_measurement_path_needs_both_parts(model):
    with pytest.raises(MfiInputError, match="both sensors and an estimator"):
        simulate(model, X0, np.tile([0, 0, 0, 130.0], (1, 1)), sensors=[IdealStateSensor()])
    with pytest.raises(MfiInputError, match="needs a sensor named 'state'"):
        simulate(model, X0, np.tile([0, 0, 0, 130.0], (1, 1)),
                 sensors=[IdealStateSensor(name="imu")], estimator=FullStateEstimator())


def _kill(m, t_s):
    """An impulse at ``t_s`` that throws the vehicle faster than the envelope allows."""
    return Impulse(t_s, (12.0 * m.mass, 0.0, 0.0))


def _same_flight(a, b):
    for f in ("t_s", "states", "params", "mean_wrench_b", "states_fine", "wrench_fine"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f), err_msg=f)
    assert a.status is b.status and a.status_detail == b.status_detail


@pytest.mark.parametrize("name", ["lqr", "large-basin"])
def test_a_compiled_flight_in_parts_equals_the_flight_in_one_call(built, name):
    ctl, m = built[name]
    m = _fast(m)
    law = compiled_law(ctl)
    assert law.c0.size > 0  # a law with memory, carried from part to part
    f = 1.0 / 130.0  # about one wingbeat [s]
    imps = [Impulse(3.5 * f, (2e-7, 0.0, -1e-7), (0.0, 2e-12, 0.0)),
            Impulse(9.2 * f, (-1e-7, 1e-7, 0.0))]
    kw = {"controller": ctl, "n_wingbeats": 30, "wind": Ramp(5.0), "impulses": imps,
          "record_within": True}
    one = simulate(m, X0, part_wingbeats=30, **kw)
    assert one.status is FlightStatus.OK and one.wingbeats == 30
    for part in (1, 4, 7, 1024):
        _same_flight(simulate(m, X0, part_wingbeats=part, **kw), one)
    # what is carried must matter: the wind and the impulses change the flight
    plain = simulate(m, X0, controller=ctl, n_wingbeats=30)
    assert np.abs(plain.states[-1] - one.states[-1]).max() > 1e-6
    # a flight that ends early, inside a part, ends at the same wingbeat with the same status
    ends = {**kw, "impulses": [*imps, _kill(m, 13.5 * f)]}
    short = simulate(m, X0, part_wingbeats=30, **ends)
    assert short.status is FlightStatus.TOO_FAST and 10 < short.wingbeats < 16
    for part in (1, 4, 5):
        _same_flight(simulate(m, X0, part_wingbeats=part, **ends), short)


@pytest.mark.parametrize("lanes", [False, True])
def test_a_batch_in_any_parts_is_the_same_batch(built, lanes):
    ctl, m = built["large-basin"]
    m = _fast(m)
    f = 1.0 / 130.0  # about one wingbeat [s]
    X0s = np.stack([X0, X0, hover_state((0.0, 0.01, 0.0), (0.1, 0.2, -0.3)),
                    hover_state((2.0, 0.0, 0.0))])  # the last starts outside the envelope
    winds = [Ramp(5.0), SteadyWind((0.3, 0.0, 0.0)), None, None]
    imps = [[Impulse(2.5 * f, (1e-7, 0.0, 0.0))], [_kill(m, 6.5 * f)], [], []]
    N = 20
    ref = None
    for part in (1, 3, N, None):
        rec = simulate_batch(m, X0s, controller=ctl, n_wingbeats=N, wind=winds,
                             impulses=imps, part_wingbeats=part, lanes=lanes)
        if ref is None:
            ref = rec  # one wingbeat per part, against which the other divisions are compared
        for field in ("t_s", "states", "params", "mean_wrench_b", "wingbeats"):
            np.testing.assert_array_equal(getattr(rec, field), getattr(ref, field))
        assert rec.status == ref.status
    assert [s.name for s in ref.status] == ["OK", "TOO_FAST", "OK", "TOO_FAR"]
    assert 3 < ref.wingbeats[1] < 9 and ref.wingbeats[3] == 0
    for b in range(3):
        one = simulate(m, X0s[b], controller=ctl, n_wingbeats=N, wind=winds[b],
                       impulses=imps[b], part_wingbeats=2)
        if lanes:
            _close(ref.flight(b), one)
        else:
            np.testing.assert_array_equal(ref.flight(b).states, one.states)


@pytest.mark.parametrize("lanes", [False, True])
def test_a_large_batch_in_groups_of_flights_equals_the_batch_in_one_group(built, monkeypatch,
                                                                          lanes):
    """More flights than PART_FLIGHT_WINGBEATS x threads fly in groups, one after the other
    (here groups of one or two flights): the same bits as all flights together."""
    import mfi.sim.flight as flight

    ctl, m = built["lqr"]
    m = _fast(m)
    f = 1.0 / 130.0
    X0s = np.stack([X0, hover_state((0.0, 0.01, 0.0), (0.1, 0.2, -0.3)), X0,
                    hover_state((2.0, 0.0, 0.0)), hover_state((0.0, 0.0, 0.01))])
    winds = [SteadyWind((0.3, 0.0, 0.0)), None, Ramp(5.0), None, None]
    imps = [[], [Impulse(2.5 * f, (1e-7, 0.0, 0.0))], [_kill(m, 6.5 * f)], [], []]
    kw = dict(controller=ctl, n_wingbeats=12, wind=winds, impulses=imps, lanes=lanes)
    together = simulate_batch(m, X0s, **kw)
    monkeypatch.setattr(flight, "PART_FLIGHT_WINGBEATS", 1)
    for parallel in (True, False):
        grouped = simulate_batch(m, X0s, parallel=parallel, **kw)
        for field in ("t_s", "states", "params", "mean_wrench_b", "wingbeats"):
            np.testing.assert_array_equal(getattr(grouped, field), getattr(together, field))
        assert grouped.status == together.status
    assert [s.name for s in together.status] == ["OK", "OK", "TOO_FAST", "TOO_FAR", "OK"]


def test_part_wingbeats_must_be_a_positive_integer(built):
    ctl, m = built["lqr"]
    for bad in (0, -3, 2.5, True):
        with pytest.raises(MfiInputError, match="part_wingbeats"):
            simulate(m, X0, controller=ctl, n_wingbeats=2, part_wingbeats=bad)
        with pytest.raises(MfiInputError, match="part_wingbeats"):
            simulate_batch(m, X0[None], controller=ctl, n_wingbeats=2, part_wingbeats=bad)
