"""The wind study (mfi wind): the bisection, and a tiny configuration end to end."""

import json

import numpy as np
import pytest

from mfi.experiments.wind import (
    WIND_DIRECTIONS,
    WindStudyConfig,
    bisect_threshold,
    run_wind_study,
    tables,
    write_wind_study,
)


def test_bisection_finds_a_known_threshold_on_a_toy_predicate():
    truth = np.array([0.0, 0.37, 1.234, 1.9, 2.5])  # 2.5: held at the top
    calls = []

    def holds(v):
        calls.append(v.copy())
        return v <= truth

    got = bisect_threshold(holds, len(truth), top=2.0, tol=0.01)
    assert np.all(got <= np.minimum(truth, 2.0)) and np.all(np.minimum(truth, 2.0) - got <= 0.01)
    assert got[-1] == 2.0 and got[0] == 0.0
    np.testing.assert_array_equal(calls[0], np.full(5, 2.0))  # the top is tried first
    assert len(calls) == 1 + int(np.ceil(np.log2(2.0 / 0.01)))


def test_a_tiny_study_runs_and_is_well_formed(tmp_path):
    cfg = WindStudyConfig(configurations=(("lqr", "stroke"),), directions=("0°", "down"),
                          top_mps=0.4, tol_mps=0.2, wingbeats=30, gust_axes=("x",),
                          gust_amplitudes_mps=(0.5,), gust_durations_s=(0.02,),
                          gust_start_s=0.02, sigmas_mps=(0.1,), flights=2, drop_t_s=0.02)
    study = run_wind_study(cfg)
    json.dumps(study)  # JSON-ready
    (row,) = study["results"]
    assert row["configuration"] == "lqr (stroke)" and 120 < row["f0_hz"] < 140
    assert set(row["wind_held_mps"]) == {"0°", "down"}
    assert all(v in (0.0, 0.2, 0.4) for v in row["wind_held_mps"].values())
    (g,) = row["gusts"]
    assert g["survived"] and 0 < g["peak_excursion_mm"] < 20
    (t,) = row["turbulence"]
    assert 0.0 <= t["success_rate"] <= 1.0 and t["flights"] == 2 and t["advection_mps"] == 0.5
    drops = {d["drop"]: d for d in row["raindrop"]}
    assert drops["vertical"]["delta_v_mps"] == pytest.approx(4.19e-6 * 6.49 / 1e-4, rel=2e-3)
    assert drops["vertical"]["peak_excursion_mm"] > 0
    files = write_wind_study(study, tmp_path)
    assert json.loads((tmp_path / "wind.json").read_text())["results"][0]["f0_hz"] == \
        row["f0_hz"]
    assert (tmp_path / "wind.png").read_bytes()[:4] == b"\x89PNG"
    assert "| lqr (stroke) |" in tables(study) and set(files) == {"json", "tables", "figure"}
    assert set(WIND_DIRECTIONS) >= {"0°", "45°", "315°", "up", "down"}


def test_cli_wind_bad_arguments_exit_2(capsys, tmp_path):
    from mfi.cli import main

    for args in (["--flights", "0"], ["--seed", "-2"], ["--preset", "nope"]):
        with pytest.raises(SystemExit) as e:
            main(["wind", "--out", str(tmp_path / "w"), *args])
        err = capsys.readouterr().err
        assert e.value.code == 2 and err.count("\n") == 1 and not (tmp_path / "w").exists()


def test_cli_wind_names_an_unknown_family_in_one_line(capsys, tmp_path):
    from cli_run import run

    code, out, err = run(capsys, "wind", "--kinematics", "nope", "--out", str(tmp_path / "w"))
    assert code == 2 and out == "" and err.count("\n") == 1 and "nope" in err
    assert not (tmp_path / "w").exists()
