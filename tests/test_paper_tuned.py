"""``paper-liftmax`` kinematics and the ``paper-tuned`` controller (the paper's method, tuned)."""

import math
from dataclasses import replace

import numpy as np
import pytest

from mfi.averaging import lift_fit, mean_wrench
from mfi.body import hover_state
from mfi.cache import lift_maximum, resolve_lift_maximum
from mfi.control.linear import discretize_zoh, paper_models
from mfi.control.paper_tuned import (
    LAYOUT,
    TUNED_POLES_S,
    TUNED_ROLL_INVERSE,
    pole_parameters,
    pole_set,
)
from mfi.controllers import _paper_tuned, build_controller
from mfi.errors import MfiInputError
from mfi.experiments.hover import run_hover
from mfi.sim import FlightStatus
from mfi.slots import I_UPS0


@pytest.fixture(scope="module")
def built(model):
    return {inv: _paper_tuned(model, 0.1, None, roll_inverse=inv)
            for inv in ("cubic", "monotone")}


def _lift(model, upsilon, f):
    w = replace(model.preset.wing, rotation_amplitude=upsilon)
    m = replace(model, kinematics="paper", preset=replace(model.preset, wing=w))
    return mean_wrench(m, [0.0, 0.0, 0.0, f])[2]


def test_nominal_amplitude_is_the_lift_maximum(model):
    liftmax = resolve_lift_maximum(replace(model, kinematics="paper-liftmax"))
    ups = liftmax.nominal_rotation_amplitude
    assert liftmax.packed[I_UPS0] == ups
    assert model.packed[I_UPS0] == model.preset.wing.rotation_amplitude  # paper: the preset's
    f0 = lift_fit(model).f0_hz
    best = _lift(model, ups, f0)
    for d in (-1.0, 1.0, -0.1, 0.1):
        assert _lift(model, ups + math.radians(d), f0) < best
    # more lift than at the paper's pi/4 (whose lift is the weight at f0), so a lower f0
    assert best > 1.01 * model.mass * model.g
    assert lift_fit(liftmax).f0_hz < f0
    assert math.radians(46.0) < ups < math.radians(60.0)


def test_an_unresolved_liftmax_model_refuses_to_pack_and_writes_nothing(model, tmp_path,
                                                                        monkeypatch):
    """The model is a value: packing never runs the search nor touches the cache."""
    monkeypatch.setenv("MFI_CACHE_DIR", str(tmp_path))
    bare = replace(model, kinematics="paper-liftmax")
    with pytest.raises(MfiInputError, match="resolve_lift_maximum"):
        bare.packed  # noqa: B018
    assert list(tmp_path.iterdir()) == []
    done = resolve_lift_maximum(bare)
    assert done.lift_maximum_rad == lift_maximum(model).upsilon_rad == done.packed[I_UPS0]
    assert done.key() == bare.key()  # the value follows from the key's fields
    assert resolve_lift_maximum(model) is model  # other families need nothing
    with pytest.raises(MfiInputError, match="lift_maximum_rad"):
        replace(bare, lift_maximum_rad=float("nan"))


def test_lift_maximum_is_found_not_fixed(model):
    """The search follows the model: without the added-mass term the maximum moves."""
    other = replace(model, terms=replace(model.terms, added_mass=False))
    a, b = lift_maximum(model).upsilon_rad, lift_maximum(other).upsilon_rad
    assert abs(a - b) > math.radians(0.5)
    f = lift_fit(other).f0_hz
    assert _lift(other, b + math.radians(1), f) < _lift(other, b, f) > \
        _lift(other, b - math.radians(1), f)


def test_variant_is_eq8_at_its_amplitude_bit_for_bit(model, rng):
    liftmax = resolve_lift_maximum(replace(model, kinematics="paper-liftmax"))
    w = replace(model.preset.wing, rotation_amplitude=liftmax.nominal_rotation_amplitude)
    same = replace(model, preset=replace(model.preset, wing=w))
    for _ in range(3):
        u = np.r_[rng.uniform(-1, 1, 3), rng.uniform(115, 140)]
        np.testing.assert_array_equal(mean_wrench(liftmax, u), mean_wrench(same, u))


