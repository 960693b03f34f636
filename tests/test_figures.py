"""The figures say what they show (issue 23, item 12): hover.png names the disturbance and the
sensors and breaks angle wraps, authority.png draws no rounding noise and has units, wind.png
keeps its legends off the data and does not join directions, basin.png keeps coinciding series
visible."""

from types import SimpleNamespace

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from mfi import plotting
from mfi.body import hover_state


def _close(fig):
    """A figure of mfi.plotting is not pyplot's: none is left open, nothing to close."""
    assert isinstance(fig.canvas, FigureCanvasAgg) and not plt.get_fignums()


def test_break_wraps_puts_a_gap_at_each_wrap_only():
    t = np.arange(6.0)
    y = np.array([170.0, 178.0, -176.0, -170.0, -160.0, -150.0])
    tt, yy = plotting.break_wraps(t, y)
    assert np.isnan(yy).sum() == 1 and np.isnan(yy[2]) and np.isnan(tt[2])
    assert np.array_equal(yy[~np.isnan(yy)], y)
    same_t, same_y = plotting.break_wraps(t, np.linspace(-170, 170, 6))  # no wrap: no gap
    assert not np.isnan(same_y).any() and len(same_t) == 6


def _hover_result(n=40):
    yaw = np.linspace(0.0, 2 * np.pi, n)  # one whole turn: wraps once at 180 deg
    states = np.array([hover_state(np.zeros(3), np.array([0.0, 0.0, a])) for a in yaw])
    rec = SimpleNamespace(states=states, t_s=np.arange(n) * 8e-3, wingbeats=n - 1,
                          params=np.tile([0.0, 0.0, 0.0, 130.0], (n - 1, 1)))
    met = SimpleNamespace(recovered_at_wingbeat=None)
    return SimpleNamespace(record=rec, roll_parameterization="stroke", metrics=met,
                           controller="lqr", status="ok", sensing=None,
                           lean={"lean_deg": 18.2})


def test_hover_figure_names_disturbance_and_sensors_and_breaks_wraps():
    meta = {"disturbance": {"wind_mps": [1.0, 0.0, 0.0], "gust": None, "turbulence": None,
                            "raindrops": [], "rain": None, "seed": 0},
            "sensing": {"suite": "mocap", "estimator": "ekf"}}
    fig = plotting.hover_figure(_hover_result(), meta)
    title = fig._suptitle.get_text()
    assert "steady wind (1, 0, 0) m/s" in title and "sensors mocap, estimator ekf" in title
    assert "leans 18.2 deg" in title
    yaw = next(ln for ln in fig.axes[1].get_lines() if ln.get_label() == "yaw")
    y = np.asarray(yaw.get_ydata(), dtype=float)
    assert np.isnan(y).sum() == 1 and np.nanmax(np.abs(np.diff(y))) < 180
    _close(fig)
    fig = plotting.hover_figure(_hover_result(), {"disturbance": None, "sensing": None})
    assert "disturbance still air" in fig._suptitle.get_text()
    assert "sensors ideal" in fig._suptitle.get_text()
    _close(fig)


def _authority():
    """A stroke-family sweep whose phi0 sweep changes the lift by rounding noise only."""
    x = np.linspace(-1.0, 1.0, 21)
    sweeps = {}
    for k, name in enumerate(("phi0", "dPhi", "kappa")):
        rows = np.zeros((len(x), 10))
        rows[:, k] = x * (0.26 if k < 2 else 1.0)
        rows[:, 6] = 1.0 + (3e-16 * np.sin(7 * x) if name == "phi0" else -0.03 * x ** 2)
        rows[:, 8] = 1.7e-6 * x if name == "phi0" else 0.0
        rows[:, 9] = 1e-20 * x  # noise on yaw everywhere
        sweeps[name] = rows
    return SimpleNamespace(kinematics="stroke", params=("phi0", "dPhi", "kappa", "f"),
                           sweeps=sweeps, neutral_wrench=np.array([0, 0, 1.0, 0, 0, 0]),
                           weight_N=1.0, f0_hz=129.7)


