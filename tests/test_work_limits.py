"""Inputs that set an amount of work or memory are checked before anything is allocated
(:mod:`mfi.limits`): one line naming the option and the limit, exit code 2, nothing written."""

import numpy as np
import pytest

import mfi.limits as limits
from cli_run import run
from mfi.errors import MfiInputError
from mfi.sim.flight import _buffers

GIB = 2.0 ** 30


@pytest.fixture(autouse=True)
def _machine(monkeypatch):
    """A machine of 16 GiB, so that the messages do not depend on the one running the tests."""
    monkeypatch.setattr(limits, "physical_memory_bytes", lambda: 16 * GIB)


def _refused(capsys, tmp_path, *args, out=True):
    extra = ("--out", str(tmp_path / "o")) if out else ()
    code, stdout, stderr = run(capsys, *args, *extra)
    assert code == 2, stderr
    assert stderr.startswith("mfi: error: ") and stderr.count("\n") == 1, stderr
    assert "Traceback" not in stderr and stdout == ""
    assert not (tmp_path / "o").exists()  # nothing written
    return stderr


@pytest.mark.parametrize("wingbeats", ["3000000000", "100000000000000000000", "100000000"])
def test_hover_wingbeats_beyond_memory_are_refused(capsys, tmp_path, wingbeats):
    err = _refused(capsys, tmp_path, "hover", "--wingbeats", wingbeats)
    assert f"--wingbeats {wingbeats} would hold about" in err
    assert "more than 50% of this machine's 16 GiB" in err and "wingbeats per flight fit" in err


def test_sensed_hover_counts_the_samples(capsys, tmp_path):
    # the ideal flight of 5 million wingbeats fits in 8 GiB, the mocap flight does not
    ideal = limits.flight_bytes(5_000_000)
    assert ideal < limits.MEMORY_FRACTION * 16 * GIB
    err = _refused(capsys, tmp_path, "hover", "--sensors", "mocap", "--wingbeats", "5000000")
    assert "--wingbeats 5000000 would hold" in err


@pytest.mark.parametrize("args, words", [
    (("--wingbeats", "100000000"), "--wingbeats 100000000 would hold"),
    (("--flights", "100000", "--wingbeats", "100000"),
     "--flights 100000 and --wingbeats 100000 would hold"),
    (("--flights", "0"), "--flights must be an integer >= 1, got 0"),
    (("--seconds", "inf"), "--seconds must be a finite number of seconds > 0, got inf"),
    (("--seconds", "nan"), "--seconds must be a finite number"),
    (("--seconds", "1e9"), "runs are limited to 6 h"),
])
def test_bench_work_limits(capsys, tmp_path, args, words):
    assert words in _refused(capsys, tmp_path, "bench", *args, out=False)


@pytest.mark.parametrize("args, words", [
    (("--flights", "100000"), "--flights 100000 and --wingbeats 300 would hold"),
    (("--wingbeats", "1000000"), "--flights 100 and --wingbeats 1000000 would hold"),
    (("--flights", "0"), "--flights must be an integer >= 1"),
])
def test_wind_study_work_limits(capsys, tmp_path, args, words):
    assert words in _refused(capsys, tmp_path, "wind", *args)


def test_results_montecarlo_and_basin_work_limits(capsys, tmp_path):
    assert "--wingbeats 100000000 would hold" in _refused(
        capsys, tmp_path, "results", "--wingbeats", "100000000")
    err = _refused(capsys, tmp_path, "montecarlo", "--n", "1000000000")
    assert "--n 1000000000 and --wingbeats 200 would fly 2e+11 wingbeats" in err
    assert "resumable runs are limited to 168 h" in err
    # a chunk is held in memory at once
    assert "with 100000 flights at once" in _refused(
        capsys, tmp_path, "montecarlo", "--n", "100000", "--chunk", "100000", "--wingbeats",
        "20000")
    assert "--chunk must be an integer >= 1, got 0" in _refused(
        capsys, tmp_path, "montecarlo", "--chunk", "0")
    assert "--n 100000000 and --wingbeats 200 would fly" in _refused(
        capsys, tmp_path, "basin", "--n", "100000000")


