"""The basin study: the angle from upright, its binning, and a tiny run end to end."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mfi.experiments import basin
from mfi.experiments.montecarlo import uniform_quaternion


def test_tilt_of_known_attitudes():
    assert basin.tilt_deg(0.0, 0.0) == pytest.approx(0.0)
    assert basin.tilt_deg(180.0, 0.0) == pytest.approx(180.0)  # upside down
    assert basin.tilt_deg(0.0, 90.0) == pytest.approx(90.0)
    assert basin.tilt_deg(0.0, -45.0) == pytest.approx(45.0)
    # roll 180 and pitch 180 together is upright again (turned by yaw 180)
    assert basin.tilt_deg(180.0, 180.0) == pytest.approx(0.0, abs=1e-6)


def test_tilt_is_the_angle_of_the_body_z_axis():
    from mfi.body import euler_from_quat, rotation_matrix

    rng = np.random.default_rng(3)
    q = np.array([uniform_quaternion(u) for u in rng.uniform(0, 1, (200, 3))])
    e = np.degrees(euler_from_quat(q))
    z_w = rotation_matrix(q)[:, :, 2]
    want = np.degrees(np.arccos(np.clip(z_w[:, 2], -1, 1)))
    np.testing.assert_allclose(basin.tilt_deg(e[:, 0], e[:, 1]), want, atol=1e-7)


def test_uniform_attitudes_give_the_sine_density_of_tilt():
    # body z uniform on the sphere: P(tilt <= t) = (1 - cos t) / 2
    rng = np.random.default_rng(7)
    q = np.array([uniform_quaternion(u) for u in rng.uniform(0, 1, (20000, 3))])
    from mfi.body import euler_from_quat

    e = np.degrees(euler_from_quat(q))
    t = np.sort(basin.tilt_deg(e[:, 0], e[:, 1]))
    cdf = (1 - np.cos(np.radians(t))) / 2
    ks = np.abs(cdf - np.arange(1, len(t) + 1) / len(t)).max()
    assert ks < 1.36 / np.sqrt(len(t))  # Kolmogorov-Smirnov at the 5 % level


def test_binned_success_counts():
    tilt = np.array([5.0, 15.0, 25.0, 179.0, 180.0])
    ok = np.array([True, False, True, False, True])
    rate, count = basin.binned_success(tilt, ok, edges=np.array([0.0, 20.0, 180.0]))
    np.testing.assert_array_equal(count, [2, 3])
    np.testing.assert_allclose(rate, [0.5, 2 / 3])
    rate, count = basin.binned_success(tilt[:1], ok[:1], edges=np.array([0.0, 20.0, 180.0]))
    assert count[1] == 0 and np.isnan(rate[1])


def test_tiny_run_writes_table_figure_and_reuses_its_runs(tmp_path):
    cfg = basin.BasinConfig(n=3, seed=1, wingbeats=30)
    res = basin.run_basin(cfg, tmp_path, runs=[("lqr", None, "lqr")])
    assert [r["moving"] for r in res["runs"]] == [False, True]
    for r in res["runs"]:
        assert sum(r["count_by_bin"]) == 3
    stored = json.loads((tmp_path / "basin.json").read_text())
    assert stored["runs"][0]["label"] == "lqr"
    assert (tmp_path / "basin.png").stat().st_size > 0
    assert "| `lqr` |" in (tmp_path / "table.md").read_text()
    again = basin.run_basin(cfg, tmp_path, runs=[("lqr", None, "lqr")])  # resumed, same result
    assert again["runs"] == res["runs"]


def test_cli_rejects_a_bad_count_in_one_line(capsys, tmp_path):
    from cli_run import run

    code, out, err = run(capsys, "basin", "--n", "0", "--out", str(tmp_path / "o"))
    assert code == 2 and out == "" and err.count("\n") == 1 and "--n" in err
    assert not (tmp_path / "o").exists()


def test_cli_flies_the_lqr_on_a_named_family_on_a_hinged_robot(capsys, tmp_path):
    """Issue 19 item 2: the study runs on the passive-hinge robot with its own family."""
    from cli_run import run

    code, out, err = run(capsys, "basin", "--preset", "robobee", "--kinematics", "robot",
                         "--n", "2", "--wingbeats", "4", "--out", str(tmp_path / "b"),
                         "--json")
    assert code == 0, err
    runs = json.loads(out)["runs"]
    assert [(r["controller"], r["kinematics"], r["moving"]) for r in runs] == [
        ("lqr", "robot", False), ("lqr", "robot", True)]
    assert all(sum(r["count_by_bin"]) == 2 for r in runs)
    code, out, err = run(capsys, "basin", "--kinematics", "nope", "--out", str(tmp_path / "c"))
    assert code == 2 and out == "" and err.count("\n") == 1 and "nope" in err
    assert not (tmp_path / "c").exists()