def test_authority_figure_draws_noise_as_zero_on_a_physical_scale_with_units():
    fig = plotting.authority_figure(_authority())
    main = [a for a in fig.axes if a.get_xlabel()]
    twins = [a for a in fig.axes if not a.get_xlabel()]
    assert [a.get_xlabel() for a in main] == ["phi0 [rad]", "dPhi [rad]",
                                              "kappa (dimensionless)"]
    lift = twins[0].get_lines()[0].get_ydata()
    assert np.all(lift == 0.0)  # 3e-14 % of weight: noise, drawn as zero
    lo, hi = twins[0].get_ylim()
    assert hi - lo >= 2 * 0.5 - 1e-12  # not a 1e-14 axis
    yaw = [ln for ln in main[0].get_lines() if ln.get_label() == "yaw torque"][0]
    assert np.all(yaw.get_ydata() == 0.0)
    styles = {ln.get_linestyle() for ln in main[0].get_lines()}
    assert len(styles) == 3  # coinciding torques stay visible
    _close(fig)


def _wind_study():
    held = dict(zip(["0°", "45°", "up"], [2.0, 1.0, 0.5], strict=True))
    rows = []
    for c, name in enumerate(("lqr (stroke)", "lqr (antisymmetric)")):
        rows.append({"configuration": name, "wind_held_mps": held,
                     "gusts": [{"axis": a, "amplitude_mps": amp, "duration_s": d,
                                "peak_excursion_mm": 1.0 + amp}
                               for a in ("x", "-z") for amp in (0.5, 1.0) for d in (0.02, 0.1)],
                     "turbulence": [{"sigma_mps": s, "rms_position_mm_mean": 1.0 + s + c}
                                    for s in (0.1, 0.3)]})
    return {"config": {"gust_axes": ("x", "-z"), "gust_durations_s": (0.02, 0.1),
                       "top_mps": 2.0}, "results": rows}


def test_wind_figure_legends_off_the_data_directions_unjoined_labels_everywhere():
    fig = plotting.wind_figure(_wind_study())
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        assert ax.get_xlabel() and ax.get_ylabel()
        box = ax.get_legend().get_window_extent(renderer)
        assert box.y1 <= ax.get_window_extent(renderer).y0  # below the panel
    held = [ln for ln in fig.axes[0].get_lines() if ln.get_label().startswith("lqr")]
    assert len(held) == 2 and all(ln.get_linestyle() == "None" for ln in held)
    # the same values in both configurations: shifted apart, different markers
    x0, x1 = (np.asarray(ln.get_xdata()) for ln in held)
    assert np.all(x0 != x1) and held[0].get_marker() != held[1].get_marker()
    _close(fig)


def test_basin_study_series_with_equal_rates_stay_apart():
    runs = [{"label": lab, "moving": mv, "rate_by_bin": [1.0, 1.0, 1.0],
             "success_rate": 1.0} for lab in ("lqr", "large-basin", "paper-tuned")
            for mv in (False, True)]
    result = {"edges_deg": [0, 60, 120, 180], "runs": runs,
              "config": {"n": 10, "seed": 1, "max_position_mm": 40, "max_speed_mps": 0.3,
                         "max_rate_radps": 20, "wingbeats": 200}}
    fig = plotting.basin_study_figure(result)
    lines = fig.axes[0].get_lines()
    assert len(lines) == 3
    xs = [tuple(ln.get_xdata()) for ln in lines]
    assert len(set(xs)) == 3  # not drawn on top of each other
    assert len({ln.get_marker() for ln in lines}) == 3
    assert len({str(ln.get_linestyle()) for ln in lines}) == 3
    assert fig.axes[0].get_ylabel() == "recovered within 200 wingbeats [%]"
    _close(fig)


@pytest.mark.parametrize("dist,text", [
    (None, "still air"),
    ({"gust": {"axis": "x", "amplitude_mps": 1.0, "start_s": 0.05, "duration_s": 0.1},
      "raindrops": [[0.1, 4e-6, 0, 0, -6.5]] * 2}, "gust x 1 m/s at 0.05 s for 0.1 s, 2 raindrops"),
    ({"turbulence": {"sigma_mps": 0.3, "length_m": 0.02},
      "rain": {"rate_per_s": 100, "mass_kg": 4e-6, "speed_mps": 6.5}},
     "turbulence sigma 0.3 m/s, L 0.02 m, rain 100 drops/s"),
])
def test_disturbance_phrases(dist, text):
    assert plotting._disturbance_text(dist) == text