def test_a_suite_file_sensor_rate_is_bounded(capsys, tmp_path):
    suite = tmp_path / "fast.toml"
    suite.write_text('base = "mocap"\n[[sensor]]\nname = "gyro"\nrate_hz = 1e9\n')
    err = _refused(capsys, tmp_path, "hover", "--sensors", str(suite))
    assert "sensor 'gyro': rate_hz must be a finite number in [0, 100000] Hz" in err
    suite.write_text('base = "mocap"\n[[sensor]]\nname = "gyro"\nrate_hz = 2000.0\n')
    from mfi.sensing.suites import load_suite

    assert {s.name: s.rate_hz for s in load_suite(suite).sensors}["gyro"] == 2000.0


def test_the_record_estimate_covers_the_arrays_of_a_flight():
    N, n = 1000, 64
    held = sum(a.nbytes for a in _buffers(N, n, False))
    assert held <= limits.flight_bytes(N) / limits.RECORD_COPIES * 1.01
    assert limits.flight_bytes(N, [1000.0]) > limits.flight_bytes(N)  # samples count
    assert limits.flight_bytes(N, wind_steps=n) > limits.flight_bytes(N)  # wind tables count


def test_a_long_run_is_announced_and_a_longer_one_refused(capsys):
    warn_wb = int(limits.WARN_RUN_S * limits.COMPILED_WPS) * 2
    s = limits.check_flights(warn_wb, cores=1)
    assert limits.WARN_RUN_S < s < limits.MAX_RUN_S
    err = capsys.readouterr().err
    assert err.startswith(f"mfi: warning: --wingbeats {warn_wb} will take about") and \
        err.count("\n") == 1
    assert limits.check_flights(1000, cores=1) < 1.0
    assert capsys.readouterr().err == ""  # a short run is not announced
    long_wb = int(limits.MAX_RUN_S * limits.PYTHON_WPS) + 1000
    with pytest.raises(MfiInputError, match="runs are limited to 6 h"):
        limits.check_flights(long_wb, python=True)
    # the compiled loop is faster: the same wingbeats are accepted there
    assert limits.check_flights(long_wb, cores=1) < limits.MAX_RUN_S


def test_a_resumable_run_may_run_past_the_limit_with_a_warning_up_to_a_week(capsys):
    """A Monte Carlo keeps its finished parts and continues with --resume: 6 h is no bar."""
    flights = int(2 * limits.MAX_RUN_S * limits.PYTHON_WPS / 200)  # about 12 h, sensed
    with pytest.raises(MfiInputError, match="runs are limited to 6 h"):
        limits.check_flights(200, flights, held=4, python=True)
    capsys.readouterr()
    s = limits.check_flights(200, flights, held=4, python=True, resumable=True)
    assert limits.MAX_RUN_S < s < limits.MAX_RESUMABLE_RUN_S
    assert "--resume continues it" in capsys.readouterr().err
    with pytest.raises(MfiInputError, match="resumable runs are limited to 168 h"):
        limits.check_flights(200, 20 * flights, held=4, python=True, resumable=True)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True, np.float64(3.0)])
def test_counts_are_positive_integers(bad):
    with pytest.raises(MfiInputError, match="--n must be an integer >= 1"):
        limits.check_count("--n", bad)


@pytest.mark.parametrize("args, words", [
    (("--frames-per-wingbeat", "100000"), "--frames-per-wingbeat must be at most 64"),
    (("--frames-per-wingbeat", "0"), "--frames-per-wingbeat must be an integer >= 1"),
    (("--stride", "0"), "--stride must be an integer >= 1"),
    (("--fps", "1e9"), "--fps must be a number in [0.1, 100] frames/s"),
    (("--fps", "1e-300"), "--fps must be a number in [0.1, 100] frames/s"),
])
def test_animate_limits_come_before_the_run_is_read(capsys, tmp_path, args, words):
    # the run does not exist: the limits are checked first
    assert words in _refused(capsys, tmp_path, "animate", str(tmp_path / "no-run"), *args)


def test_compiled_sensed_flights_are_estimated_at_their_own_rate():
    python = limits.check_flights(200, 1000, python=True, cores=2)
    compiled = limits.check_flights(200, 1000, python=True, cores=2, compiled_sensing=True)
    assert python == pytest.approx(200 * 1000 / limits.PYTHON_WPS)
    assert compiled == pytest.approx(200 * 1000 / (2 * limits.COMPILED_SENSED_WPS))


def test_the_mocap_suite_with_its_ekf_is_estimated_as_compiled():
    from mfi.cli.common import _compiled_sensing
    from mfi.sensing.suites import get_suite

    for name in ("mocap", "onboard"):
        assert _compiled_sensing(get_suite(name), "ekf")
        assert not _compiled_sensing(get_suite(name), "complementary")
