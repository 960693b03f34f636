"""The command line: JSON contracts, files written, one-line errors with exit code 2."""

import json
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from typer.main import get_command

import mfi
from cli_run import run
from mfi.cli import _check_attitude, _identify_lines, app

REF = Path(__file__).resolve().parents[1] / "src" / "mfi" / "presets" / "mfi.toml"


def test_forces_json_and_files(capsys, tmp_path):
    code, out, _ = run(capsys, "forces", "--out", str(tmp_path), "--json")
    assert code == 0
    obj = json.loads(out)
    assert set(obj) >= {"preset", "preset_parameters", "f_hz", "mean_force_b_N",
                        "mean_torque_b_Nm", "lift_constant_N_per_Hz2", "f0_hz"}
    assert set(obj["preset_parameters"]) == {
        "mass_kg", "wing_length_m", "mean_chord_m", "rotation_axis_chord_fraction", "hinge_m",
        "inertia_kgm2", "stroke_amplitude_rad", "rho_air_kgm3", "g_mps2"}
    assert 120 < obj["f0_hz"] < 140
    a, m, g = obj["lift_constant_N_per_Hz2"], 1e-4, 9.81
    assert obj["f0_hz"] == pytest.approx((m * g / a) ** 0.5)
    assert obj["mean_force_b_N"][2] == pytest.approx(m * g, rel=1e-6)  # at f0: lift = weight
    rows = (tmp_path / "forces.csv").read_text().splitlines()
    assert rows[0].startswith("t_s,fx_N,fy_N,fz_N") and len(rows) == 602
    assert (tmp_path / "forces.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args,needle", [
    (["forces", "--preset", "nope"], "unknown preset"),
    (["forces", "--preset", "/no/such/file.toml"], "does not exist"),
    (["forces", "--bogus"], "mfi forces has no option --bogus"),
    (["forces", "--f-hz", "abc"], "--f-hz"),
    (["forces", "--f-hz", "-3"], "--f-hz must be a positive finite frequency"),
    (["forces", "--f-hz", "inf"], "--f-hz must be a positive finite frequency"),
    (["forces", "--f-hz", "nan"], "--f-hz must be a positive finite frequency"),
    (["forces", "--f-hz", "-inf"], "--f-hz must be a positive finite frequency"),
    (["identify", "--seed", "-1"], "--seed must be a non-negative integer"),
    (["nosuchcommand"], "No such command"),
])
def test_bad_arguments_exit_2_with_one_line(capsys, args, needle):
    code, out, err = run(capsys, *args)
    assert code == 2
    assert needle in err and err.count("\n") == 1 and out == ""