def test_roll_map_of_the_variant_is_odd_and_monotone(built):
    from mfi.cache import identified_model

    _, m, _ = built["monotone"]
    ident = identified_model(m)
    g, tau = ident.roll_table[:, 0], ident.roll_table[:, 1]
    assert ident.coupling["roll_map_monotonic"]
    np.testing.assert_allclose(g, -g[::-1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(tau, -tau[::-1], atol=1e-3 * np.abs(tau).max())


@pytest.mark.parametrize("inv", ["cubic", "monotone"])
def test_gains_are_pole_placement_on_the_siso_models(model, built, inv):
    ctl, m, f0 = built[inv]
    T0 = 1.0 / f0
    d, at = ctl.law.data, LAYOUT.at
    flown = {"S1": d[at.K1:at.K1 + 4], "S2": d[at.K2:at.K2 + 4], "S3": d[at.K3:at.K3 + 2],
             "S4": d[at.K4:at.K4 + 2]}
    for name, mdl in paper_models(m.g, m.preset.body.inertia, ctl.rho).items():
        Ad, bd = discretize_zoh(mdl.A, mdl.b, T0)
        eig = np.sort_complex(np.linalg.eigvals(Ad - bd @ flown[name][None, :]))
        want = np.sort_complex(np.exp(np.asarray(TUNED_POLES_S[name]) * T0))
        np.testing.assert_allclose(eig, want, rtol=0, atol=1e-9)
        assert np.all(np.abs(want) < 1)


def test_tuned_design_is_stable_at_the_vertices_of_the_lift_uncertainty(built):
    ctl, _, _ = built[TUNED_ROLL_INVERSE]
    assert set(ctl.design.vertex_poles) == {"S1 dz=-1", "S1 dz=+1", "S2 dz=-1", "S2 dz=+1"}
    for eig in ctl.design.vertex_poles.values():
        assert np.abs(eig).max() < 0.95


def test_pole_parameters_round_trip():
    back = pole_set(pole_parameters(TUNED_POLES_S))
    assert back.keys() == TUNED_POLES_S.keys()
    for loop, poles in TUNED_POLES_S.items():
        assert back[loop] == pytest.approx(poles, rel=1e-12), loop


@pytest.mark.parametrize("inv", ["cubic", "monotone"])
def test_compiled_law_equals_the_numpy_law(built, rng, inv):
    ctl, _, _ = built[inv]
    u, _ = ctl.update(ctl.trim_state, ctl.init())
    np.testing.assert_allclose(u, ctl.trim_params, atol=1e-12)  # at the orbit: its parameters
    for _ in range(50):
        x = hover_state(rng.uniform(-0.05, 0.05, 3), rng.uniform(-1.2, 1.2, 3),
                        rng.uniform(-0.5, 0.5, 3), rng.uniform(-20, 20, 3))
        u, _ = ctl.update(x, ctl.init())
        np.testing.assert_allclose(u, ctl.update_reference(x), rtol=1e-12, atol=1e-12)
        assert np.all(u >= ctl.lo) and np.all(u <= ctl.hi)


def test_heading_frame_errors_rotate_with_yaw(built):
    """The same error seen from another heading asks for the same pitch, roll and lift."""
    from mfi.body import euler_from_quat, quat_from_euler

    ctl, _, _ = built["monotone"]
    x0 = ctl.trim_state.copy()
    x0[0:3] = (0.01, 0.005, 0.002)
    x0[3:6] += (0.02, -0.01, 0.0)
    yaw = 1.0
    c, s = math.cos(yaw), math.sin(yaw)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    x1 = x0.copy()
    x1[0:3], x1[3:6] = Rz @ x0[0:3], Rz @ x0[3:6]
    r, p, _ = euler_from_quat(x0[6:10])
    x1[6:10] = quat_from_euler(r, p, yaw)
    a, b = ctl.torques(x0), ctl.torques(x1)
    np.testing.assert_allclose(b[[0, 1, 3]], a[[0, 1, 3]], rtol=1e-9, atol=1e-15)
    assert abs(a[1]) > 1e-9  # a real pitch demand, not zero on both sides


def test_paper_tuned_recovers_the_papers_scenario_within_90_wingbeats(model):
    ctl, m, f0 = build_controller("paper-tuned", model)
    assert m.kinematics == "paper-liftmax" and ctl.roll_inverse == TUNED_ROLL_INVERSE
    res = run_hover(ctl, m, 200, f0_hz=f0)
    assert res.record.status is FlightStatus.OK
    assert res.metrics.recovered_at_wingbeat is not None
    assert res.metrics.recovered_at_wingbeat <= 90


def test_paper_tuned_refuses_other_kinematics(model):
    with pytest.raises(MfiInputError, match="paper-liftmax"):
        build_controller("paper-tuned", model, kinematics="stroke")
