"""The command line: JSON contracts, files written, one-line errors with exit code 2."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from mfi.cli import main


def run(capsys, *args):
    with pytest.raises(SystemExit) as e:
        main(list(args))
        raise SystemExit(0)
    out = capsys.readouterr()
    return e.value.code or 0, out.out, out.err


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
    (["forces", "--bogus"], "No such option"),
    (["forces", "--f-hz", "abc"], "--f-hz"),
    (["forces", "--f-hz", "-3"], "--f-hz must be positive"),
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
    assert code == 2 and "unknown roll parameterization" in err