def test_bad_preset_file_through_console_script(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("name = 'x'\n[body]\nmass = { value = 1.0, unit = 'kg' }\n")
    p = subprocess.run([sys.executable, "-m", "mfi.cli", "forces", "--preset", str(bad), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and str(bad) in p.stderr and "Traceback" not in p.stderr
    assert not Path(tmp_path / "o").exists()


def test_identify_json_contract(capsys, tmp_path, monkeypatch):
    monkeypatch.setenv("MFI_CACHE_DIR", str(tmp_path / "cache"))
    code, out, _ = run(capsys, "identify", "--out", str(tmp_path / "id"), "--json")
    assert code == 0
    obj = json.loads(out)
    assert obj["roll_parameterization"] == "paper"
    assert set(obj["torque_map"]) == {"a11", "a12", "a21", "a22", "c", "r2", "delta_max_Nm"}
    assert set(obj["torque_map"]["r2"]) == {"roll", "pitch", "yaw"}
    samples = obj["roll_torque_samples"]
    assert [s[0] for s in samples] == pytest.approx([-1 + 0.1 * k for k in range(21)])
    assert set(obj["fig6_nrmse"]) == {"roll", "pitch", "yaw"}
    for name in ("fig4.png", "fig5.png", "fig6.png", "identified.json"):
        assert (tmp_path / "id" / name).stat().st_size > 0
    code, _, err = run(capsys, "identify", "--roll-parameterization", "wobble")
    assert code == 2 and "unknown kinematics" in err


HOVER_COLUMNS = ("wingbeat,t_s,x_m,y_m,z_m,vx_mps,vy_mps,vz_mps,qw,qx,qy,qz,wx_radps,wy_radps,"
                 "wz_radps,roll_rad,pitch_rad,yaw_rad,phi0,dPhi,kappa,f_hz,wind_x_mps,wind_y_mps,"
                 "wind_z_mps")


def test_hover_csv_columns_and_json(capsys, tmp_path):
    code, out, _ = run(capsys, "hover", "--wingbeats", "30", "--position-mm", "2,-3,1",
                       "--attitude-deg", "5,-5,10", "--out", str(tmp_path), "--json")
    assert code == 0
    obj = json.loads(out)
    assert set(obj) >= {"controller", "preset", "preset_parameters", "kinematics",
                        "wingbeats", "f0_hz", "recovered_at_wingbeat", "recovered_at_s",
                        "final_position_error_mm", "final_attitude_error_deg",
                        "chatter_position_mm", "chatter_attitude_deg", "status", "csv", "figure"}
    assert obj["controller"] == "lqr" and obj["status"] == "ok" and obj["wingbeats"] == 30
    lines = (tmp_path / "hover.csv").read_text().splitlines()
    assert lines[0] == HOVER_COLUMNS
    assert len(lines) == 32
    first = lines[1].split(",")
    assert float(first[2]) == pytest.approx(2e-3) and float(first[17]) == pytest.approx(
        np.radians(10.0))
    assert lines[-1].split(",")[18:] == ["", "", "", "", "0.0", "0.0", "0.0"]  # no parameters
    # after the last boundary; still air
    assert (tmp_path / "hover.png").stat().st_size > 0


@pytest.mark.parametrize("args,needle", [
    (["hover", "--controller", "pid"], "unknown controller"),
    (["hover", "--position-mm", "1,2"], "--position-mm needs three"),
    (["hover", "--position-mm", "1,2"], "e.g. --position-mm 15,40,-20;"),
    (["hover", "--attitude-deg", "a,b,c"], "--attitude-deg needs three"),
    (["hover", "--attitude-deg", "a,b,c"], "e.g. --attitude-deg 30,-45,60;"),
    (["hover", "--attitude-deg", "0,0,nan"], "e.g. --attitude-deg 30,-45,60;"),
    (["hover", "--wingbeats", "0"], "--wingbeats must be at least 1"),
    (["hover", "--attitude-deg", "181,0,0"], "roll and yaw must lie in (-180, 180] deg"),
    (["hover", "--attitude-deg", "-180,0,0"], "roll and yaw must lie in (-180, 180] deg"),
    (["hover", "--attitude-deg", "0,0,360"], "roll and yaw must lie in (-180, 180] deg"),
    (["hover", "--attitude-deg", "0,90.5,0"], "pitch in [-90, 90] deg"),
    (["hover", "--attitude-deg", "0,-91,0"], "pitch in [-90, 90] deg"),
])
def test_hover_bad_arguments(capsys, args, needle):
    code, _, err = run(capsys, *args)
    assert code == 2 and needle in err and err.count("\n") == 1


@pytest.mark.parametrize("att", [(180.0, 0.0, 0.0), (0.0, 90.0, 180.0), (-179.9, -90.0, -179.9),
                                 (30.0, -45.0, 60.0)])
def test_attitude_range_includes_its_closed_ends(att):
    _check_attitude(att)  # no error


def test_console_script_errors_are_one_line_without_traceback(tmp_path):
    for args in (["identify", "--seed", "-1"], ["forces", "--f-hz", "inf"]):
        p = subprocess.run([sys.executable, "-m", "mfi.cli", *args, "--out", str(tmp_path / "o")],
                           capture_output=True, text=True)
        assert p.returncode == 2, p.stderr
        assert p.stderr.startswith("mfi: error: ") and p.stderr.count("\n") == 1
        assert "Traceback" not in p.stderr and p.stdout == ""
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("kind", ["file", "folder"])
def test_mfi_in_current_directory_does_not_shadow_the_preset(capsys, tmp_path, monkeypatch, kind):
    monkeypatch.chdir(tmp_path)
    if kind == "file":
        (tmp_path / "mfi").write_text("not a preset\n")
    else:
        (tmp_path / "mfi").mkdir()
    code, out, err = run(capsys, "forces", "--out", "o", "--json")
    assert code == 0, err
    assert json.loads(out)["preset"] == "mfi" and err == ""
    code, out, err = run(capsys, "forces", "--preset", "./mfi", "--out", "p")
    assert code == 2 and out == "" and err.count("\n") == 1 and "./mfi" in err
    if kind == "file":
        assert "not valid TOML" in err
    else:
        assert "is a directory, not a TOML file" in err
    assert not (tmp_path / "p").exists()


COMMANDS_WITH_OUT = ("forces", "identify", "hover", "montecarlo", "results", "validate",
                     "wind", "animate", "mintime", "basin", "agility", "track")


def test_empty_out_list_covers_every_command_with_out():
    with_out = {name for name, cmd in get_command(app).commands.items()
                if any(p.name == "out" for p in cmd.params)}
    assert with_out == set(COMMANDS_WITH_OUT)


@pytest.mark.parametrize("command", COMMANDS_WITH_OUT)
@pytest.mark.parametrize("form", ["separate", "equals"])
def test_empty_out_is_rejected(capsys, tmp_path, monkeypatch, command, form):
    monkeypatch.chdir(tmp_path)
    args = ["--out", ""] if form == "separate" else ["--out="]
    code, out, err = run(capsys, command, *args)
    assert code == 2 and out == ""
    assert err.startswith("mfi: error: ") and err.count("\n") == 1
    assert "'--out'" in err and "must not be empty" in err
    assert list(tmp_path.iterdir()) == []  # nothing written into the current directory


def test_implausible_preset_warns_once_on_stderr_and_json_stays_clean(capsys, tmp_path):
    heavy = tmp_path / "heavy.toml"
    heavy.write_text(REF.read_text().replace("value = 1.0e-4", "value = 10.0"))
    code, out, err = run(capsys, "forces", "--preset", str(heavy), "--out", str(tmp_path / "o"),
                         "--json")
    assert code == 0
    assert json.loads(out)["preset_parameters"]["mass_kg"] == 10.0
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("mfi: warning: ")
    assert "body.mass = 10 kg" in lines[0] and str(heavy) in lines[0]
    code, out, err = run(capsys, "forces", "--out", str(tmp_path / "o"), "--json")
    assert code == 0 and err == ""  # the reference preset is plausible


def test_unknown_command_message_has_no_stray_period(capsys):
    code, out, err = run(capsys, "fly")
    assert code == 2 and out == ""
    assert err == "mfi: error: No such command 'fly'; see 'mfi --help'\n"


def test_version(capsys):
    code, out, err = run(capsys, "--version")
    assert code == 0 and err == ""
    assert out == f"mfi {mfi.__version__}\n" == "mfi 0.1.0\n"


def test_hover_that_stops_before_the_first_wingbeat_writes_its_figure_quietly(capsys, tmp_path):
    # 0.01 mm inside the flight envelope (a start outside it is refused): the first wingbeat
    # leaves it, and the flight stops with no wingbeat completed
    code, out, err = run(capsys, "hover", "--position-mm", "999.99,0,0", "--wingbeats", "1",
                         "--out", str(tmp_path), "--json")
    assert code == 0 and err == ""  # no matplotlib warning about an empty legend
    obj = json.loads(out)
    assert obj["status"].startswith("diverged") and obj["recovered_at_wingbeat"] is None
    assert (tmp_path / "hover.png").read_bytes()[:4] == b"\x89PNG"
    assert len((tmp_path / "hover.csv").read_text().splitlines()) == 2  # header, initial state


def test_identify_text_output_signs_units_and_nrmse():
    tm = SimpleNamespace(a11=-7.78e-08, a12=-7.78049e-08, a21=1.2345e-07, a22=-1.2345e-07,
                         c=-3.4567e-06, r2={"roll": 0.91, "pitch": 0.999, "yaw": 0.9995})
    ident = SimpleNamespace(torque_map=tm, f0_hz=129.67, lift_constant=5.8348e-08,
                            coupling={"roll_map_monotonic": False})
    val = SimpleNamespace(nrmse={"yaw": 0.78912345678, "roll": 0.1234567890123,
                                 "pitch": 0.4561234567})
    lines = _identify_lines(ident, val, {"fig4": "a/fig4.png", "json": "a/identified.json"})
    text = "\n".join(lines)
    assert "+ -" not in text
    assert "yaw   = -7.78e-08 alpha_r - 7.78e-08 alpha_l" in text
    assert "pitch = 1.23e-07 alpha_r - 1.23e-07 alpha_l" in text
    assert "roll  = -3.46e-06 gamma^3" in text
    assert "[N m]" in text
    assert "Fig. 6 NRMSE: roll 0.123, pitch 0.456, yaw 0.789" in lines
    assert lines[-1] == "wrote a/fig4.png, a/identified.json"


def test_bench_json_contract(capsys):
    code, out, _ = run(capsys, "bench", "--flights", "2", "--wingbeats", "3", "--seconds", "0.01",
                       "--json")
    assert code == 0
    obj = json.loads(out)
    assert set(obj) >= {"single", "batch", "reference", "steps_per_wingbeat", "span_stations",
                        "limit_wingbeats_per_s"}
    assert obj["batch"]["flights"] == 2 and obj["batch"]["threads"] >= 1
    for k in ("single", "batch", "reference"):
        assert obj[k]["wingbeats_per_s"] > 0
    # the compiled kernel is far faster than the plain numpy path, even in a tiny run
    assert obj["single"]["wingbeats_per_s"] > 20 * obj["reference"]["wingbeats_per_s"]
    # the previous batch kernel, the vector environment (gymnasium is in the test extra) and
    # the start-up of a fresh process, each measured
    assert obj["batch_scalar"]["wingbeats_per_s"] > 0
    assert obj["vector_env"]["envs"] == 64
    assert obj["vector_env"]["wingbeats_per_s"] > 0 and obj["vector_env"][
        "scalar_wingbeats_per_s"] > 0
    assert 0 < obj["startup"]["hover_10_wingbeats_s"] < 120


def test_montecarlo_json_and_files(capsys, tmp_path):
    code, out, _ = run(capsys, "montecarlo", "--n", "6", "--wingbeats", "20", "--chunk", "4",
                       "--seed", "2", "--out", str(tmp_path), "--json")
    assert code == 0
    obj = json.loads(out)
    assert obj["n"] == 6 and obj["seed"] == 2 and 0 <= obj["success_rate"] <= 1
    assert isinstance(obj["failures"], list)
    assert (tmp_path / "flights.csv").read_text().splitlines()[0].startswith("flight,x0_mm")
    assert (tmp_path / "basin.png").stat().st_size > 0
    code, _, err = run(capsys, "montecarlo", "--n", "6", "--wingbeats", "20", "--chunk", "4",
                       "--seed", "2", "--out", str(tmp_path))
    assert code == 2 and "--resume" in err
    code, _, err = run(capsys, "montecarlo", "--n", "0", "--out", str(tmp_path / "x"))
    assert code == 2 and "--n" in err and not (tmp_path / "x").exists()


def test_first_run_says_that_kernels_compile(capsys, tmp_path, monkeypatch):
    from mfi import codehash

    real = codehash._configured
    monkeypatch.setattr(codehash, "_configured", tmp_path / "no-kernels-here")
    code, _, err = run(capsys, "forces", "--out", str(tmp_path / "a"))
    assert code == 0 and err.count("compiling the numerical kernels") == 1
    code, _, err = run(capsys, "--version")
    assert code == 0 and "compiling" not in err
    monkeypatch.setattr(codehash, "_configured", real)
    code, _, err = run(capsys, "forces", "--out", str(tmp_path / "b"))
    assert code == 0 and "compiling" not in err
